"""Vision-only joint estimation: θ from muscle lengths (initial guess), refined by IK to the observed hand pose.

T_body_hand = T_body_camera · T_camera_board · T_board_hand (all from the calibration file). The
initial guess inverts the geometric model: Gauss-Newton on geo.motor_lengths(θ) ≈ measured lengths.
A frame is valid only if the board was observed with enough markers, IK converged with a small
residual, the posture is well conditioned and θ_est agrees with the muscle-length guess. Units: rad, m.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from olfc.body import BodyState
from olfc.design import Design
from olfc.geometric import GeometricModel
from olfc.sim.muscle import WireLaw
from stamp_task.board_region import PixelRegion
from stamp_task.kinematics import ArmKinematics, IKConfig, IKResult
from stamp_task.vision import FrameObservation, MarkerTracker

__all__ = ["EstimatorConfig", "JointEstimate", "JointEstimator", "cold_starts", "theta_from_lengths"]


#: Weight of a slack muscle's length in the muscle-length fit (its motor length only bounds its path).
_SLACK_WEIGHT = 0.3


def cold_starts(design: Design) -> np.ndarray:
    """Starts (3, n_joints) [rad] of the cold muscle-length fit: rest (θ = 0 within the joint limits), the design's
    reference posture θ_0, and deep flexion (θ_0 with its widest-ranging joint at the end of the start box farther
    from rest; on the default arm the elbow at -100°)."""
    rest = np.clip(np.zeros(design.n_joints), design.joint_limits[:, 0], design.joint_limits[:, 1])
    reference = np.deg2rad(np.asarray(design.reference_posture_deg, float))
    box = np.deg2rad(np.asarray(design.start_range_deg, float))
    j = int(np.argmax(box[:, 1] - box[:, 0]))
    flexed = reference.copy()
    flexed[j] = box[j, int(np.argmax(np.abs(box[j])))]
    return np.vstack([rest, reference, flexed])


def theta_from_lengths(
    geo: GeometricModel,
    length: np.ndarray,
    limits: np.ndarray,
    theta0: np.ndarray | None = None,
    iterations: int = 15,
    tension: np.ndarray | None = None,
    wire: WireLaw | None = None,
    zero_tension_N: float = 20.0,
    extra_starts: np.ndarray | None = None,
    step_tol: float = 1e-6,
) -> np.ndarray:
    """θ [rad] (J,) whose design muscle lengths best match the measured ones: damped Gauss-Newton, clipped to limits
    (J joints, M muscles of `geo.design`).

    Without `tension` the motor lengths `length` [m] (M,) are matched to `geo.motor_lengths(θ)`. With the measured
    tensions [N] (M,), the path length of a taut muscle is estimated as motor length + nominal wire elongation x(f)
    (relative to the x(f_zero) of the zero-posture calibration), and slack muscles (< 1 N), whose motor length only
    bounds their path, are down-weighted: slack and co-contraction then no longer bias the guess.

    Starts: `theta0` (J,) alone if given, else the design's three `cold_starts` (rest, reference posture, deep
    flexion) plus `extra_starts` (k, J) (e.g. the previous frame's estimate: a warm start); all starts are solved
    together in one batch and the best fit is kept. A start stops when its step (after clipping to the limits) is
    below `step_tol` [rad], or after `iterations` steps.
    """
    target, weight = np.asarray(length, float), np.ones(len(length))
    if tension is not None:
        wire = wire or WireLaw()
        f = np.asarray(tension, float)
        target = target + wire.elongation(f) - wire.elongation(zero_tension_N)
        weight = np.where(f < 1.0, _SLACK_WEIGHT, 1.0)
    if theta0 is not None:
        theta = np.atleast_2d(np.asarray(theta0, float)).copy()
    else:
        theta = cold_starts(geo.design)
        if extra_starts is not None:
            theta = np.vstack([theta, np.atleast_2d(np.asarray(extra_starts, float))])
    lo, hi = limits[:, 0], limits[:, 1]
    active = np.ones(len(theta), bool)
    damping = 1e-6 * np.eye(theta.shape[1])
    for _ in range(iterations):
        lengths, jac = geo.motor_lengths_and_jacobian(theta[active])
        r = weight * (lengths - target)  # (n, M)
        J = weight[:, None] * jac  # (n, M, J)
        Jt = J.transpose(0, 2, 1)
        step = np.linalg.solve(Jt @ J + damping, (Jt @ r[..., None]))[..., 0]
        moved = np.clip(theta[active] - step, lo, hi)
        change = np.linalg.norm(moved - theta[active], axis=1)  # after clipping: a start held at a limit stops
        theta[active] = moved
        active[np.flatnonzero(active)[change < step_tol]] = False
        if not active.any():
            break
    if len(theta) == 1:
        return theta[0]
    fit = np.linalg.norm(weight * (geo.motor_lengths_and_jacobian(theta)[0] - target), axis=1)
    return theta[int(np.argmin(fit))]


@dataclass(frozen=True)
class EstimatorConfig:
    """Validity checks: fewest board markers; max IK residual [m, rad]; max predicted joint std [rad] for a
    pose noise `pose_std` (m, rad); max disagreement with the muscle-length guess [rad]."""

    min_board_markers: int = 2
    max_position_residual: float = 0.015
    max_rotation_residual: float = np.deg2rad(1.5)
    pose_std: tuple[float, ...] = (0.002, 0.002, 0.002, np.deg2rad(0.5), np.deg2rad(0.5), np.deg2rad(0.5))
    max_joint_std: float = np.deg2rad(2.0)
    max_prior_disagreement: float = np.deg2rad(45.0)
    ik: IKConfig = field(default_factory=IKConfig)


@dataclass(frozen=True)
class JointEstimate:
    """θ_est [rad] (None if not observed), validity and reason, the muscle-length guess, IK result, timings [s]:
    marker detection and board pose (`detect_s`), IK (`ik_s`), the muscle-length guess (`guess_s`), everything
    but detection and capture (`estimate_s`: guess, prior pose, IK, checks), and the capture (`render_s`, only
    `JointEstimator.estimate_from` captures)."""

    theta: np.ndarray | None
    valid: bool
    reason: str
    theta_init: np.ndarray
    ik: IKResult | None
    frame: FrameObservation
    detect_s: float
    ik_s: float
    guess_s: float = 0.0
    estimate_s: float = 0.0
    render_s: float = 0.0


class JointEstimator:
    """θ_est from one camera image and the body's muscle lengths (no joint sensors)."""

    def __init__(
        self, tracker: MarkerTracker, geo: GeometricModel, limits: np.ndarray, config: EstimatorConfig | None = None
    ) -> None:
        self.tracker, self.geo, self.limits = tracker, geo, np.asarray(limits, float)
        self.config = config or EstimatorConfig()
        self.kin = ArmKinematics()

    def __repr__(self) -> str:
        return f"JointEstimator({self.tracker!r})"

    def estimate(self, image: np.ndarray, state: BodyState, theta_prior: np.ndarray | None = None) -> JointEstimate:
        """Estimate θ from `image` (RGB, the whole frame) and `state.length`.

        `theta_prior` [rad] (J,), e.g. the last valid estimate, replaces the muscle-length guess as the prior
        for flip rejection, the board's search region and the IK start (warm start); it is also one more start of
        the muscle-length fit (which keeps the best fit, so the guess equals the cold one unless the prior fits
        the lengths better). The guess is still computed and checked against.
        """
        return self._estimate(lambda T_prior: (self.tracker.observe(image, T_prior), 0.0), state, theta_prior)

    def estimate_from(
        self,
        capture: Callable[[PixelRegion | None], np.ndarray],
        state: BodyState,
        theta_prior: np.ndarray | None = None,
    ) -> JointEstimate:
        """Like `estimate`, but the image is asked for: `capture(region)` returns the image of that region of the
        frame, `capture(None)` the whole frame (e.g. `SceneCamera.render(data, region)`). Only the board's search
        region is captured while it holds the board; otherwise the whole frame. `render_s` is the capture time."""

        def observe(T_prior: np.ndarray) -> tuple[FrameObservation, float]:
            region = self.tracker.board_region(T_prior)
            render_s = 0.0
            if region is not None and not region.is_full_frame:
                t0 = time.perf_counter()
                crop = capture(region)
                render_s = time.perf_counter() - t0
                frame = self.tracker.observe_region(crop, region, T_prior)
                if frame is not None:
                    return frame, render_s
            t0 = time.perf_counter()
            image = capture(None)
            render_s += time.perf_counter() - t0
            return self.tracker.observe(image, T_prior, search_region=False), render_s

        return self._estimate(observe, state, theta_prior)

    def _estimate(
        self,
        observe: Callable[[np.ndarray], tuple[FrameObservation, float]],
        state: BodyState,
        theta_prior: np.ndarray | None,
    ) -> JointEstimate:
        """θ_est with `observe(T_camera_board_prior)` → (frame observation, seconds of it spent capturing)."""
        cfg, cal = self.config, self.tracker.calibration
        tg = time.perf_counter()
        prior = None if theta_prior is None else np.asarray(theta_prior, float)
        theta_init = theta_from_lengths(self.geo, state.length, self.limits, tension=state.tension, extra_starts=prior)
        guess_s = time.perf_counter() - tg
        theta_start = theta_init if prior is None else prior
        # Prior board pose for flip rejection and the search region: predicted from the prior posture.
        T_camera_board_prior = np.linalg.inv(cal.T_body_camera) @ self.kin.fk(theta_start) @ cal.T_hand_board
        t0 = time.perf_counter()
        frame, render_s = observe(T_camera_board_prior)
        t1 = time.perf_counter()
        detect_s = t1 - t0 - render_s
        board = frame.board
        if not board.observed:
            reason = f"not observed: {board.reason}"
            return JointEstimate(
                None, False, reason, theta_init, None, frame, detect_s, 0.0, guess_s, t0 - tg, render_s
            )
        ik = self.kin.ik(self.tracker.T_body_hand(board), theta_start, cfg.ik)
        t2 = time.perf_counter()
        reasons = []
        if len(board.marker_ids) < cfg.min_board_markers:
            reasons.append(f"only {len(board.marker_ids)} board marker(s)")
        if not ik.success:
            reasons.append("IK did not converge")
        if ik.position_error > cfg.max_position_residual or ik.rotation_error > cfg.max_rotation_residual:
            reasons.append(f"IK residual {ik.position_error * 1e3:.1f} mm / {np.rad2deg(ik.rotation_error):.2f} deg")
        std = self.kin.joint_std(ik.q, np.asarray(cfg.pose_std), cfg.ik)
        if std.max() > cfg.max_joint_std:
            reasons.append(f"ill-conditioned (predicted joint std {np.rad2deg(std.max()):.1f} deg)")
        # Consistency: θ_est must agree with the muscle-length guess or, when given, with the prior (the last
        # valid estimate): a flipped board pose agrees with neither, while slack can mislead the guess alone.
        gap = np.abs(ik.q - theta_init).max()
        if theta_prior is not None:
            gap = min(gap, float(np.abs(ik.q - np.asarray(theta_prior, float)).max()))
        if gap > cfg.max_prior_disagreement:
            what = "the muscle-length guess" + (" and the prior" if theta_prior is not None else "")
            reasons.append(f"{np.rad2deg(gap):.0f} deg from {what}")
        estimate_s = time.perf_counter() - tg - (t1 - t0)
        return JointEstimate(
            ik.q,
            not reasons,
            "; ".join(reasons),
            theta_init,
            ik,
            frame,
            detect_s,
            t2 - t1,
            guess_s,
            estimate_s,
            render_s,
        )
