"""Simulation ground truth of the stamp scene, for tests and metrics only (never for estimation).

Camera conventions: MuJoCo cameras look along -z with y up; the OpenCV camera frame (x right, y down,
z forward) is `cam_xmat @ diag(1, -1, -1)` at `cam_xpos`. Ideal intrinsics of a MuJoCo render:
fy = (H/2)/tan(fovy/2), fx = fy, cx = (W-1)/2, cy = (H-1)/2 [px]. Units m, rad.
"""

from __future__ import annotations

import mujoco
import numpy as np

from calibration.files import CameraIntrinsics
from calibration.transforms import invert, make_transform, mean_transform
from stamp_task.scene import CAMERA_NAME, HAND_BOARD_NAME

__all__ = [
    "design_T_hand_board",
    "true_T_body_camera",
    "true_T_world_body",
    "true_T_world_camera",
    "true_intrinsics",
    "true_site_pose",
    "true_upper_arm_length_error",
]

_CV_FROM_MJ = np.diag([1.0, -1.0, -1.0])


def true_intrinsics(model: mujoco.MjModel, width: int, height: int, camera: str = CAMERA_NAME) -> CameraIntrinsics:
    """Ideal pinhole intrinsics of `camera` rendered at `width` x `height` [px]."""
    fovy = np.deg2rad(model.cam_fovy[model.camera(camera).id])
    f = (height / 2.0) / np.tan(fovy / 2.0)
    return CameraIntrinsics(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0)


def true_T_world_camera(model: mujoco.MjModel, data: mujoco.MjData, camera: str = CAMERA_NAME) -> np.ndarray:
    """OpenCV camera frame in the world (4, 4) [m] (kinematics of `data` must be current)."""
    cid = model.camera(camera).id
    return make_transform(data.cam_xmat[cid].reshape(3, 3) @ _CV_FROM_MJ, data.cam_xpos[cid])


def true_T_world_body(model: mujoco.MjModel, data: mujoco.MjData, body: str = "torso") -> np.ndarray:
    """Pose (4, 4) of a body frame in the world [m]."""
    bid = model.body(body).id
    return make_transform(data.xmat[bid].reshape(3, 3), data.xpos[bid])


def true_T_body_camera(model: mujoco.MjModel, data: mujoco.MjData, camera: str = CAMERA_NAME) -> np.ndarray:
    """OpenCV camera frame in the torso (body) frame (4, 4) [m]."""
    return invert(true_T_world_body(model, data)) @ true_T_world_camera(model, data, camera)


def true_site_pose(model: mujoco.MjModel, data: mujoco.MjData, site: str = HAND_BOARD_NAME) -> np.ndarray:
    """World pose (4, 4) of a site (default: the hand board frame; also `DESK_MARKER_SITE`)."""
    sid = model.site(site).id
    return make_transform(data.site_xmat[sid].reshape(3, 3), data.site_xpos[sid])


def design_T_hand_board(T_body_hands_design: list[np.ndarray], T_body_boards_true: list[np.ndarray]) -> np.ndarray:
    """The hand-board offset (4, 4) [m] that best maps the design model's hand poses at the true joint angles onto
    the true board poses (chordal mean of T_body_hand⁻¹ · T_body_board): the best any calibration on the design
    model can find. It differs from the board's mount in the true hand by the body's link-length errors."""
    if not T_body_hands_design:
        raise ValueError("need at least one posture")
    return mean_transform([invert(H) @ B for H, B in zip(T_body_hands_design, T_body_boards_true, strict=True)])


def true_upper_arm_length_error(model: mujoco.MjModel) -> float:
    """How much longer [m] the true upper arm (shoulder to elbow) is than the design's."""
    from olfc.design import DESIGN_MJCF

    design = mujoco.MjModel.from_xml_path(str(DESIGN_MJCF))
    return float(design.body("elbow_pitch_link").pos[2] - model.body("elbow_pitch_link").pos[2])
