"""Fine placement: the last millimetres above the paper in task space, with a learned (secant) gain, and the
upward dither that erases joint friction there without touching the paper.

The joint-space feedback (θ_cur → OLFC Δl → θ_ref) is accurate to about a degree, and a degree at the elbow is
5–8 mm at the stamp face; near the paper its small corrections also fall inside the joint-friction dead band.
On the measured runs the face hunted 5–12 mm around x_place at the last level above the paper, and the print
landed where the hunt stopped. The fine placement closes the loop on the vision-measured face position instead:

    u = gain · B⁻¹ (x_target − x_face)          (task-space move [m], body frame, ‖u‖ ≤ max_step)
    Δl = G(θ) · J⁻¹(θ)[:, :3] · u               (design model: length change that moves the face by u,
                                                 tilt held; G = ∂l/∂θ [m/rad], J the 5-constraint Jacobian)

B (3×3) maps the commanded face move to the observed one; it starts at the identity (the design model) and is
corrected after every dithered move by Broyden's rank-one update, B += (Δx − B u) uᵀ / (uᵀ u), so the
model's scale and direction errors (elastic muscles, wrong moment arms) are learned on the spot. The singular
values are kept within [`min_gain`, `max_gain`] so a noisy update cannot make the next step explode.
(`block_diagonal=True` keeps B as a horizontal 2×2 block and a vertical scale, each updated from its own part of
the move, so no cross terms are learned from a few noisy moves; over five measured runs it placed the stamp worse
than the full B in all five, so the full B is the default.)

The secant model needs a repeatable arm: a length command must have one outcome, not one per friction history.
The every-joint dither (`olfc.control.dither`) gives that in free space, but its ±10° swings move the face by
centimetres, down too. `upward_dither_pattern` keeps the every-joint swings and shifts both half-cycles of joint
j up by a · (|∂z/∂θ_j| + margin) (first order): the face then only rises from its target while the friction is
erased, and the last, small cycles end on the target. (Horizontal-only swings of 5 mm, the alternative pattern, did
not free the joints: on the measured runs the arm stood still at the last level for up to 9 commands.) Units: m, rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from olfc.errors import OlfcError
from olfc.geometric import GeometricModel
from stamp_task.targets import StampIK

__all__ = ["PlacementConfig", "SecantPlacer", "face_move_lengths", "upward_dither_pattern"]


def upward_dither_pattern(J: np.ndarray, margin: float = 0.3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The upward dither for `DitheredBody` from the 5-constraint pose Jacobian J (5, 5) (rows: face x, y, z [m/rad],
    axis x, y): (directions (5, 5): every joint, bias_direction (5,) [rad/m]: the joint move that lifts the face
    with x, y and the tilt held, bias (5,) [m/rad]: |∂z/∂θ_j| + `margin`). Per unit amplitude a, a half-cycle
    of joint j moves the face by ±a ∂z/∂θ_j and the shift by a · bias_j up, so the face ends at least
    a · margin above its target (first order). The margin covers second order, the face's edge under a tilt and
    above all the true arm, which sags below the design model during the swings: with 0.05 m/rad the face touched
    the paper for 7–33 s per run during these dithers (sweep of 9 runs), with 0.3 m/rad for 0–5 s."""
    J = np.asarray(J, float)
    if J.shape != (5, 5) or not np.isfinite(J).all() or np.linalg.cond(J) > 1e3 or not margin >= 0:
        raise OlfcError("upward dither needs a finite, regular (5, 5) pose Jacobian and a margin >= 0 m/rad")
    return np.eye(5), np.linalg.solve(J, np.array([0.0, 0.0, 1.0, 0.0, 0.0])), np.abs(J[2]) + margin


