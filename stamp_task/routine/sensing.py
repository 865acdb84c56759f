"""What the routine senses each step: θ_cur (vision θ_est or joint sensors) and the vision-measured stamp face.

The routine sees images only through an `ImageSource` (a camera; `stamp_task.sim_side.SimulatedHeadCamera` renders
the simulation's head camera, a real camera driver would offer the same two members). The face position is
T_body_camera · T_camera_board · T_board_face with the stamp's design offset from the hand board (`SceneConfig`).
Frames: body (torso) frame; m, rad.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from calibration.transforms import invert
from olfc.body import BodyState
from olfc.errors import OlfcError
from stamp_task.estimation import JointEstimator
from stamp_task.scene import SceneConfig
from stamp_task.targets import StampIK
from stamp_task.vision import FrameObservation

__all__ = ["ImageSource", "JointSensorSource", "Measurement", "VisionSource"]


@runtime_checkable
class ImageSource(Protocol):
    """A camera: `capture(occlude)` returns an RGB image (H, W, 3) uint8 of the scene now. `occlude` asks for a frame
    with the hand board hidden (a test of the hold logic; a real camera may ignore it)."""

    def capture(self, occlude: bool = False) -> np.ndarray: ...


@dataclass(frozen=True)
class Measurement:
    """One sensing step: θ_cur [rad] (None = hold), reason if invalid, vision face position [m] (None if not
    observed), the image and its detections (vision only), whether the board was hidden on purpose, the measured
    stamp axis (unit, body frame; None if not observed)."""

    theta: np.ndarray | None
    reason: str
    x_face: np.ndarray | None
    image: np.ndarray | None = None
    frame: FrameObservation | None = None
    occluded: bool = False
    axis: np.ndarray | None = None

    @property
    def valid(self) -> bool:
        return self.theta is not None


class VisionSource:
    """θ_cur from the head camera: capture (optionally with the hand board hidden), θ_est, face position.

    `occlude_fraction` of the frames are asked with the hand board hidden (rng-seeded)."""

    name = "vision"

    def __init__(
        self,
        images: ImageSource,
        estimator: JointEstimator,
        scene: SceneConfig,
        occlude_fraction: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> None:
        if not 0.0 <= occlude_fraction <= 1.0:
            raise OlfcError(f"occlude fraction must be within [0, 1], got {occlude_fraction}")
        self.images, self.estimator = images, estimator
        self.occlude_fraction = occlude_fraction
        self.rng = rng or np.random.default_rng(0)
        self.face_board = invert(scene.T_hand_board) @ np.append(scene.stamp_face_center_hand, 1.0)
        self.axis_board = scene.T_hand_board[:3, :3].T @ np.array([1.0, 0.0, 0.0])  # stamp axis = hand +x
        self.theta_prior: np.ndarray | None = None
        self.last_valid: np.ndarray | None = None
        self.frames = 0
        self.occluded_frames = 0

    def reset(self) -> None:
        """Forget the priors of the last run (the next frame starts from the muscle-length guess)."""
        self.theta_prior = self.last_valid = None
        self.estimator.tracker.T_camera_board_prev = None

    def measure(self, state: BodyState) -> Measurement:
        occlude = bool(self.rng.random() < self.occlude_fraction)
        self.frames += 1
        self.occluded_frames += int(occlude)
        image = self.images.capture(occlude)
        est = self.estimator.estimate(image, state, self.theta_prior)
        board = est.frame.board
        x_face, axis = None, None
        if board.observed:
            T_body_board = self.estimator.tracker.T_body_board(board)
            x_face = (T_body_board @ self.face_board)[:3]
            axis = T_body_board[:3, :3] @ self.axis_board
        if not est.valid or est.theta is None:
            # next frame: alternate between the muscle-length guess and the last valid estimate as the prior
            self.theta_prior = self.last_valid if self.theta_prior is None else None
            return Measurement(None, est.reason or "no estimate", x_face, image, est.frame, occlude, axis)
        self.theta_prior = self.last_valid = est.theta
        return Measurement(est.theta, "", x_face, image, est.frame, occlude, axis)


class JointSensorSource:
    """θ_cur from the joint sensors (`state.theta`); the face position from design FK."""

    name = "joint_sensors"

    def __init__(self, ik: StampIK) -> None:
        self.ik = ik

    def reset(self) -> None:
        pass

    def measure(self, state: BodyState) -> Measurement:
        if state.theta is None:
            return Measurement(None, "the body has no joint sensors", None)
        x_face, axis = self.ik.face_pose(state.theta)
        return Measurement(state.theta, "", x_face, axis=axis)
