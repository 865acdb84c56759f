"""The geometric model h_geo(θ): muscle lengths of the design as straight segments (Pinocchio).

What a human designer knows: the design MJCF's joints, link lengths and muscle routes (origin →
via sites → insertion). No wrapping around bones, no wire elongation, no friction, no manufacturing
error: it is wrong in exactly the ways the paper's geometric model is wrong.

Units: θ in rad, lengths in m; frames are the torso (= Pinocchio world) frame.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from olfc.body import JOINT_NAMES, MUSCLE_NAMES
from olfc.errors import OlfcError
from olfc.sim.arm import DESIGN_MJCF

__all__ = ["GeometricModel", "muscle_routes"]


def muscle_routes(design: Path = DESIGN_MJCF) -> dict[str, list[str]]:
    """Site names of each muscle's route in the design MJCF, origin first (wrap geoms dropped)."""
    model = mujoco.MjModel.from_xml_path(str(design))
    routes: dict[str, list[str]] = {}
    for name in MUSCLE_NAMES:
        t = model.tendon(name).id
        adr, num = model.tendon_adr[t], model.tendon_num[t]
        routes[name] = [
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, int(model.wrap_objid[w]))
            for w in range(adr, adr + num)
            if model.wrap_type[w] == mujoco.mjtWrap.mjWRAP_SITE
        ]
    return routes


class GeometricModel:
    """h_geo(θ) and its muscle Jacobian ∂h_geo/∂θ from the design MJCF.

    Args:
        design: path of the design MJCF.
        offset: motor-length offset [m], (10,), added by `motor_lengths`; set it from the zero-
            posture calibration with `with_zero_offset`.
    """

    def __init__(self, design: Path = DESIGN_MJCF, offset: np.ndarray | None = None) -> None:
        self.design = Path(design)
        self.model = pin.buildModelFromMJCF(str(self.design))
        names = tuple(self.model.names[i] for i in range(1, self.model.njoints))
        if names != JOINT_NAMES:
            raise OlfcError(f"design joints {names} do not match {JOINT_NAMES} (one hinge per body?)")
        self.data = self.model.createData()
        routes = muscle_routes(self.design)
        sites = sorted({s for r in routes.values() for s in r})
        self._site_index = {s: i for i, s in enumerate(sites)}
        self._frame_ids = [self.model.getFrameId(s, pin.FrameType.OP_FRAME) for s in sites]
        # Segments as (muscle, start site index, end site index).
        self._segments = np.array(
            [
                (m, self._site_index[a], self._site_index[b])
                for m, name in enumerate(MUSCLE_NAMES)
                for a, b in zip(routes[name][:-1], routes[name][1:], strict=True)
            ]
        )
        self.offset = np.zeros(len(MUSCLE_NAMES)) if offset is None else np.asarray(offset, float)

    def __repr__(self) -> str:
        return f"GeometricModel(design={self.design.name!r}, offset_mm={np.round(self.offset * 1e3, 1)})"

    def with_zero_offset(self, zero_posture_lengths: np.ndarray) -> GeometricModel:
        """Copy whose offset maps h_geo(0) onto the body's zero-posture motor lengths [m]."""
        offset = np.asarray(zero_posture_lengths, float) - self.lengths(np.zeros(5))
        return GeometricModel(self.design, offset)

    def site_positions(self, theta: np.ndarray) -> np.ndarray:
        """Muscle site positions in the torso frame [m], (n_sites, 3), at one posture (5,)."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(theta, float))
        return np.array([self.data.oMf[f].translation for f in self._frame_ids])

    def lengths(self, theta: np.ndarray) -> np.ndarray:
        """h_geo(θ) [m]: (5,) → (10,) or batched (N, 5) → (N, 10)."""
        theta = np.asarray(theta, dtype=float)
        batch = np.atleast_2d(theta)
        out = np.zeros((batch.shape[0], len(MUSCLE_NAMES)))
        m, a, b = self._segments.T
        for i, q in enumerate(batch):
            p = self.site_positions(q)
            np.add.at(out[i], m, np.linalg.norm(p[b] - p[a], axis=1))
        return out[0] if theta.ndim == 1 else out

    def motor_lengths(self, theta: np.ndarray) -> np.ndarray:
        """h_geo(θ) + offset [m]: the motor lengths the design predicts for posture θ."""
        return self.lengths(theta) + self.offset

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """Muscle Jacobian ∂h_geo/∂θ [m/rad]: (5,) → (10, 5) or batched (N, 5) → (N, 10, 5)."""
        theta = np.asarray(theta, dtype=float)
        batch = np.atleast_2d(theta)
        out = np.zeros((batch.shape[0], len(MUSCLE_NAMES), len(JOINT_NAMES)))
        for i, q in enumerate(batch):
            pin.computeJointJacobians(self.model, self.data, q)
            pin.updateFramePlacements(self.model, self.data)
            pos = np.array([self.data.oMf[f].translation for f in self._frame_ids])
            jac = np.array(
                [pin.getFrameJacobian(self.model, self.data, f, pin.LOCAL_WORLD_ALIGNED)[:3] for f in self._frame_ids]
            )  # (n_sites, 3, 5)
            for m, a, b in self._segments:
                d = pos[b] - pos[a]
                u = d / np.linalg.norm(d)
                out[i, m] += u @ (jac[b] - jac[a])
        return out[0] if theta.ndim == 1 else out