def face_move_lengths(geo: GeometricModel, ik: StampIK, theta: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Design-model length change [m] (10,) that moves the face centre by `u` [m] (3,, body frame) at θ [rad],
    tilt held (first order). Raises `OlfcError` near a singular posture."""
    J = ik.pose_jacobian(np.asarray(theta, float))
    if not np.isfinite(J).all() or np.linalg.cond(J) > 1e3:
        raise OlfcError(f"fine placement: the stamp pose Jacobian is singular at θ = {np.rad2deg(theta).round(1)} deg")
    dtheta = np.linalg.solve(J, np.concatenate([np.asarray(u, float), np.zeros(2)]))
    return geo.jacobian(np.asarray(theta, float)) @ dtheta


@dataclass(frozen=True)
class PlacementConfig:
    """gain: fraction of the (model-corrected) error commanded per step; max_step [m]: largest move per step;
    min_update [m]: smallest commanded move that updates B (smaller ones are dominated by vision noise);
    min_gain / max_gain: bounds on B's singular values; block_diagonal: B as a horizontal 2×2 block and a vertical
    scale (False: a full 3×3 B)."""

    gain: float = 0.8
    max_step: float = 0.008
    min_update: float = 0.0015
    min_gain: float = 0.3
    max_gain: float = 3.0
    block_diagonal: bool = False

    def __post_init__(self) -> None:
        if not 0 < self.gain <= 1 or not self.max_step > 0 or not self.min_update >= 0:
            raise OlfcError(
                f"placement needs 0 < gain <= 1, max_step > 0 and min_update >= 0, got {self.gain}, {self.max_step}, "
                f"{self.min_update}"
            )
        if not 0 < self.min_gain <= 1 <= self.max_gain:
            raise OlfcError(f"placement needs 0 < min_gain <= 1 <= max_gain, got {self.min_gain}, {self.max_gain}")


class SecantPlacer:
    """Task-space steps toward a target face position with a Broyden-corrected gain matrix B (see module doc).

    `step(x_face, x_target, learn)` returns the move u [m] to command; the next `step` (or `observe`) with a new
    measurement updates B from what that move did, if `learn` was set for it. `forget()` drops the pending move
    (e.g. after a frame without an estimate, when the arm may have been moved back).
    """

    def __init__(self, config: PlacementConfig | None = None) -> None:
        self.config = config or PlacementConfig()
        self.B = np.eye(3)
        self.updates = 0  #: Broyden updates made
        self._pending: tuple[np.ndarray, np.ndarray] | None = None  # (x_face before, u) of the last learning move

    def forget(self) -> None:
        self._pending = None

    def observe(self, x_face: np.ndarray) -> None:
        """Update B from the pending move and the face position [m] measured after it."""
        if self._pending is None:
            return
        x0, u = self._pending
        self._pending = None
        c = self.config
        dx = np.asarray(x_face, float) - x0
        blocks = (slice(0, 2), slice(2, 3)) if c.block_diagonal else (slice(0, 3),)  # horizontal, vertical / all
        for block in blocks:
            ub, B = u[block], self.B[block, block]
            if float(np.linalg.norm(ub)) < c.min_update:
                continue
            B = B + np.outer(dx[block] - B @ ub, ub) / float(ub @ ub)
            U, s, Vt = np.linalg.svd(B)
            if np.linalg.det(U @ Vt) <= 0:  # an update that flips a direction is noise, not a model: keep B
                continue
            self.B[block, block] = U @ np.diag(np.clip(s, c.min_gain, c.max_gain)) @ Vt
            self.updates += 1

    def step(
        self, x_face: np.ndarray, x_target: np.ndarray, learn: bool = True, gain: float | None = None
    ) -> np.ndarray:
        """Observe `x_face` [m] (3,), then return the move u [m] (3,) toward `x_target` [m] (3,) (body frame);
        `gain` overrides the configured one for this step."""
        x_face, x_target = np.asarray(x_face, float), np.asarray(x_target, float)
        if (
            x_face.shape != (3,)
            or x_target.shape != (3,)
            or not (np.isfinite(x_face).all() and np.isfinite(x_target).all())
        ):
            raise OlfcError(f"placement needs finite 3-vectors [m], got {x_face!r} and {x_target!r}")
        self.observe(x_face)
        c = self.config
        u = (c.gain if gain is None else gain) * np.linalg.solve(self.B, x_target - x_face)
        n = float(np.linalg.norm(u))
        if n > c.max_step:
            u *= c.max_step / n
        self._pending = (x_face, u) if learn else None
        return u
