"""The geometric model h_geo(θ): muscle lengths of the design as straight segments (Pinocchio).

What a human designer knows: the design MJCF's joints, link lengths and muscle routes (origin →
via sites → insertion). No wrapping around bones, no wire elongation, no friction, no manufacturing
error: it is wrong in exactly the ways the paper's geometric model is wrong.

Units: θ in rad, lengths in m; frames are the torso (= Pinocchio world) frame.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pinocchio as pin

from olfc.design import Design, get_design, load_design, muscle_routes
from olfc.errors import InvalidInputError, OlfcError

__all__ = ["GeometricModel", "muscle_routes"]


def _postures(theta, n_joints: int, name: str = "theta") -> np.ndarray:
    """θ [rad] as a float (n_joints,) or (N, n_joints) array; `InvalidInputError` for another shape or NaN/inf."""
    try:
        theta = np.asarray(theta, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be joint angles in rad, got {theta!r}") from exc
    if theta.ndim not in (1, 2) or theta.shape[-1] != n_joints or theta.size == 0:
        raise InvalidInputError(f"{name} must have shape ({n_joints},) or (N, {n_joints}) [rad], got {theta.shape}")
    if not np.all(np.isfinite(theta)):
        raise InvalidInputError(f"{name} holds NaN/inf: {theta}")
    return theta


class GeometricModel:
    """h_geo(θ) and its muscle Jacobian ∂h_geo/∂θ from the design MJCF.

    Args:
        design: the design (`olfc.design.Design`, its name, or None for the default design).
        offset: motor-length offset [m], (n_muscles,), added by `motor_lengths`; set it from the zero-
            posture calibration with `with_zero_offset`.
    """

    def __init__(self, design: Design | str | None = None, offset: np.ndarray | None = None) -> None:
        self.design = get_design(design)
        self.joint_names, self.muscle_names = self.design.joint_names, self.design.muscle_names
        self.n_joints, self.n_muscles = self.design.n_joints, self.design.n_muscles
        mjcf = self.design.mjcf
        load_design(self.design)
        try:
            self.model = pin.buildModelFromMJCF(str(mjcf))
        except (ValueError, RuntimeError, OSError) as exc:
            raise OlfcError(f"design MJCF {mjcf} cannot be read by Pinocchio: {exc}") from exc
        names = tuple(self.model.names[i] for i in range(1, self.model.njoints))
        if names != self.joint_names:
            raise OlfcError(f"design joints {names} do not match {self.joint_names} (one hinge per body?)")
        self.data = self.model.createData()
        routes = muscle_routes(self.design)
        sites = sorted({s for r in routes.values() for s in r})
        self._site_index = {s: i for i, s in enumerate(sites)}
        self._frame_ids = [self.model.getFrameId(s, pin.FrameType.OP_FRAME) for s in sites]
        # Segments as (muscle, start site index, end site index).
        self._segments = np.array(
            [
                (m, self._site_index[a], self._site_index[b])
                for m, name in enumerate(self.muscle_names)
                for a, b in zip(routes[name][:-1], routes[name][1:], strict=True)
            ]
        )
        self.offset = np.zeros(self.n_muscles) if offset is None else np.asarray(offset, float)
        if self.offset.shape != (self.n_muscles,) or not np.all(np.isfinite(self.offset)):
            raise InvalidInputError(f"offset must be {self.n_muscles} finite lengths [m], got {offset!r}")
        self._chain = _SerialChain.from_pinocchio(self.model, self._frame_ids)

    def __repr__(self) -> str:
        return f"GeometricModel(design={self.design.name!r}, offset_mm={np.round(self.offset * 1e3, 1)})"

    def with_zero_offset(self, zero_posture_lengths: np.ndarray) -> GeometricModel:
        """Copy whose offset maps h_geo(0) onto the body's zero-posture motor lengths [m]."""
        try:
            offset = np.asarray(zero_posture_lengths, float) - self.lengths(np.zeros(self.n_joints))
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"zero_posture_lengths must be {self.n_muscles} lengths [m], got {zero_posture_lengths!r}"
            ) from exc
        return GeometricModel(self.design, offset)

    def site_positions(self, theta: np.ndarray) -> np.ndarray:
        """Muscle site positions in the torso frame [m], (n_sites, 3), at one posture (n_joints,)."""
        theta = _postures(theta, self.n_joints)
        if theta.ndim != 1:
            raise InvalidInputError(f"theta must have shape ({self.n_joints},) [rad] here, got {theta.shape}")
        pin.framesForwardKinematics(self.model, self.data, theta)
        return np.array([self.data.oMf[f].translation for f in self._frame_ids])

    def lengths(self, theta: np.ndarray) -> np.ndarray:
        """h_geo(θ) [m]: (J,) → (M,) or batched (N, J) → (N, M) (vectorised forward kinematics)."""
        theta = _postures(theta, self.n_joints)
        batch = np.atleast_2d(theta)
        if batch.shape[0] < 4:  # NumPy overhead dominates tiny batches: Pinocchio is faster there
            out = np.array([self.lengths_pinocchio(q) for q in batch])
            return out[0] if theta.ndim == 1 else out
        p = self._chain.site_positions(batch)  # (N, n_sites, 3)
        m, a, b = self._segments.T
        seg = np.linalg.norm(p[:, b] - p[:, a], axis=2)  # (N, n_segments)
        out = np.zeros((batch.shape[0], self.n_muscles))
        np.add.at(out.T, m, seg.T)
        return out[0] if theta.ndim == 1 else out

    def lengths_pinocchio(self, theta: np.ndarray) -> np.ndarray:
        """h_geo(θ) for one posture (n_joints,) through Pinocchio's own kinematics (reference for tests)."""
        out = np.zeros(self.n_muscles)
        m, a, b = self._segments.T
        p = self.site_positions(theta)
        np.add.at(out, m, np.linalg.norm(p[b] - p[a], axis=1))
        return out

    def motor_lengths(self, theta: np.ndarray) -> np.ndarray:
        """h_geo(θ) + offset [m]: the motor lengths the design predicts for posture θ."""
        return self.lengths(theta) + self.offset

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """Muscle Jacobian ∂h_geo/∂θ [m/rad]: (J,) → (M, J) or batched (N, J) → (N, M, J) (J joints, M muscles).

        Vectorised: ∂p_site/∂θ_j = a_j × (p_site − p_j) for every hinge j on the site's chain.
        """
        theta = _postures(theta, self.n_joints)
        batch = np.atleast_2d(theta)
        if batch.shape[0] < 16:  # NumPy overhead dominates small batches: Pinocchio is faster there
            return self.jacobian_pinocchio(theta)
        pos, dpos = self._chain.site_positions_and_jacobians(batch)  # (N, S, 3), (N, S, 3, J)
        m, a, b = self._segments.T
        d = pos[:, b] - pos[:, a]
        u = d / np.linalg.norm(d, axis=2, keepdims=True)  # (N, G, 3)
        seg = np.einsum("ngk,ngkj->ngj", u, dpos[:, b] - dpos[:, a])  # (N, G, J)
        out = np.zeros((batch.shape[0], self.n_muscles, self.n_joints))
        np.add.at(out.transpose(1, 0, 2), m, seg.transpose(1, 0, 2))
        return out[0] if theta.ndim == 1 else out

    def motor_lengths_and_jacobian(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Motor lengths h_geo(θ) + offset [m] (N, M) and ∂h_geo/∂θ [m/rad] (N, M, J) of postures (N, J) in one
        pass (J joints, M muscles): one vectorised forward kinematics for both, no loop over sites or segments (for
        iterative fits of a few postures, where `motor_lengths` and `jacobian` each pay the per-call overhead)."""
        batch = np.atleast_2d(_postures(theta, self.n_joints))
        pos, dpos = self._chain.site_positions_and_jacobians_stacked(batch)  # (S, N, 3), (S, N, 3, J)
        m, a, b = self._segments.T
        d = pos[b] - pos[a]  # (G, N, 3)
        seg = np.sqrt(np.einsum("gnk,gnk->gn", d, d))
        seg_jac = np.einsum("gnk,gnkj->gnj", d / seg[..., None], dpos[b] - dpos[a])
        if not hasattr(self, "_incidence"):
            self._incidence = np.zeros((self.n_muscles, len(m)))
            self._incidence[m, np.arange(len(m))] = 1.0
        return (self._incidence @ seg).T + self.offset, np.einsum("mg,gnj->nmj", self._incidence, seg_jac)

    def jacobian_pinocchio(self, theta: np.ndarray) -> np.ndarray:
        """∂h_geo/∂θ through Pinocchio's frame Jacobians, (J,) or (N, J) (reference for tests)."""
        theta = _postures(theta, self.n_joints)
        batch = np.atleast_2d(theta)
        out = np.zeros((batch.shape[0], self.n_muscles, self.n_joints))
        for i, q in enumerate(batch):
            pin.computeJointJacobians(self.model, self.data, q)
            pin.updateFramePlacements(self.model, self.data)
            pos = np.array([self.data.oMf[f].translation for f in self._frame_ids])
            jac = np.array(
                [pin.getFrameJacobian(self.model, self.data, f, pin.LOCAL_WORLD_ALIGNED)[:3] for f in self._frame_ids]
            )  # (n_sites, 3, J)
            for m, a, b in self._segments:
                d = pos[b] - pos[a]
                u = d / np.linalg.norm(d)
                out[i, m] += u @ (jac[b] - jac[a])
        return out[0] if theta.ndim == 1 else out


class _SerialChain:
    """Vectorised forward kinematics of the design's serial chain of axis-aligned hinges.

    Read from the Pinocchio model (joint placements, axes, site frames); positions in the torso
    frame [m]. Pinocchio itself evaluates one posture per call, this evaluates N at once.
    """

    _AXES: ClassVar[dict[str, int]] = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}

    def __init__(self, parents, placements, axes, site_joint, site_local) -> None:
        self.parents, self.placements, self.axes = parents, placements, axes
        self.site_joint, self.site_local = site_joint, site_local

    @classmethod
    def from_pinocchio(cls, model: pin.Model, frame_ids: list[int]) -> _SerialChain:
        parents, placements, axes = [], [], []
        for i in range(1, model.njoints):
            name = model.joints[i].shortname()
            if name not in cls._AXES:
                raise OlfcError(f"joint {model.names[i]!r} is {name}; the design needs axis-aligned hinges")
            parents.append(model.parents[i])
            placements.append((model.jointPlacements[i].rotation.copy(), model.jointPlacements[i].translation.copy()))
            axes.append(cls._AXES[name])
        site_joint = np.array([model.frames[f].parentJoint for f in frame_ids])
        site_local = [
            (model.frames[f].placement.rotation.copy(), model.frames[f].placement.translation.copy()) for f in frame_ids
        ]
        return cls(parents, placements, axes, site_joint, site_local)

    def joint_frames(self, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """World rotation (N, 3, 3) and position (N, 3) of every joint frame (index 0 = universe)."""
        n = q.shape[0]
        frames = [(np.broadcast_to(np.eye(3), (n, 3, 3)), np.zeros((n, 3)))]
        for j, (parent, (R_pj, p_pj), axis) in enumerate(zip(self.parents, self.placements, self.axes, strict=True)):
            R_p, p_p = frames[parent]
            c, s = np.cos(q[:, j]), np.sin(q[:, j])
            R_axis = np.zeros((n, 3, 3))
            i1, i2 = [k for k in range(3) if k != axis]
            R_axis[:, axis, axis] = 1.0
            R_axis[:, i1, i1], R_axis[:, i2, i2] = c, c
            sign = 1.0 if axis != 1 else -1.0  # Ry has the sine signs swapped
            R_axis[:, i1, i2], R_axis[:, i2, i1] = -sign * s, sign * s
            R_joint = R_p @ R_pj
            frames.append((R_joint @ R_axis, p_p + R_p @ p_pj))
        return frames

    def site_positions_and_jacobians(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Site positions (N, S, 3) [m] and ∂p/∂q (N, S, 3, J) [m/rad] at postures q (N, J)."""
        frames = self.joint_frames(q)
        n, n_sites = q.shape[0], len(self.site_local)
        pos = np.empty((n, n_sites, 3))
        jac = np.zeros((n, n_sites, 3, len(self.axes)))
        for k, (joint, (_, p_local)) in enumerate(zip(self.site_joint, self.site_local, strict=True)):
            R, p = frames[joint]
            pos[:, k] = p + R @ p_local
            j = joint
            while j > 0:  # every hinge between the site and the universe
                R_j, p_j = frames[j]
                jac[:, k, :, j - 1] = np.cross(R_j[:, :, self.axes[j - 1]], pos[:, k] - p_j)
                j = self.parents[j - 1]
        return pos, jac

    def site_positions_and_jacobians_stacked(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Site positions (S, N, 3) [m] and ∂p/∂q (S, N, 3, J) [m/rad] at postures q (N, J), site-major, without a
        loop over sites (the hinge-ancestry mask and the site placements are cached)."""
        if not hasattr(self, "_ancestry"):
            self._ancestry = np.zeros((len(self.site_local), len(self.axes)))
            for k, joint in enumerate(self.site_joint):
                j = joint
                while j > 0:
                    self._ancestry[k, j - 1] = 1.0
                    j = self.parents[j - 1]
            self._local = np.array([p for _, p in self.site_local])  # (S, 3)
        n = q.shape[0]
        R = np.empty((len(self.axes) + 1, n, 3, 3))  # joint frames as in `joint_frames`, hinge turns applied by
        P = np.empty((len(self.axes) + 1, n, 3))  # mixing two columns (no (N, 3, 3) axis rotations built)
        R[0], P[0] = np.eye(3), 0.0
        c, s = np.cos(q), np.sin(q)
        for j, (parent, (R_pj, p_pj), axis) in enumerate(zip(self.parents, self.placements, self.axes, strict=True)):
            R0 = R[parent] @ R_pj
            P[j + 1] = P[parent] + R[parent] @ p_pj
            i1, i2 = [k for k in range(3) if k != axis]
            ss = (1.0 if axis != 1 else -1.0) * s[:, j, None]  # Ry has the sine signs swapped
            cc = c[:, j, None]
            R[j + 1, :, :, axis] = R0[:, :, axis]
            R[j + 1, :, :, i1] = cc * R0[:, :, i1] + ss * R0[:, :, i2]
            R[j + 1, :, :, i2] = cc * R0[:, :, i2] - ss * R0[:, :, i1]
        pos = P[self.site_joint] + np.einsum("snab,sb->sna", R[self.site_joint], self._local)
        axis = np.stack([R[j + 1, :, :, ax] for j, ax in enumerate(self.axes)])  # (J, N, 3) world hinge axes
        lever = pos[:, None] - P[None, 1:]  # (S, J, N, 3)
        a, b = axis[None], lever  # a × b without np.cross's overhead
        jac = a[..., [1, 2, 0]] * b[..., [2, 0, 1]] - a[..., [2, 0, 1]] * b[..., [1, 2, 0]]
        jac *= self._ancestry[:, :, None, None]  # (S, J, N, 3)
        return pos, jac.transpose(0, 2, 3, 1)

    def site_positions(self, q: np.ndarray) -> np.ndarray:
        """Site positions (N, n_sites, 3) [m] at postures q (N, J)."""
        frames = self.joint_frames(q)
        out = np.empty((q.shape[0], len(self.site_local), 3))
        for k, (joint, (_, p_local)) in enumerate(zip(self.site_joint, self.site_local, strict=True)):
            R, p = frames[joint]
            out[:, k] = p + R @ p_local
        return out
