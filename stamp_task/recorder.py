"""`--record DIR` of the simulated tools: the rendered images, a poses file and, apart from them, ground truth.

The folder is what a user with a real camera and arm would have (format: `calibration.recording`):
`charuco_NNN.png` (ChArUco views for the intrinsics), `pose_NNN.png` (the camera image at each posture),
`poses.json` (what the arm reported there: θ from the joint sensors [rad] when it has them, motor lengths [m],
tensions [N], and the zero-posture lengths) and `truth.json` (simulation ground truth, for accuracy reports
only: the true intrinsics, T_body_camera, the board mount in the hand and, per image, the true θ [rad] and
the true board pose in the body frame).
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from calibration.files import CameraIntrinsics
from calibration.recording import TRUTH_FILE, PoseFrame, poses_to_dict
from olfc.body import BodyState
from olfc.design import get_design
from olfc.outputs import prepare_dir, write_text_atomic

__all__ = ["POSES_FILE", "Recorder"]

#: The poses file's name in a recording folder.
POSES_FILE = "poses.json"


def _png(path: Path, image: np.ndarray) -> None:
    if not cv2.imwrite(str(path), cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2BGR)):
        raise OSError(f"cannot write image {path}")


class Recorder:
    """Collects rendered images with the arm's readings and writes the recording folder `out_dir`."""

    def __init__(self, out_dir: Path | str) -> None:
        self.out_dir = prepare_dir(out_dir, "--record")
        self.frames: list[PoseFrame] = []
        self.truth_frames: list[dict] = []
        self.n_charuco = 0

    def __repr__(self) -> str:
        return f"Recorder({str(self.out_dir)!r}, {len(self.frames)} poses, {self.n_charuco} ChArUco views)"

    def add_charuco(self, image: np.ndarray) -> None:
        """A ChArUco view for the intrinsics."""
        _png(self.out_dir / f"charuco_{self.n_charuco:03d}.png", image)
        self.n_charuco += 1

    def add_pose(
        self,
        image: np.ndarray,
        state: BodyState,
        theta_true: np.ndarray,
        T_body_board_true: np.ndarray | None = None,
    ) -> None:
        """The camera image at one posture, the arm's readings in `state` and the truth (θ [rad], board pose)."""
        name = f"pose_{len(self.frames):03d}.png"
        _png(self.out_dir / name, image)
        theta = None if state.theta is None else np.asarray(state.theta, float)
        self.frames.append(PoseFrame(name, theta, np.asarray(state.length, float), np.asarray(state.tension, float)))
        truth = {"image": name, "theta": np.asarray(theta_true, float).tolist()}
        if T_body_board_true is not None:
            truth["T_body_board"] = np.asarray(T_body_board_true, float).tolist()
        self.truth_frames.append(truth)

    def write(
        self,
        zero_posture_lengths: np.ndarray,
        camera: CameraIntrinsics,
        T_body_camera: np.ndarray,
        T_hand_board: np.ndarray,
        info: dict,
    ) -> Path:
        """Write `poses.json` and `truth.json` (true intrinsics, transforms [m], per-image truth); returns the poses
        file."""
        poses = self.out_dir / POSES_FILE
        arm = get_design()  # the stamp scene's arm: the default design
        write_text_atomic(
            poses,
            json.dumps(poses_to_dict(self.frames, arm.joint_names, arm.muscle_names, zero_posture_lengths), indent=1),
        )
        truth = {
            "note": "simulation ground truth: for accuracy reports only, never read by a solver",
            "info": info,
            "camera": {
                "width": camera.width,
                "height": camera.height,
                "fx": camera.fx,
                "fy": camera.fy,
                "cx": camera.cx,
                "cy": camera.cy,
            },
            "T_body_camera": np.asarray(T_body_camera, float).tolist(),
            "T_hand_board": np.asarray(T_hand_board, float).tolist(),
            "frames": self.truth_frames,
        }
        write_text_atomic(self.out_dir / TRUTH_FILE, json.dumps(truth, indent=1))
        return poses
