"""The hand-written damped-least-squares IK, kept only as the baseline of `stamp-ik-compare`.

Both solvers work on the same design kinematics (`ArmKinematics`) and the same problems as the pink ones:
the weighted 6D hand pose (`dls_pose_ik`, as `ArmKinematics.ik`) and the 5-constraint stamp pose
(`dls_stamp_ik`, as `StampIK.solve`). One iteration is dq = Jᵀ(JJᵀ + λ²I)⁻¹e, then θ ← clip(θ + dq) to the
joint limits; it stops when ‖Δθ‖ is small. The stamp solver restarts, when θ0 misses the tolerances, from three
fixed stamp-like postures, which it needs because clipping to a limit stalls it there. Units: m, rad.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from stamp_task.kinematics import ArmKinematics, IKConfig, IKResult
from stamp_task.targets import StampIK, StampIKResult

__all__ = ["STAMP_RESTARTS_DEG", "dls_pose_ik", "dls_stamp_ik"]

#: The fixed restart postures [deg] of the DLS stamp solver (the face-down pose needs a bent elbow).
STAMP_RESTARTS_DEG = ((30, 0, -20, -100, 20), (40, -5, -30, -110, 40), (20, 10, -10, -90, 0))


def dls_pose_ik(kin: ArmKinematics, T_target: np.ndarray, q0: np.ndarray, cfg: IKConfig, damping: float = 1e-3):
    """DLS on the weighted 6D pose error of `kin`'s frame toward `T_target` (4, 4) from `q0` [rad] → `IKResult`."""
    W = np.asarray(cfg.weights, float)
    q = np.clip(np.asarray(q0, float), kin.lower, kin.upper)
    it = 0
    for it in range(1, cfg.max_iterations + 1):  # noqa: B007 (it is used after the loop)
        e = W * kin.pose_error(q, T_target)
        J = W[:, None] * kin.pose_error_jacobian(q, T_target)
        dq = -J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(6), e)
        q_new = np.clip(pin.integrate(kin.model, q, dq), kin.lower, kin.upper)
        step = float(np.linalg.norm(q_new - q))
        q = q_new
        if step < cfg.step_tol:
            break
    e = kin.pose_error(q, T_target)
    pos, rot = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
    converged = it < cfg.max_iterations
    success = converged and pos <= cfg.position_tol and rot <= cfg.rotation_tol
    return IKResult(q, float(np.linalg.norm(W * e)), it, success, pos, rot)


def dls_stamp_ik(
    ik: StampIK,
    x_target: np.ndarray,
    theta0: np.ndarray,
    tilt: tuple[float, float] = (0.0, 0.0),
    restarts: bool = True,
    damping: float = 1e-3,
) -> StampIKResult:
    """DLS on the 5 stamp constraints of `ik` (face centre at `x_target` [m], axis along `ik.axis_for(tilt)`) from
    `theta0` [rad], then (if `restarts`) from `STAMP_RESTARTS_DEG` until the tolerances are met; the best result."""
    axis = ik.axis_for(tilt)
    B = _orthonormal_complement(axis)
    lo, hi = ik.kin.lower, ik.kin.upper
    starts = [np.asarray(theta0, float)] + ([np.deg2rad(d) for d in STAMP_RESTARTS_DEG] if restarts else [])
    best = None
    for start in starts:
        q = np.clip(start, lo, hi)
        it = 0
        for it in range(1, ik.max_iterations + 1):  # noqa: B007
            p, a, Jp, Ja = ik._face_and_jacobians(q)
            e = np.concatenate([p - x_target, B.T @ a])
            Jac = np.vstack([Jp, B.T @ Ja])
            dq = -Jac.T @ np.linalg.solve(Jac @ Jac.T + damping**2 * np.eye(len(e)), e)
            q_new = np.clip(q + dq, lo, hi)
            step = float(np.linalg.norm(q_new - q))
            q = q_new
            if step < 1e-9:
                break
        p, a = ik.face_pose(q)
        res = StampIKResult(
            q,
            float(np.linalg.norm(p - x_target)),
            float(np.arccos(np.clip(a @ axis, -1.0, 1.0))),
            it,
            float(np.min(np.minimum(q - lo, hi - q))),
        )
        if best is None or _score(res) < _score(best):
            best = res
        if res.position_error <= ik.position_tol and res.tilt <= ik.tilt_tol:
            break
    assert best is not None
    return best


def _score(r: StampIKResult) -> float:
    return r.position_error + 0.05 * r.tilt


def _orthonormal_complement(axis: np.ndarray) -> np.ndarray:
    """(3, 2) orthonormal basis of the plane orthogonal to the unit vector `axis`."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    return np.column_stack([u, v])
