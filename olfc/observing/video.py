"""`VideoRecorder`: a tick observer that films the arm with a free camera and streams the frames to an mp4.

Frames are sampled on body time: one frame every 1/`samples_per_body_s` [s] of simulated time, played back at
`PLAYBACK_FPS`, so the video runs `PLAYBACK_FPS / samples_per_body_s` times faster than the body (the "xN" in
the top-right corner; x1 at the default 30 samples per body second). Each frame is written to the encoder as it
is rendered (memory stays bounded whatever the run's length). The caption (top left) is the run's
`RunStatus`: label and phase, episode and trial, error; the body time stands under the speed-up.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import mujoco
import numpy as np

from olfc.observing.extras import require_video
from olfc.observing.framing import frame_arm
from olfc.observing.status import RunStatus

__all__ = ["PLAYBACK_FPS", "VideoRecorder", "VideoWriter", "draw_caption"]

#: Frames per second of the written video (playback rate).
PLAYBACK_FPS = 30.0
#: Frame size [px] (width, height); within MuJoCo's default off-screen framebuffer.
FRAME_SIZE = (640, 480)
#: Least headlight of the video's scene (ambient, diffuse), in MuJoCo's 0-1 light units.
HEADLIGHT_FLOOR = (0.3, 0.6)


class VideoWriter:
    """An mp4 file written frame by frame (H.264 through imageio-ffmpeg); `frames` counts what was written."""

    def __init__(self, path: Path | str, fps: float = PLAYBACK_FPS) -> None:
        imageio = require_video()
        self.path, self.fps, self.frames = Path(path), float(fps), 0
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = imageio.get_writer(
            str(self.path), fps=self.fps, codec="libx264", quality=7, macro_block_size=16, ffmpeg_log_level="error"
        )

    def __repr__(self) -> str:
        return f"VideoWriter({str(self.path)!r}, fps={self.fps}, frames={self.frames})"

    def write(self, rgb: np.ndarray) -> None:
        """Append one RGB frame (H, W, 3) uint8."""
        self._writer.append_data(rgb)
        self.frames += 1

    def close(self) -> None:
        """Finish the file (idempotent)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None


def draw_caption(rgb: np.ndarray, lines: list[str], corner: list[str]) -> np.ndarray:
    """`lines` top left and `corner` top right on `rgb` (in place, returned): white text with a dark outline, legible
    on the light floor and on the dark arm alike."""
    font, scale, thick = cv2.FONT_HERSHEY_SIMPLEX, 0.55, 1
    h = 22

    def put(text: str, org: tuple[int, int]) -> None:
        cv2.putText(rgb, text, org, font, scale, (0, 0, 0), thick + 3, cv2.LINE_AA)
        cv2.putText(rgb, text, org, font, scale, (255, 255, 255), thick, cv2.LINE_AA)

    for i, text in enumerate(lines):
        put(text, (10, 24 + i * h))
    width = rgb.shape[1]
    for i, text in enumerate(corner):
        (tw, _), _ = cv2.getTextSize(text, font, scale, thick)
        put(text, (width - tw - 10, 24 + i * h))
    return rgb


def _brighten_headlight(scene: mujoco.MjvScene) -> None:
    """Raise the headlight of this renderer's scene to at least `HEADLIGHT_FLOOR` (ambient, diffuse): the bare
    arm's model lights it dimly. Only the video's scene changes; the model and every other camera are untouched."""
    for i in range(scene.nlight):
        light = scene.lights[i]
        if light.headlight:
            light.ambient[:] = np.maximum(light.ambient, HEADLIGHT_FLOOR[0])
            light.diffuse[:] = np.maximum(light.diffuse, HEADLIGHT_FLOOR[1])


class VideoRecorder:
    """Films one simulated arm (its `model`, `data`) into `writer`: call it after every control tick.

    Args:
        arm: the `SimulatedArm` (only its model, data, `true_theta()` and the control period are read).
        writer: the `VideoWriter` (shared by the recorders of one run, e.g. one per controller).
        status: the captions' `RunStatus`.
        clock: the run's body clock (`BodyClock`): body time across arms and resets [s].
        samples_per_body_s: frames per second of body time.
    """

    def __init__(self, arm, writer: VideoWriter, status: RunStatus, clock, samples_per_body_s: float = 30.0) -> None:
        self.arm, self.writer, self.status, self.clock = arm, writer, status, clock
        self.period_s = 1.0 / samples_per_body_s
        self.speedup = PLAYBACK_FPS / samples_per_body_s
        model = arm.model
        width = min(FRAME_SIZE[0], model.vis.global_.offwidth)
        height = min(FRAME_SIZE[1], model.vis.global_.offheight)
        self._renderer = mujoco.Renderer(model, height - height % 16, width - width % 16)
        self.camera = frame_arm(model, arm.data)
        self._next_s = clock.seconds
        self.active = True

    def __repr__(self) -> str:
        return f"VideoRecorder(period_s={self.period_s:.4f}, speedup={self.speedup:g}, frames={self.writer.frames})"

    def __call__(self) -> None:
        if self.active and self.clock.seconds + 1e-9 >= self._next_s:
            self.capture()
            # a body-time grid; after a long pause of the recorder, restart the grid instead of catching up
            self._next_s = max(self._next_s + self.period_s, self.clock.seconds)

    def capture(self) -> None:
        """Render, caption and write one frame of the present state."""
        self._renderer.update_scene(self.arm.data, self.camera)
        _brighten_headlight(self._renderer.scene)
        rgb = np.ascontiguousarray(self._renderer.render())
        lines = self.status.caption(self.arm.true_theta())
        speed = f"x{self.speedup:.3g}"
        draw_caption(rgb, lines, [speed, f"t {self.clock.seconds:.1f} s"])
        self.writer.write(rgb)

    def close(self) -> None:
        """Free the GL context (the writer stays open: it is the run's)."""
        self.active = False
        self._renderer.close()
