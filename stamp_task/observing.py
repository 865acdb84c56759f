"""The stamp task's observers: its sensing steps in the video captions and the Rerun log, and the live viewer.

Simulation side, like `stamp_task.sim_side`: the callbacks read the ground-truth observer and the arm; the
routine only calls its `on_frame(phase, k, measurement)` and `progress(phase, k)` hooks.
"""

from __future__ import annotations

import logging
import os

import cv2
import numpy as np

from olfc.observing import Observation

__all__ = ["TaskObservation", "open_viewer"]

log = logging.getLogger(__name__)

#: Width [px] of the head-camera frames in the Rerun log (downscaled from the render size).
LOGGED_FRAME_WIDTH = 640


def open_viewer(arm):
    """A passive MuJoCo viewer of `arm` refreshed after every control tick (a tick observer), or None without a
    display (said on stderr)."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        log.warning("stamp-task: --viewer needs a display (DISPLAY/WAYLAND_DISPLAY unset): running headless")
        return None
    import mujoco.viewer

    handle = mujoco.viewer.launch_passive(arm.model, arm.data)

    def sync() -> None:
        if handle.is_running():
            handle.sync()

    arm.tick_observers.append(sync)
    return handle


class TaskObservation:
    """Feeds an `Observation` from the stamp task: `run(label)` before each run of the routine, `frame(...)` from
    its frame hook, `progress(phase)` from its progress hook.

    Args:
        observation: the run's `Observation` (already attached to the arm).
        tracker: the `MarkerTracker` (draws the detections on the logged frames).
        x_place_true: where the stamp should land [m] (3,), body frame (the captions' error).
    """

    def __init__(self, observation: Observation, tracker, x_place_true: np.ndarray) -> None:
        self.observation, self.tracker, self.x_place_true = observation, tracker, np.asarray(x_place_true)
        self.truth = None

    def __repr__(self) -> str:
        return f"TaskObservation({self.observation!r})"

    def run(self, label: str, truth=None) -> None:
        """A run begins (`label`, e.g. "before learning"); `truth` is its ground-truth observer (`true_face()`)."""
        self.observation.status.label, self.truth = label, truth
        self.observation.status.error_text = ""

    def progress(self, phase: str) -> None:
        self.observation.phase(phase)

    def frame(self, phase: str, k: int, m) -> None:
        """One sensing step: θ_est, the face from vision and from the simulator, the annotated frame."""
        truth = None if self.truth is None else self.truth.true_face()[0]
        text = ""
        if truth is not None:
            d = truth - self.x_place_true
            text = f"face - x_place: xy {np.hypot(d[0], d[1]) * 1e3:.1f} mm, z {d[2] * 1e3:.1f} mm"
        image = None
        if self.observation.rerun is not None and m.image is not None:
            image = m.image if m.frame is None else self.tracker.draw(m.image, m.frame)
            scale = LOGGED_FRAME_WIDTH / image.shape[1]
            if scale < 1:
                image = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        self.observation.sensing(m.theta, m.x_face, truth, image, text)
