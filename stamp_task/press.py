"""The force press: muscle tensions that make the stamp face push on the paper with a given wrench.

A length-offset press (the IK pose below the paper minus the IK pose at the paper, sent as a length change) asks the
arm to move; in contact the arm cannot, and the model error of that offset becomes a lateral force that slides the
face over the paper. A force press instead asks for tensions: the extra joint torque τ = Jp(θ)ᵀ F + Jw(θ)ᵀ M that
makes the face push with force F [N] and moment M [N·m] about its centre (body frame), met by tension changes Δf with
−G(θ)ᵀ Δf = τ (G = ∂l/∂θ of the design model, [m/rad]; a tension f shortens its muscle, so its torque is −Gᵀ f).
The model error then only tilts the force a little, which the face's friction on the paper holds.

Tensions become length commands through the nominal wire law: a muscle whose joints do not move (the face is held
by the paper) changes its tension when its reference length changes by −(x(f_target) − x(f_now)), x = elongation.
The routine repeats that step with the measured tensions (a tension servo), because a slack muscle's slack is
unknown.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear

from olfc.errors import OlfcError
from olfc.geometric import GeometricModel
from olfc.sim.muscle import WireLaw
from stamp_task.targets import StampIK

__all__ = ["PressPlan", "press_tensions", "tension_length_delta"]


@dataclass(frozen=True)
class PressPlan:
    """Target tensions [N] (10,), the joint torque they add [N·m] (5,), the torque asked for (5,) and the residual."""

    tension: np.ndarray
    torque: np.ndarray
    torque_wanted: np.ndarray
    residual: float


def press_tensions(
    geo: GeometricModel,
    ik: StampIK,
    theta: np.ndarray,
    tension_now: np.ndarray,
    force: np.ndarray,
    moment: np.ndarray | None = None,
    min_tension: float = 2.0,
    max_tension: float = 400.0,
) -> PressPlan:
    """Tensions [N] (10,) that add the torque of the face wrench (`force` [N], `moment` [N·m], body frame, what the
    face exerts on the paper) at θ [rad] to the present tensions, within [min_tension, max_tension] per muscle and
    with the smallest change (least squares; co-contraction is not added unless the bounds need it)."""
    theta = np.asarray(theta, float)
    f = np.asarray(tension_now, float)
    force = np.asarray(force, float)
    moment = np.zeros(3) if moment is None else np.asarray(moment, float)
    if not all(np.isfinite(v).all() for v in (theta, f, force, moment)):
        raise OlfcError("press_tensions needs finite θ, tensions, force and moment")
    if not 0 <= min_tension < max_tension:
        raise OlfcError(f"tension bounds must satisfy 0 <= min < max, got {min_tension}, {max_tension}")
    Jp, Jw = ik.face_jacobians(theta)
    tau = Jp.T @ force + Jw.T @ moment
    G = geo.jacobian(theta)  # (10, 5) [m/rad]
    hi = max_tension - f  # Δf bounds: every muscle ends within [min_tension, max_tension]
    lo = np.minimum(min_tension - f, hi)
    reg = 1e-4  # [m]: picks the smallest Δf among the exact solutions
    A = np.vstack([-G.T, reg * np.eye(len(f))])
    b = np.concatenate([tau, np.zeros(len(f))])
    sol = lsq_linear(A, b, bounds=(lo, hi))
    df = sol.x
    torque = -G.T @ df
    return PressPlan(f + df, torque, tau, float(np.linalg.norm(torque - tau)))


def tension_length_delta(
    tension_now: np.ndarray, tension_target: np.ndarray, wire: WireLaw | None = None, slack_step: float = 0.002
) -> np.ndarray:
    """Reference-length change [m] (10,) that takes each muscle from its measured tension to the target at fixed joint
    angles: −(x(f_target) − x(f_now)). A slack muscle (below 1 N) that should carry tension is wound `slack_step` [m]
    further, since its slack is unknown."""
    wire = wire or WireLaw()
    f = np.asarray(tension_now, float)
    ft = np.asarray(tension_target, float)
    dl = -(wire.elongation(ft) - wire.elongation(f))
    slack = (f < 1.0) & (ft > f + 1.0)
    dl[slack] -= slack_step
    return dl
