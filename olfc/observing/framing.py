"""A free camera that shows the whole arm from outside, framed to the bounding box of the arm over its joint range.

Frames: MuJoCo world frame (the torso frame of the arm: x forward, y left, z up, origin at the shoulder centre).
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["DEFAULT_AZIMUTH_DEG", "DEFAULT_ELEVATION_DEG", "frame_arm", "scene_bounds"]

#: View direction of the default camera [deg]: from the front left, looking back at the arm and down a little.
DEFAULT_AZIMUTH_DEG = 215.0
DEFAULT_ELEVATION_DEG = -22.0
#: Geoms larger than this (bounding radius [m]) are floors or backdrops, not framed.
_LARGEST_FRAMED_M = 1.5


def _geom_corners(model: mujoco.MjModel, data: mujoco.MjData, geoms: np.ndarray) -> np.ndarray:
    """World corners [m] (8·n, 3) of the local bounding boxes (`geom_aabb`) of `geoms`."""
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T  # (8, 3)
    aabb = model.geom_aabb[geoms]  # (n, 6): centre, half sizes, geom frame
    local = aabb[:, None, :3] + signs[None] * aabb[:, None, 3:]  # (n, 8, 3)
    R = data.geom_xmat[geoms].reshape(-1, 3, 3)
    return (np.einsum("nij,nkj->nki", R, local) + data.geom_xpos[geoms][:, None]).reshape(-1, 3)


def scene_bounds(
    model: mujoco.MjModel, data: mujoco.MjData, postures: int = 64, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned box [m] (lo (3,), hi (3,)) around every visible geom (groups 0-2, no plane, no mocap body,
    bounding radius below `_LARGEST_FRAMED_M`), the arm's in `postures` random postures within its joint ranges
    (the joints' limited ranges; `data` itself is not changed) and in the present one: the whole workspace stays
    in view."""
    body = model.geom_bodyid
    visible = (
        (model.geom_group < 3)
        & (model.geom_rbound < _LARGEST_FRAMED_M)
        & (model.geom_type != mujoco.mjtGeom.mjGEOM_PLANE)
        & (model.body_mocapid[body] < 0)
    )
    geoms = np.flatnonzero(visible)
    if geoms.size == 0:
        return -np.ones(3), np.ones(3)
    points = [_geom_corners(model, data, geoms)]
    moving = geoms[body[geoms] != 0]
    hinges = np.flatnonzero(model.jnt_limited.astype(bool) & (model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE))
    if moving.size and hinges.size:
        scratch = mujoco.MjData(model)
        scratch.qpos[:] = data.qpos
        rng = np.random.default_rng(seed)
        lo, hi = model.jnt_range[hinges].T
        adr = model.jnt_qposadr[hinges]
        for _ in range(postures):
            scratch.qpos[adr] = rng.uniform(lo, hi)
            mujoco.mj_kinematics(model, scratch)
            points.append(_geom_corners(model, scratch, moving))
    cloud = np.concatenate(points)
    return cloud.min(axis=0), cloud.max(axis=0)


def frame_arm(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    azimuth_deg: float = DEFAULT_AZIMUTH_DEG,
    elevation_deg: float = DEFAULT_ELEVATION_DEG,
    margin: float = 0.72,
) -> mujoco.MjvCamera:
    """A free `MjvCamera` looking at the centre of `scene_bounds` from `azimuth_deg` / `elevation_deg`, far
    `margin` times the distance at which the box's bounding sphere fits the vertical field of view (the sphere
    overestimates the box: 0.72 fills a 4:3 frame with the stamp scene)."""
    lo, hi = scene_bounds(model, data)
    cam = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(model, cam)
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = (lo + hi) / 2.0
    radius = float(np.linalg.norm(hi - lo)) / 2.0
    half_fov = np.deg2rad(model.vis.global_.fovy) / 2.0
    cam.distance = margin * radius / np.sin(half_fov)
    cam.azimuth, cam.elevation = azimuth_deg, elevation_deg
    return cam
