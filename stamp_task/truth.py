"""Simulation ground truth of the stamp scene, for tests and metrics only (never for estimation).

Camera conventions: MuJoCo cameras look along -z with y up; the OpenCV camera frame (x right, y down,
z forward) is `cam_xmat @ diag(1, -1, -1)` at `cam_xpos`. Ideal intrinsics of a MuJoCo render:
fy = (H/2)/tan(fovy/2), fx = fy, cx = (W-1)/2, cy = (H-1)/2 [px]. Units m, rad.
"""

from __future__ import annotations

import mujoco
import numpy as np

from calibration.files import CameraIntrinsics
from calibration.transforms import invert, make_transform
from stamp_task.scene import CAMERA_NAME, HAND_BOARD_NAME

__all__ = ["true_T_body_camera", "true_T_world_body", "true_T_world_camera", "true_intrinsics", "true_site_pose"]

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
