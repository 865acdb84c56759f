"""Forward and inverse kinematics of the design arm (Pinocchio on the design MJCF).

Frames: body (torso) frame = Pinocchio world; the hand frame is the design `hand` body. θ in rad,
positions in m. IK minimises the weighted 6D pose error log6(T_hand⁻¹ T_target) with pink (a `FrameTask` with
per-axis costs, the joint limits as QP constraints: `stamp_task.differential_ik`). A 5-DOF arm cannot match
every 6D pose: `success` means converged with a residual under the tolerances, not an exact match.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from olfc.design import DESIGN_MJCF, get_design
from olfc.errors import OlfcError
from stamp_task.differential_ik import DEFAULT_QP_SOLVER, DifferentialIK

__all__ = ["ArmKinematics", "IKConfig", "IKResult", "KinematicsError"]


class KinematicsError(OlfcError):
    """Bad kinematics input (unknown frame, wrong shape, non-finite values)."""


@dataclass(frozen=True)
class IKConfig:
    """6D pose IK settings.

    weights: per-component costs of the pose error (vx, vy, vz [cost/m], wx, wy, wz [cost/rad]) in the hand frame
        (pink's FrameTask position and orientation costs); the default trusts orientation (independent of link
        lengths) more than position.
    damping: Tikhonov weight μ [cost²/rad²] of the step; lm_damping: Levenberg-Marquardt weight ν [1/rad²] (the step
    is damped by μ + ν‖We‖²); step_tol: stop when ||Δθ|| < step_tol [rad];
    max_iterations: cap; limit_gain: fraction of the distance to a joint limit one step may cover;
    solver: the qpsolvers backend. position_tol [m], rotation_tol [rad]: residuals allowed for `success`.
    """

    weights: tuple[float, ...] = (0.3, 0.3, 0.3, 1.0, 1.0, 1.0)
    damping: float = 1e-6
    lm_damping: float = 0.1
    step_tol: float = 1e-7
    max_iterations: int = 200
    limit_gain: float = 0.5
    solver: str = DEFAULT_QP_SOLVER
    position_tol: float = 0.015
    rotation_tol: float = np.deg2rad(3.0)


@dataclass(frozen=True)
class IKResult:
    """IK outcome: joint angles `q` [rad] (5,), weighted residual norm `error`, `iterations`, `success`,
    and the residual split into `position_error` [m] and `rotation_error` [rad]."""

    q: np.ndarray
    error: float
    iterations: int
    success: bool
    position_error: float
    rotation_error: float


class ArmKinematics:
    """FK, frame Jacobians and IK of the design model for one frame (default: the hand)."""

    def __init__(self, design: Path = DESIGN_MJCF, frame: str = "hand") -> None:
        self.model = pin.buildModelFromMJCF(str(design))
        names = tuple(self.model.names[i] for i in range(1, self.model.njoints))
        want = get_design().joint_names  # the stamp scene's arm: the default design
        if names != want:
            raise KinematicsError(f"design joints {names} do not match {want}")
        if not self.model.existFrame(frame):
            raise KinematicsError(f"the design model has no frame {frame!r}")
        self.data = self.model.createData()
        self.frame = frame
        self.frame_id = self.model.getFrameId(frame)
        self.lower = self.model.lowerPositionLimit.copy()
        self.upper = self.model.upperPositionLimit.copy()
        self._solvers: dict[IKConfig, DifferentialIK] = {}

    def __repr__(self) -> str:
        return f"ArmKinematics(frame={self.frame!r}, nq={self.model.nq})"

    def _q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.model.nq,) or not np.isfinite(q).all():
            raise KinematicsError(f"q must be {self.model.nq} finite joint angles [rad], got {q!r}")
        return q

    def fk(self, q: np.ndarray) -> np.ndarray:
        """T_body_frame (4, 4) [m] at joint angles `q` [rad]."""
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        return self.data.oMf[self.frame_id].homogeneous.copy()

    def pose_error(self, q: np.ndarray, T_target: np.ndarray) -> np.ndarray:
        """e = log6(T_frame(q)⁻¹ · T_target) (6,): (translation [m], rotation [rad]) in the frame."""
        M = pin.SE3(np.asarray(T_target, float))
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        return pin.log6(self.data.oMf[self.frame_id].actInv(M)).vector

    def pose_error_jacobian(self, q: np.ndarray, T_target: np.ndarray) -> np.ndarray:
        """∂e/∂q (6, 5) of `pose_error`."""
        q = self._q(q)
        M = pin.SE3(np.asarray(T_target, float))
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        J = pin.getFrameJacobian(self.model, self.data, self.frame_id, pin.LOCAL)
        iMd = self.data.oMf[self.frame_id].actInv(M)
        return -pin.Jlog6(iMd.inverse()) @ J

    def ik(self, T_target: np.ndarray, q0: np.ndarray, config: IKConfig | None = None) -> IKResult:
        """Joint angles whose frame pose best matches `T_target` (4, 4), from the initial guess `q0` [rad]."""
        cfg = config or IKConfig()
        T_target = np.asarray(T_target, float)
        if T_target.shape != (4, 4) or not np.isfinite(T_target).all():
            raise KinematicsError(f"T_target must be a finite 4x4 transform, got shape {T_target.shape}")
        W = np.asarray(cfg.weights, float)
        if W.shape != (6,) or (W < 0).any():
            raise KinematicsError(f"IKConfig.weights must be 6 costs >= 0, got {cfg.weights!r}")
        if cfg not in self._solvers:
            self._solvers[cfg] = DifferentialIK(
                self.model,
                self.frame,
                tuple(W[:3]),
                tuple(W[3:]),
                cfg.damping,
                cfg.lm_damping,
                cfg.step_tol,
                cfg.max_iterations,
                cfg.limit_gain,
                cfg.solver,
            )
        fixed = self._solvers[cfg].solve(self._q(q0), pin.SE3(T_target))
        e = self.pose_error(fixed.q, T_target)
        pos, rot = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
        success = fixed.converged and pos <= cfg.position_tol and rot <= cfg.rotation_tol
        return IKResult(fixed.q, float(np.linalg.norm(W * e)), fixed.iterations, success, pos, rot)

    def joint_std(self, q: np.ndarray, pose_std: np.ndarray, config: IKConfig | None = None) -> np.ndarray:
        """Predicted std [rad] (5,) of IK joint angles from pose noise `pose_std` (6,) [m, rad] at `q`.

        Large values flag ill-conditioned postures (e.g. a nearly straight elbow).
        """
        cfg = config or IKConfig()
        W = np.asarray(cfg.weights, float)
        J = W[:, None] * self.pose_error_jacobian(q, self.fk(q))
        Jp = np.linalg.pinv(J)
        cov = Jp @ np.diag((W * np.asarray(pose_std, float)) ** 2) @ Jp.T
        return np.sqrt(np.clip(np.diag(cov), 0.0, None))
