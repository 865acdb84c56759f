"""Off-screen pictures of a simulated arm from a free camera (the environments' `render_mode="rgb_array"`).

The camera is not part of the body (a real robot has no such view): it looks at the arm from beside the body,
as the README's picture does, and is placed once, when the renderer is made. Images are RGB uint8, (height, width, 3).
Rendering uses EGL (`MUJOCO_GL=egl`, set by `olfc.envs` when unset).
"""

from __future__ import annotations

import os

import mujoco
import numpy as np

from olfc.errors import ConfigError

__all__ = ["FreeCameraRenderer"]

#: Free-camera placement: distance from the look-at point [m], azimuth and elevation [deg].
CAMERA_DISTANCE_M, CAMERA_AZIMUTH_DEG, CAMERA_ELEVATION_DEG = 1.3, 150.0, -20.0
#: Look-at point in the world frame [m]: beside the shoulder, a little in front of the torso.
LOOKAT_WORLD_M = (0.15, 0.15, 0.0)


def _ensure_egl() -> None:
    """Use EGL for MuJoCo's renderer even when `mujoco` was imported before MUJOCO_GL was set."""
    if os.environ.get("MUJOCO_GL", "egl").lower() != "egl":
        return
    from mujoco.egl import GLContext
    from mujoco.rendering.classic import renderer as classic

    if classic.gl_context.GLContext is not GLContext:
        classic.gl_context.GLContext = GLContext


class FreeCameraRenderer:
    """Renders `model` / `data` from a fixed free camera at `width` × `height` [px]."""

    def __init__(self, model: mujoco.MjModel, width: int = 480, height: int = 360) -> None:
        for name, value in (("width", width), ("height", height)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 16:
                raise ConfigError(f"render {name} must be an integer >= 16 px, got {value!r}")
        if model.vis.global_.offwidth < width or model.vis.global_.offheight < height:
            raise ConfigError(
                f"render {width}x{height} px exceeds the model's offscreen framebuffer "
                f"{model.vis.global_.offwidth}x{model.vis.global_.offheight} px"
            )
        _ensure_egl()
        self.width, self.height = int(width), int(height)
        self.camera = mujoco.MjvCamera()
        self.camera.lookat[:] = LOOKAT_WORLD_M
        self.camera.distance, self.camera.azimuth, self.camera.elevation = (
            CAMERA_DISTANCE_M,
            CAMERA_AZIMUTH_DEG,
            CAMERA_ELEVATION_DEG,
        )
        self._renderer = mujoco.Renderer(model, self.height, self.width)

    def __repr__(self) -> str:
        return f"FreeCameraRenderer(width={self.width}, height={self.height})"

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """The current scene as RGB uint8, (height, width, 3)."""
        self._renderer.update_scene(data, self.camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        """Free the GL context (safe to call twice)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
