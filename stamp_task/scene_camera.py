"""The simulated head camera's renderer: MuJoCo off-screen (EGL), the whole frame or one region of it.

Images are RGB uint8, rows top to bottom, in the pixel grid of the full W x H frame; a region render is the
part [x0, x1) x [y0, y1) of that frame (`stamp_task.board_region.PixelRegion`).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np

from olfc.errors import OlfcError
from stamp_task.board_region import PixelRegion

__all__ = ["SceneCamera", "VisionError"]


class VisionError(OlfcError):
    """Rendering or vision set-up failed (bad image, bad camera, bad calibration for this camera)."""


def _ensure_egl_renderer() -> None:
    """Use EGL for MuJoCo's Renderer even if `mujoco` was imported before MUJOCO_GL was set.

    MuJoCo picks its GL backend once, at import. When another module imported it first without
    MUJOCO_GL (glfw, which fails headless), switch the classic renderer to the EGL context.
    """
    from mujoco.rendering.classic import renderer as classic

    if os.environ.get("MUJOCO_GL", "egl").lower() != "egl":
        return
    from mujoco.egl import GLContext

    if classic.gl_context.GLContext is not GLContext:
        classic.gl_context.GLContext = GLContext


class SceneCamera:
    """One off-screen renderer of a named MuJoCo camera, created once and reused (RGB uint8 images)."""

    def __init__(self, model: mujoco.MjModel, camera: str, width: int, height: int) -> None:
        if model.vis.global_.offwidth < width or model.vis.global_.offheight < height:
            raise VisionError(
                f"render {width}x{height} px exceeds the model's offscreen framebuffer "
                f"{model.vis.global_.offwidth}x{model.vis.global_.offheight} px"
            )
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
            raise VisionError(f"the model has no camera named {camera!r}")
        _ensure_egl_renderer()
        self.camera, self.width, self.height = camera, width, height
        self._renderer = mujoco.Renderer(model, height, width)

    def __repr__(self) -> str:
        return f"SceneCamera({self.camera!r}, {self.width}x{self.height})"

    def render(self, data: mujoco.MjData, region: PixelRegion | None = None) -> np.ndarray:
        """RGB image (H, W, 3) uint8 of the current state of `data` (kinematics must be up to date); with `region`
        only that part of the frame, (y1 − y0, x1 − x0, 3), rendered through the matching off-axis sub-frustum (the
        full render's crop within one grey level, at a fraction of the cost)."""
        self._renderer.update_scene(data, self.camera)
        if region is None or region.is_full_frame:
            return self._renderer.render()
        if (region.width, region.height) != (self.width, self.height):
            raise VisionError(
                f"region of a {region.width}x{region.height} frame for a {self.width}x{self.height} camera"
            )
        r, W, H = self._renderer, self.width, self.height
        if not all(hasattr(r, a) for a in ("_scene", "_mjr_context", "_gl_context")):  # another mujoco.Renderer
            return region.crop(r.render())
        for cam in r._scene.camera:  # the frustum's near-plane window narrowed to the region's pixels
            half_w = cam.frustum_width or (cam.frustum_top - cam.frustum_bottom) / 2.0 * W / H  # 0: from the aspect
            left, span_x = cam.frustum_center - half_w, 2.0 * half_w
            bottom, span_y = cam.frustum_bottom, cam.frustum_top - cam.frustum_bottom
            x0, x1 = left + span_x * region.x0 / W, left + span_x * region.x1 / W
            cam.frustum_center, cam.frustum_width = (x0 + x1) / 2.0, (x1 - x0) / 2.0
            cam.frustum_bottom = bottom + span_y * (H - region.y1) / H  # image rows run down, GL rows up
            cam.frustum_top = bottom + span_y * (H - region.y0) / H
        rect = mujoco.MjrRect(0, 0, region.x1 - region.x0, region.y1 - region.y0)
        out = np.empty((rect.height, rect.width, 3), np.uint8)
        if r._gl_context is not None:
            r._gl_context.make_current()
        mujoco.mjr_render(rect, r._scene, r._mjr_context)
        mujoco.mjr_readPixels(out, None, rect, r._mjr_context)
        return np.ascontiguousarray(out[::-1])  # GL rows run up

    def close(self) -> None:
        """Free the GL context."""
        self._renderer.close()
