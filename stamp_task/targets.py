"""Stamp targets: x_place / x_ref from the desk marker, and θ_ref by 5-constraint IK.

Frames: body (torso) frame, x forward, y left, z up; units m, rad. The desk marker pose
T_body_marker comes from one observation with the arm resting (the hand later hides the marker).
x_place is the point on the paper `place_offset` (50 mm) from the marker centre toward the robot
(the horizontal direction from the marker to the body origin), on the paper surface (the marker plate
is `marker_thickness` thick above the paper). x_ref is `approach_height` (50 mm) above x_place.

θ_ref solves five constraints with the design kinematics: the stamp face centre at the target point
(3) and the stamp axis (hand +x, which points from the face up the handle) vertical (2), with pink: a
`FrameTask` on a `stamp_face` frame (the hand frame moved to the face centre) whose orientation cost is zero
about the stamp axis, the joint limits as QP constraints (`stamp_task.differential_ik`). A target that
cannot be met within tolerance is an `UnreachableTargetError`, raised before anything moves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from calibration.transforms import rotation_about, rotation_between
from olfc.errors import OlfcError
from stamp_task.differential_ik import DEFAULT_QP_SOLVER, DifferentialIK
from stamp_task.kinematics import ArmKinematics

__all__ = [
    "StampIK",
    "StampIKResult",
    "StampTargets",
    "TargetConfig",
    "UnreachableTargetError",
    "stamp_targets",
]


class UnreachableTargetError(OlfcError):
    """The stamp target cannot be reached within the joint limits (residual above tolerance)."""


@dataclass(frozen=True)
class TargetConfig:
    """Target geometry [m]: distance of x_place from the marker toward the robot, x_ref above x_place,
    and the marker plate thickness above the paper surface."""

    place_offset: float = 0.05
    approach_height: float = 0.05
    marker_thickness: float = 0.001


@dataclass(frozen=True)
class StampTargets:
    """x_place, x_ref [m] (3,) in the body frame and the marker position they were built from."""

    x_place: np.ndarray
    x_ref: np.ndarray
    marker_position: np.ndarray
    toward_robot: np.ndarray


def stamp_targets(T_body_marker: np.ndarray, config: TargetConfig | None = None) -> StampTargets:
    """x_place: `place_offset` from the marker centre horizontally toward the body origin, on the paper;
    x_ref: `approach_height` above x_place. `T_body_marker` (4, 4) [m]."""
    cfg = config or TargetConfig()
    T = np.asarray(T_body_marker, float)
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise OlfcError(f"T_body_marker must be a finite 4x4 transform, got shape {T.shape}")
    p = T[:3, 3]
    toward = -np.array([p[0], p[1], 0.0])
    n = float(np.linalg.norm(toward))
    if n < 1e-6:
        raise OlfcError(f"desk marker at {p} is above the body origin: no direction toward the robot")
    toward /= n
    x_place = p + cfg.place_offset * toward - np.array([0.0, 0.0, cfg.marker_thickness])
    x_ref = x_place + np.array([0.0, 0.0, cfg.approach_height])
    return StampTargets(x_place, x_ref, p.copy(), toward)


@dataclass(frozen=True)
class StampIKResult:
    """θ [rad] (5,), face-centre position residual [m], stamp-axis tilt from vertical [rad], iterations,
    smallest distance to a joint limit [rad]."""

    theta: np.ndarray
    position_error: float
    tilt: float
    iterations: int
    limit_margin: float


class StampIK:
    """5-constraint IK for the stamp (design kinematics): face centre position + stamp axis vertical.

    `face_center_hand` [m] (3,) is the stamp face centre in the hand frame; the stamp axis is hand +x.
    `tilt` (rx, ry) [rad] asks for the axis tilted about body x then y (used for rocking).
    Each iteration aims the face frame at the target point with its axis turned onto the desired one by the
    smallest rotation, so the orientation error holds only the axis' tilt (cost `tilt_cost` [cost/rad] on the
    two axes across the stamp axis, zero about it; position cost 1 [cost/m]; no Levenberg-Marquardt damping by
    default: on `stamp-ik-compare`'s targets ν = 0.1 failed 56 of 200 single solves from random starts, ν = 0
    31). When the solve from θ0 misses the tolerances, it is repeated from `restarts` postures drawn uniformly
    within the joint limits (`restart_seed`, the same draws every call) and the best result is kept.
    """

    def __init__(
        self,
        face_center_hand: np.ndarray,
        kinematics: ArmKinematics | None = None,
        position_tol: float = 1e-4,
        tilt_tol: float = np.deg2rad(0.1),
        damping: float = 1e-6,
        lm_damping: float = 0.0,
        max_iterations: int = 300,
        tilt_cost: float = 1.0,
        restarts: int = 6,
        restart_seed: int = 0,
        solver: str = DEFAULT_QP_SOLVER,
    ) -> None:
        self.kin = kinematics or ArmKinematics()
        self.face = np.asarray(face_center_hand, float)
        self.position_tol, self.tilt_tol = position_tol, tilt_tol
        self.damping, self.max_iterations = damping, max_iterations
        self.restarts, self.restart_seed = restarts, restart_seed
        model = pin.Model(self.kin.model)  # a copy with the face frame; the kinematics' model stays as designed
        hand = model.frames[self.kin.frame_id]
        placement = hand.placement * pin.SE3(np.eye(3), self.face)
        model.addFrame(pin.Frame("stamp_face", hand.parentJoint, self.kin.frame_id, placement, pin.FrameType.OP_FRAME))
        orientation_cost = (0.0, tilt_cost, tilt_cost)  # nothing about the stamp axis (hand x)
        self.solver = DifferentialIK(
            model, "stamp_face", 1.0, orientation_cost, damping, lm_damping, 1e-9, max_iterations, 0.5, solver
        )

    def __repr__(self) -> str:
        return f"StampIK(face_center_hand_mm={np.round(self.face * 1e3, 1).tolist()}, restarts={self.restarts})"

    def face_pose(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(face centre [m] (3,), stamp axis unit vector (3,)) in the body frame at θ [rad]."""
        T = self.kin.fk(theta)
        return T[:3, :3] @ self.face + T[:3, 3], T[:3, 0].copy()

    @staticmethod
    def axis_for(tilt: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """Desired stamp axis: +z tilted by rx about x, then ry about y [rad]."""
        rx, ry = tilt
        return rotation_about("y", ry) @ rotation_about("x", rx) @ np.array([0.0, 0.0, 1.0])

    def _face_and_jacobians(self, theta: np.ndarray):
        """Face centre p [m] (3,), stamp axis a (3,) and their Jacobians ∂p/∂θ [m/rad], ∂a/∂θ [1/rad] (3, 5)."""
        kin = self.kin
        pin.computeJointJacobians(kin.model, kin.data, theta)
        pin.updateFramePlacements(kin.model, kin.data)
        M = kin.data.oMf[kin.frame_id]
        J = pin.getFrameJacobian(kin.model, kin.data, kin.frame_id, pin.LOCAL_WORLD_ALIGNED)
        r_face = M.rotation @ self.face
        a = M.rotation[:, 0]
        Jv, Jw = J[:3], J[3:]
        Jp = Jv - pin.skew(r_face) @ Jw  # d(p) = v + ω × r
        Ja = -pin.skew(a) @ Jw  # d(a) = ω × a
        return M.translation + r_face, a, Jp, Ja

    def face_jacobians(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(∂p/∂θ [m/rad], ω/θ̇ [1]) (3, 5) each at θ [rad]: the face centre's linear and the hand's angular
        Jacobian in the body frame; a face wrench (F [N], M [N·m]) needs the joint torque Jpᵀ F + Jwᵀ M."""
        kin = self.kin
        theta = np.asarray(theta, float)
        _, _, Jp, _ = self._face_and_jacobians(theta)
        J = pin.getFrameJacobian(kin.model, kin.data, kin.frame_id, pin.LOCAL_WORLD_ALIGNED)
        return Jp, J[3:].copy()

    def pose_jacobian(self, theta: np.ndarray) -> np.ndarray:
        """(5, 5) Jacobian at θ [rad] of the five IK constraints for a vertical axis: face centre x, y, z [m] and the
        axis' x, y components; its inverse gives the joint direction [rad/m] that moves the face along one body
        axis with the others and the tilt held (first order)."""
        _, _, Jp, Ja = self._face_and_jacobians(np.asarray(theta, float))
        return np.vstack([Jp, Ja[:2]])

    def _solve_from(self, q0: np.ndarray, x_target: np.ndarray, axis: np.ndarray) -> StampIKResult:
        def aim(T_world_face: pin.SE3) -> pin.SE3:  # the face frame turned onto the axis, moved onto the point
            return pin.SE3(rotation_between(T_world_face.rotation[:, 0], axis) @ T_world_face.rotation, x_target)

        fixed = self.solver.solve(q0, aim)
        p, a = self.face_pose(fixed.q)
        lo, hi = self.kin.lower, self.kin.upper
        return StampIKResult(
            fixed.q,
            float(np.linalg.norm(p - x_target)),
            float(np.arccos(np.clip(a @ axis, -1.0, 1.0))),
            fixed.iterations,
            float(np.min(np.minimum(fixed.q - lo, hi - fixed.q))),
        )

    def _met(self, r: StampIKResult) -> bool:
        return r.position_error <= self.position_tol and r.tilt <= self.tilt_tol

    def solve(
        self, x_target: np.ndarray, theta0: np.ndarray, tilt: tuple[float, float] = (0.0, 0.0), check: bool = True
    ) -> StampIKResult:
        """θ with the face centre at `x_target` [m] (3,) and the axis along `axis_for(tilt)`, from `theta0` [rad].

        Raises `UnreachableTargetError` (if `check`) when the residual stays above tolerance.
        """
        x_target = np.asarray(x_target, float)
        if x_target.shape != (3,) or not np.isfinite(x_target).all():
            raise OlfcError(f"x_target must be 3 finite coordinates [m], got {x_target!r}")
        axis = self.axis_for(tilt)
        best = self._solve_from(np.asarray(theta0, float), x_target, axis)
        if not self._met(best) and self.restarts > 0:
            rng = np.random.default_rng(self.restart_seed)
            for q0 in rng.uniform(self.kin.lower, self.kin.upper, size=(self.restarts, len(self.kin.lower))):
                r = self._solve_from(q0, x_target, axis)
                if _score(r) < _score(best):
                    best = r
                if self._met(best):
                    break
        if check and not self._met(best):
            raise UnreachableTargetError(
                f"stamp target {np.round(x_target * 1e3, 1).tolist()} mm is unreachable within the joint limits: "
                f"residual {best.position_error * 1e3:.1f} mm, axis tilt {np.rad2deg(best.tilt):.1f} deg"
            )
        return best


def _score(r: StampIKResult) -> float:
    return r.position_error + 0.05 * r.tilt
