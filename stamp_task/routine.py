"""The stamp routine (paper Fig. 10): waypoint → feedback approach to x_ref → stepped descent → press (rocking) → lift.

Feedback only, as in the paper: no feed-forward move to the target. Fixed joint-space waypoints take the
arm from the hanging pose up beside and over the desk (the stamp would otherwise jam under the desk edge).
Each feedback step: θ_cur (vision θ_est by default, or the joint sensors) → Type B Δl toward θ_ref
(5-constraint IK of the current target) → SafetyGuard (C_length, tension limit) → command at rest →
re-estimate. A step whose frame gives no valid estimate issues no command (hold). Muscles above
`relief_tension` are lengthened a little after a free-space command (co-contraction relief: the design
model underestimates wrapped paths). An outer Cartesian loop moves the IK target by the error between
x_ref and the stamp face position measured by vision (hand board + the stamp's design offset).

With a `DitheredBody` as the arm (olfc.control.dither), every settled command ends with a decaying dither that
erases the joint-friction history. In the descent it moves every joint, as in the approach, down to
`contact_level` above the paper (a dither kept to the null space of ∂z_face/∂θ there made the first 10 mm level
land 6–35 mm off). From `contact_level` down it is the upward dither (`near_dither="upward"`,
`stamp_task.placement.upward_dither_pattern`): the same every-joint swings, each shifted up by more than it lowers
the face, so the face only rises from its target while the friction is erased. (`near_dither="swing"`, the alternative
pattern, swings the face 5 mm horizontally: too little to free the joints, which then stood still for up to 9
commands at the last level.) At `final_level` the fine placement (`fine_placement`, `stamp_task.placement`) replaces
the joint-space feedback: task-space steps on the vision-measured face position with a gain matrix learned from
each move, up to `final_level_steps` of them, until the face is within `final_level_tol` of x_place; then one more
dithered step to `touchdown_hover` above the paper. If that does not touch, the commands onto the paper are plain (a
dither in contact would smear the imprint): the first aims at the paper, each further one `touchdown_step` lower, so
the face meets the paper slowly; the dither is off in the press and when relaxing after an abort. A contact with
the measured face farther than `touchdown_tol` from x_place is not pressed: one placement step takes the face
straight up to `contact_level` and the final level's placement runs again (at most `touchdown_retries` times).

Contact is detected from body sensing only: the vision-measured face height within `contact_margin` of
the paper, a stall near the paper (a descent step that moved the face less than `stall_fraction` of it,
with the measured face within `stall_margin` of the paper: higher up a stall is joint friction, not contact) or a
tension rise. In contact the feedback stops. The press (`press_mode="force"`, `stamp_task.press`) asks for
tensions, not a pose: the tensions at contact plus those that make the face push down with `press_force`, then the
same with a moment of ± `rock_moment` about body x and y through the face centre (rocking), then the force alone;
each reached by a few tension-servo commands at fixed joint angles. (`press_mode="offset"`, the alternative press, sends
the design-model length change from the IK at the contact height to the IK `press_depth` below the paper, tilted
± `rock_deg`: in contact the arm cannot move, and that offset's model error slid the face over the paper.) Then the
lift: the press force ramped down to zero and on to an upward face force of `lift_force` by the same tension servo
(`release_steps`, then `lift_ramp` steps; the face leaves the paper before any sideways move), then one feedback
step per level up to x_ref. (Releasing the press by going back to the lengths at contact in one command,
`release_steps=0`, slid the face 2–3 mm over the paper on some runs.) Frames: body (torso) frame; SI units inside.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from calibration.transforms import invert
from olfc.body import BodyState
from olfc.control.dither import DitheredBody
from olfc.control.safety import GuardedOutcome, SafetyGuard
from olfc.errors import OlfcError
from olfc.geometric import GeometricModel
from stamp_task.estimation import JointEstimator
from stamp_task.imprint import ImprintRecorder
from stamp_task.placement import SecantPlacer, face_move_lengths, upward_dither_pattern
from stamp_task.press import press_tensions, tension_length_delta
from stamp_task.scene import SceneConfig
from stamp_task.targets import StampIK, StampTargets
from stamp_task.vision import FrameObservation, SceneCamera

__all__ = [
    "WAYPOINTS_DEG",
    "JointSensorSource",
    "Measurement",
    "RoutineConfig",
    "RoutineResult",
    "StampRoutine",
    "StepRecord",
    "VisionSource",
]

#: Joint-space waypoints [deg] from the hanging pose: raise the arm sideways, bend the elbow, swing over the desk.
WAYPOINTS_DEG: tuple[tuple[float, ...], ...] = (
    (30.0, 0.0, 0.0, 0.0, 0.0),
    (60.0, 0.0, 0.0, 0.0, 0.0),
    (60.0, 0.0, 0.0, -60.0, 0.0),
    (60.0, 0.0, 0.0, -120.0, 0.0),
    (50.0, -5.0, -25.0, -120.0, 30.0),
)


@dataclass(frozen=True)
class RoutineConfig:
    """Routine settings (SI: m, rad, N, s).

    approach_steps / approach_tol: step limit and tolerance on ‖x_ref − x_cur‖ (vision) of the approach;
    near_gain: approach steps taken with the vision error below `near_error` send this fraction of the
    controller's Δl (against overshoot where the vision error is comparable to the step);
    descend_step: height decrement per descent step; descend_max_steps; contact_margin: contact when the
    measured face is this close to the paper while the commanded level is at most `contact_level` above it
    (a lower vision height reading further up is a bad board pose, not contact); stall_fraction: contact when
    a descent step to or below the paper moved the face less than this fraction of the commanded drop;
    stall_margin: a stall counts as contact only with the measured face at most this far above the paper (higher
    up, joint friction holds the arm in the air and the feedback goes on); contact_tension: contact when a tension
    exceeds it;
    near_dither: the dither from `contact_level` down: "upward" (every joint, shifted up by `upward_margin` [m/rad]
    beyond first order, its amplitude times `near_dither_scale`) or "swing" (horizontal swings of `level_swing` [m];
    0 = plain commands there);
    final_level: height [m] of the last level above the paper; final_level_tol / final_level_steps: horizontal
    tolerance and step limit there (the other levels: level_tol / level_max_steps); fine_placement: task-space steps
    with a learned gain at the final level and onto the paper (`stamp_task.placement`) instead of joint-space
    feedback; touchdown_hover: one dithered step to this height [m] above the paper after the final level (0 = none);
    touchdown_depth: the first plain command after that aims this far below the paper, each further one
    `touchdown_step` lower (to at most `descend_step` below the paper) until contact; touchdown_tol /
    touchdown_retries: with the fine placement, a contact with the vision-measured face farther than `touchdown_tol`
    [m] (horizontal) from x_place is not pressed: the face goes straight up to `contact_level` and is placed again, at
    most `touchdown_retries` times; retry_stuck: False = no further retry when the face is still on the paper
    after a re-placement's move up;
    press_mode: "force" (default) or "offset" (see the module doc); press_force [N], rock_moment [N·m],
    press_servo_steps, press_max_tension [N]: the force press; release_steps: tension-servo steps that ramp the force
    press down to zero face force (0 = back to the lengths at contact in one command, as the offset press always
    does); lift_force [N], lift_ramp: upward face force (tensions) that takes the face off the paper after the
    press, reached in `lift_ramp` equal steps (0 N = none);
    press_depth [m], rock_deg [deg]: the offset press (press_depth also sets the IK point below the paper checked for
    reachability); rock_cycles;
    c_length: guard clip in free space; relief_tension / relief_step: co-contraction relief;
    slack_tension / slack_step: slack take-up of the guard in free space (None = off, the default: it made the
    before runs worse, see docs/design_decisions.md; `SafetyGuard`);
    outer_gain: gain of the Cartesian target correction; outer_max: its largest total shift;
    outer_joint_gate: correct only when ‖θ_ref − θ_cur‖ is below this [rad]; max_holds: consecutive
    frames without a valid estimate before the routine aborts; recover_rejected / recover_hidden: consecutive
    frames at one pose whose board was seen but rejected / not seen, after which the arm moves back to the
    lengths of the last pose with a valid estimate (the same view would fail again); command_duration.
    """

    approach_steps: int = 15
    approach_tol: float = 0.003
    near_error: float = 0.01
    near_gain: float = 0.5
    descend_step: float = 0.01
    descend_max_steps: int = 24
    level_tol: float = 0.004
    level_max_steps: int = 2
    contact_margin: float = 0.0025
    contact_level: float = 0.01
    stall_fraction: float = 0.3
    stall_margin: float = 0.003
    level_swing: float = 0.005
    near_dither: str = "upward"
    upward_margin: float = 0.3
    near_dither_scale: float = 0.5
    final_level: float = 0.004
    final_level_tol: float = 0.001
    fine_placement: bool = True
    touchdown_depth: float = 0.0
    touchdown_step: float = 0.002
    touchdown_hover: float = 0.0005
    touchdown_tol: float = 0.0025
    touchdown_retries: int = 2
    retry_stuck: bool = False
    final_level_steps: int = 6
    contact_tension: float = 600.0
    press_depth: float = 0.010
    press_mode: str = "force"
    press_force: float = 20.0
    rock_moment: float = 0.15
    press_servo_steps: int = 3
    press_max_tension: float = 400.0
    lift_force: float = 30.0
    lift_ramp: int = 6
    release_steps: int = 4
    rock_deg: float = 3.0
    rock_cycles: int = 1
    c_length: float = 0.1
    relief_tension: float = 300.0
    relief_step: float = 0.003
    slack_tension: float | None = None
    slack_step: float = 0.002
    outer_gain: float = 0.5
    outer_max: float = 0.03
    outer_joint_gate: float = np.deg2rad(3.0)
    max_holds: int = 10
    recover_rejected: int = 2
    recover_hidden: int = 5
    command_duration: float = 3.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            number = isinstance(value, int | float) and not isinstance(value, bool)
            if number and not (np.isfinite(value) and value >= 0):
                raise OlfcError(f"{name} must be a finite number >= 0 (SI units), got {value}")
        if self.approach_steps < 1 or self.descend_max_steps < 1:
            raise OlfcError(
                f"step limits must be >= 1, got approach {self.approach_steps}, descend {self.descend_max_steps}"
            )
        if not 0 < self.near_gain <= 1:
            raise OlfcError(f"near_gain must be within (0, 1], got {self.near_gain}")
        if not self.descend_step > 0 or not self.touchdown_step > 0 or not self.press_depth >= 0:
            raise OlfcError(
                f"descend_step and touchdown_step must be > 0 and press_depth >= 0 m, got {self.descend_step}, "
                f"{self.touchdown_step}, {self.press_depth}"
            )
        if self.near_dither not in ("upward", "swing") or not min(self.upward_margin, self.near_dither_scale) >= 0:
            raise OlfcError(
                f"near_dither must be 'upward' or 'swing', upward_margin and near_dither_scale >= 0, got "
                f"{self.near_dither!r}, {self.upward_margin}, {self.near_dither_scale}"
            )
        if self.press_mode not in ("force", "offset"):
            raise OlfcError(f"press_mode must be 'force' or 'offset', got {self.press_mode!r}")
        if (
            not self.press_force >= 0
            or not self.rock_moment >= 0
            or self.press_servo_steps < 1
            or self.lift_ramp < 1
            or self.release_steps < 0
        ):
            raise OlfcError(
                f"press_force and rock_moment must be >= 0, press_servo_steps and lift_ramp >= 1, release_steps "
                f">= 0, got {self.press_force}, {self.rock_moment}, {self.press_servo_steps}, {self.lift_ramp}, "
                f"{self.release_steps}"
            )
        if not 0 <= self.touchdown_hover < self.final_level:
            raise OlfcError(
                f"touchdown_hover must be within [0, final_level), got {self.touchdown_hover} m ({self.final_level} m)"
            )
        if not self.final_level > 0 or not self.level_swing >= 0 or self.final_level_steps < 1:
            raise OlfcError(
                f"final_level must be > 0 m, level_swing >= 0 m and final_level_steps >= 1, got {self.final_level}, "
                f"{self.level_swing}, {self.final_level_steps}"
            )


@dataclass(frozen=True)
class Measurement:
    """One sensing step: θ_cur [rad] (None = hold), reason if invalid, vision face position [m] (None if
    not observed), the image and its detections (vision only), whether the board was hidden on purpose."""

    theta: np.ndarray | None
    reason: str
    x_face: np.ndarray | None
    image: np.ndarray | None = None
    frame: FrameObservation | None = None
    occluded: bool = False
    axis: np.ndarray | None = None


class VisionSource:
    """θ_cur from the head camera: render (optionally with the hand board hidden), θ_est, face position.

    `occlude_fraction` of the frames are rendered with the hand-board geoms moved to a hidden group
    (rng-seeded). The face position is T_body_camera · T_camera_board · T_board_face with the stamp's
    design offset from the board (`SceneConfig`)."""

    name = "vision"

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        camera: SceneCamera,
        estimator: JointEstimator,
        scene: SceneConfig,
        occlude_fraction: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> None:
        if not 0.0 <= occlude_fraction <= 1.0:
            raise OlfcError(f"occlude fraction must be within [0, 1], got {occlude_fraction}")
        self.model, self.data, self.camera, self.estimator = model, data, camera, estimator
        self.occlude_fraction = occlude_fraction
        self.rng = rng or np.random.default_rng(0)
        board_geoms = [i for i in range(model.ngeom) if model.geom(i).name.startswith(("hand_marker_", "hand_board_"))]
        self._board_geoms = np.array(board_geoms, dtype=int)
        self._board_groups = model.geom_group[self._board_geoms].copy()
        self.face_board = invert(scene.T_hand_board) @ np.append(scene.stamp_face_center_hand, 1.0)
        self.axis_board = scene.T_hand_board[:3, :3].T @ np.array([1.0, 0.0, 0.0])  # stamp axis = hand +x
        self.theta_prior: np.ndarray | None = None
        self.last_valid: np.ndarray | None = None
        self.frames = 0
        self.occluded_frames = 0

    def render(self, occlude: bool = False) -> np.ndarray:
        """RGB image of the current state; with `occlude` the hand board is not drawn."""
        if occlude:
            self.model.geom_group[self._board_geoms] = 5
        try:
            return self.camera.render(self.data)
        finally:
            self.model.geom_group[self._board_geoms] = self._board_groups

    def measure(self, state: BodyState) -> Measurement:
        occlude = bool(self.rng.random() < self.occlude_fraction)
        self.frames += 1
        self.occluded_frames += int(occlude)
        image = self.render(occlude)
        est = self.estimator.estimate(image, state, self.theta_prior)
        board = est.frame.board
        x_face, axis = None, None
        if board.observed:
            T_body_board = self.estimator.tracker.T_body_board(board)
            x_face = (T_body_board @ self.face_board)[:3]
            axis = T_body_board[:3, :3] @ self.axis_board
        if not est.valid or est.theta is None:
            # next frame: alternate between the muscle-length guess and the last valid estimate as the prior
            self.theta_prior = self.last_valid if self.theta_prior is None else None
            return Measurement(None, est.reason or "no estimate", x_face, image, est.frame, occlude, axis)
        self.theta_prior = self.last_valid = est.theta
        return Measurement(est.theta, "", x_face, image, est.frame, occlude, axis)


class JointSensorSource:
    """θ_cur from the joint sensors (`state.theta`); the face position from design FK."""

    name = "joint_sensors"

    def __init__(self, ik: StampIK) -> None:
        self.ik = ik

    def measure(self, state: BodyState) -> Measurement:
        if state.theta is None:
            return Measurement(None, "the body has no joint sensors", None)
        x_face, axis = self.ik.face_pose(state.theta)
        return Measurement(state.theta, "", x_face, axis=axis)


@dataclass
class StepRecord:
    """One routine step. Errors [m]: ‖x_target − x_cur‖ with x_cur from FK(θ_cur) (`error_fk`), from vision
    (`error_vision`) and from ground truth (`error_true`); `commanded` False = held (reason says why)."""

    phase: str
    index: int
    commanded: bool
    reason: str
    error_fk: float | None
    error_vision: float | None
    error_true: float
    height_true: float
    max_tension: float
    occluded: bool = False
    stopped: bool = False
    tilt_true_deg: float = float("nan")


@dataclass
class RoutineResult:
    """All steps, the approach error curves [m] per step, contact, imprint samples and abort status."""

    steps: list[StepRecord] = field(default_factory=list)
    approach_fk: list[float | None] = field(default_factory=list)
    approach_true: list[float] = field(default_factory=list)
    approach_vision: list[float | None] = field(default_factory=list)
    descent_true: list[float] = field(default_factory=list)
    contact_step: int | None = None
    contact_reason: str = ""
    aborted: bool = False
    abort_reason: str = ""
    holds: int = 0
    recoveries: int = 0
    touchdown_retries: int = 0
    guard_stops: list[str] = field(default_factory=list)
    outer_correction: np.ndarray = field(default_factory=lambda: np.zeros(3))
    tilt_correction: np.ndarray = field(default_factory=lambda: np.zeros(2))
    theta_ref: np.ndarray | None = None


class StampRoutine:
    """Runs the stamp routine on `arm` (a SimulatedArm with the stamp scene; ground truth read for metrics only).

    Args:
        arm: the body (needs `.model`, `.data` for the imprint and ground truth).
        geo: geometric model (waypoint and press length offsets).
        controller: feedback controller (`delta_length(state, θ_ref)`), e.g. Type B.
        source: `VisionSource` or `JointSensorSource`.
        ik: 5-constraint stamp IK; targets: x_place / x_ref from the desk marker.
        x_place_true: true placement point [m] (metrics only).
        learner: optional online learner observing each executed free-space command.
        on_frame: optional callback(phase, index, measurement) (e.g. to save annotated frames).
        progress: optional callback(phase, index) for a progress display.
    """

    def __init__(
        self,
        arm,
        geo: GeometricModel,
        controller,
        source,
        ik: StampIK,
        targets: StampTargets,
        x_place_true: np.ndarray,
        config: RoutineConfig | None = None,
        learner=None,
        on_frame: Callable | None = None,
        progress: Callable | None = None,
    ) -> None:
        self.arm, self.geo, self.controller, self.source, self.ik = arm, geo, controller, source, ik
        self.targets, self.x_place_true = targets, np.asarray(x_place_true, float)
        self.config = config or RoutineConfig()
        self.learner, self.on_frame, self.progress = learner, on_frame, progress
        self.dither = arm if isinstance(arm, DitheredBody) else None  #: the arm's dithered settling, if any
        self.guard = SafetyGuard(
            self.config.c_length, slack_tension_N=self.config.slack_tension, slack_step_m=self.config.slack_step
        )
        self.T_body_world = invert(_T_world_body(arm.model, arm.data))
        self.face_site = arm.model.site("stamp_face").id
        self.recorder = ImprintRecorder(arm.model, arm.data, self.T_body_world)
        self.shift, self.tilt = np.zeros(3), np.zeros(2)  # outer-loop IK target shift [m] and tilt [rad]; reset per run
        self.placer = SecantPlacer()  # fine placement at the final level and onto the paper; reset per run
        # Reachability of every target before anything moves (raises UnreachableTargetError).
        self.theta_ref = ik.solve(targets.x_ref, np.deg2rad(WAYPOINTS_DEG[-1])).theta
        self.theta_place = ik.solve(targets.x_place, self.theta_ref).theta
        ik.solve(targets.x_place - np.array([0.0, 0.0, self.config.press_depth]), self.theta_place)

    # --------------------------------------------------------------------------- helpers
    def true_tilt(self) -> float:
        """Ground-truth angle [rad] between the stamp axis (hand +x) and the vertical (metrics only)."""
        R_world_hand = self.arm.data.xmat[self.arm.model.body("hand").id].reshape(3, 3)
        a = self.T_body_world[:3, :3] @ R_world_hand[:, 0]
        return float(np.arccos(np.clip(a[2], -1.0, 1.0)))

    def _outer(self, m: Measurement, x_target: np.ndarray, theta_ref: np.ndarray, horizontal: bool) -> None:
        """Update the IK target shift [m] and tilt command [rad] from the vision-measured face pose, once the
        joint loop is within `outer_joint_gate` of θ_ref."""
        c = self.config
        if m.x_face is None or m.theta is None or np.linalg.norm(theta_ref - m.theta) >= c.outer_joint_gate:
            return
        e = x_target - m.x_face
        if horizontal:
            e[2] = 0.0
        shift = self.shift + c.outer_gain * e
        n = float(np.linalg.norm(shift))
        self.shift = shift if n <= c.outer_max else shift * (c.outer_max / n)
        if m.axis is not None:  # axis ≈ (ry, −rx, 1): command the opposite tilt
            tilt = self.tilt - c.outer_gain * np.array([-m.axis[1], m.axis[0]])
            self.tilt = np.clip(tilt, -np.deg2rad(5.0), np.deg2rad(5.0))

    def _solve(self, x: np.ndarray, theta0: np.ndarray, tilt=None) -> np.ndarray:
        """IK of the corrected target; keeps θ0 when the solution jumps (> 20 deg) or fails badly."""
        t = tuple(self.tilt if tilt is None else tilt)
        r = self.ik.solve(x + self.shift, theta0, tilt=t, check=False)
        if r.position_error > 0.005 or np.abs(r.theta - theta0).max() > np.deg2rad(20.0):
            r = self.ik.solve(x + self.shift, theta0, tilt=(0.0, 0.0), check=False)
        return r.theta

    def true_face(self) -> np.ndarray:
        """Ground-truth stamp face centre [m] (3,) in the body frame (metrics only)."""
        return self.T_body_world[:3, :3] @ self.arm.data.site_xpos[self.face_site] + self.T_body_world[:3, 3]

    def _descent_dither(self, h: float, theta_ref: np.ndarray) -> None:
        """The dither pattern for a descent command to `h` [m] above the paper (see module doc): every joint above
        `contact_level`; from there down to the paper, swings of `level_swing` [m] that move the face only
        horizontally, at constant height and tilt (design model, first order); plain commands onto the paper and
        near a singular posture (or with `level_swing` 0)."""
        if self.dither is None:
            return
        c = self.config
        self.dither.bias = self.dither.bias_direction = None
        if h > c.contact_level + 1e-9:
            self.dither.directions, self.dither.scale = np.eye(5), 1.0
            self.dither.theta_hint = self.theta_ref
            return
        upward = c.near_dither == "upward"
        J = None if h <= 1e-9 or (c.level_swing <= 0 and not upward) else self.ik.pose_jacobian(theta_ref)
        if J is None or np.linalg.cond(J) > 1e3:
            self.dither.scale = 0.0
            return
        if upward:  # every joint, each swing shifted up by more than it moves the face down (`stamp_task.placement`)
            d = self.dither
            d.directions, d.bias_direction, d.bias = upward_dither_pattern(J, c.upward_margin)
            d.scale, d.theta_hint = c.near_dither_scale, theta_ref
            return
        J_inv = np.linalg.inv(J)  # [rad/m]: column i moves the face along body axis i, the rest held (first order)
        self.dither.directions = J_inv[:, :2].T * (c.level_swing / self.dither.config.amplitude)
        self.dither.scale = 1.0
        self.dither.theta_hint = theta_ref

    def _relieve(self, state: BodyState) -> BodyState:
        return self.guard.relieve(self.arm, state, self.config.relief_tension, self.config.relief_step)

    def _execute(self, state: BodyState, delta: np.ndarray, result: RoutineResult, free_space: bool = True):
        """Guarded command; in free space with the guard's slack take-up and the co-contraction relief after it
        (the press, a fixed length offset in contact, has neither). Returns (outcome, state)."""
        out: GuardedOutcome = self.guard.execute(
            self.arm, state, delta, self.config.command_duration, slack_take_up=free_space
        )
        if out.stopped:
            result.guard_stops.append(out.stop_reason)
        state = out.state
        if free_space:
            state = self._relieve(state)
        return out, state

    def _record(self, result, phase, k, commanded, reason, m: Measurement, x_target, state, stopped=False):
        xt = self.true_face()
        e_fk = None if m.theta is None else float(np.linalg.norm(x_target - self.ik.face_pose(m.theta)[0]))
        e_vis = None if m.x_face is None else float(np.linalg.norm(x_target - m.x_face))
        rec = StepRecord(
            phase,
            k,
            commanded,
            reason,
            e_fk,
            e_vis,
            float(np.linalg.norm(x_target - xt)),
            float(xt[2]),
            float(state.tension.max()),
            m.occluded,
            stopped,
            float(np.rad2deg(self.true_tilt())),
        )
        result.steps.append(rec)
        if phase == "approach":
            result.approach_fk.append(rec.error_fk)
            result.approach_true.append(rec.error_true)
            result.approach_vision.append(rec.error_vision)
        if self.on_frame is not None:
            self.on_frame(phase, k, m)
        if self.progress is not None:
            self.progress(phase, k)
        return rec

    def _valid_frame(self, state: BodyState) -> None:
        """A frame with a valid estimate: the hold counts restart and this pose is the one to recover to."""
        self._holds, self._stuck, self._valid_lengths = 0, (0, 0), state.length_ref.copy()

    def _hold(self, result: RoutineResult, phase: str, k: int, m: Measurement, x_target, state: BodyState):
        """A frame without a valid estimate: record a hold (no feedback command) and re-measure; returns
        (state, measurement). After more than `max_holds` in a row it raises `_Abort`. A view that keeps failing
        at one pose (board seen but rejected `recover_rejected` times, or not seen `recover_hidden` times in a
        row) is a property of the pose, not a passing occlusion: the arm moves back to the lengths of the last
        pose with a valid estimate (or, with none, lengthens every muscle by `relief_step`) before re-measuring."""
        c = self.config
        self._holds += 1
        self.placer.forget()  # the arm may move back below: the last move's outcome is not measured
        self._record(result, phase, k, False, f"hold: {m.reason}", m, x_target, state)
        if self._holds > c.max_holds:
            raise _Abort(state, f"no valid estimate in {self._holds} consecutive frames ({m.reason})")
        result.holds += 1
        seen = m.x_face is not None
        self._stuck = (self._stuck[0] + int(seen), self._stuck[1] + int(not seen))
        if self._stuck[0] >= c.recover_rejected or self._stuck[1] >= c.recover_hidden:
            self._stuck = (0, 0)
            back = self._valid_lengths
            if back is None or np.allclose(back, state.length_ref, atol=1e-6):
                delta = np.full(len(state.length_ref), c.relief_step)
            else:
                delta = back - state.length_ref
            _, state = self._execute(state, delta, result)
            result.recoveries += 1
        return state, self.source.measure(state)

    def _abort(self, result: RoutineResult, state: BodyState, reason: str) -> RoutineResult:
        """Relax the arm (lengthen every muscle until no tension is high) and record why."""
        result.aborted, result.abort_reason = True, reason
        if self.dither is not None:  # relax with plain commands: no swings on the way out
            self.dither.enabled = False
        self._relieve(dataclasses.replace(state))
        return result

    def _offset_press(self, state, l_contact, theta_surface, l_surface, result) -> BodyState:
        """The length-offset press (`press_mode="offset"`): lengths at contact plus the design-model length change from
        the IK at the contact height to the IK `press_depth` below the paper, tilted ± `rock_deg` for the rocking."""
        c = self.config
        x_press = self.targets.x_place - np.array([0.0, 0.0, c.press_depth])
        r = np.deg2rad(c.rock_deg)
        rocks = [(r, 0.0), (-r, 0.0), (0.0, r), (0.0, -r)]
        tilts = [(0.0, 0.0)] + [t for _ in range(c.rock_cycles) for t in rocks] + [(0.0, 0.0)]
        for k, dt in enumerate(tilts):
            theta_p = self._solve(x_press, theta_surface, tilt=self.tilt + np.array(dt))
            target = l_contact + self.geo.motor_lengths(theta_p) - l_surface
            out, state = self._execute(state, target - state.length_ref, result, free_space=False)
            self.recorder.sample()
            reason = f"rock {np.rad2deg(dt[0]):.0f}/{np.rad2deg(dt[1]):.0f} deg"
            m_p = Measurement(None, "press (feedback frozen)", None)
            self._record(result, "press", k, True, reason, m_p, self.targets.x_place, state, out.stopped)
        return state

    def _force_press(self, state: BodyState, theta: np.ndarray, result: RoutineResult) -> BodyState:
        """The force press (`press_mode="force"`, `stamp_task.press`): tensions that add a downward face force of
        `press_force` [N] to the tensions at contact, then the same with a moment of ± `rock_moment` [N·m] about body x
        and y through the face centre (rocking), then the force alone again. Each pose is reached by
        `press_servo_steps` tension-servo commands at fixed joint angles (θ: the estimate at contact [rad])."""
        c = self.config
        f_contact = state.tension.copy()
        force = np.array([0.0, 0.0, -c.press_force])
        mo = c.rock_moment
        rocks = [(mo, 0.0), (-mo, 0.0), (0.0, mo), (0.0, -mo)]
        moments = [(0.0, 0.0)] + [r for _ in range(c.rock_cycles) for r in rocks] + [(0.0, 0.0)]
        for k, (mx, my) in enumerate(moments):
            plan = press_tensions(
                self.geo, self.ik, theta, f_contact, force, np.array([mx, my, 0.0]), max_tension=c.press_max_tension
            )
            stopped, state = self._servo_tensions(state, plan.tension, result)
            self.recorder.sample()
            reason = f"press {c.press_force:.0f} N, moment {mx:+.2f}/{my:+.2f} N·m"
            m_p = Measurement(None, "press (feedback frozen)", None)
            self._record(result, "press", k, True, reason, m_p, self.targets.x_place, state, stopped)
        return state

    def _ramp_face_force(self, state, theta, base, forces, result: RoutineResult) -> tuple[bool, BodyState]:
        """Tension-servo steps (`_servo_tensions`, at fixed θ [rad]) to the tensions that add a vertical face force
        of each of `forces` [N] in turn (+ up, − down; `stamp_task.press`) to the `base` tensions [N] (10,); stops at
        a guard stop; returns (stopped, state)."""
        c = self.config
        for fz in forces:
            up = np.array([0.0, 0.0, fz])
            plan = press_tensions(self.geo, self.ik, theta, base, up, max_tension=c.press_max_tension)
            stopped, state = self._servo_tensions(state, plan.tension, result)
            if stopped:
                return True, state
        return False, state

    def _release_press(self, state: BodyState, theta: np.ndarray, f_contact: np.ndarray, result) -> BodyState:
        """The force press ramped down to zero face force in `release_steps` steps over the tensions at contact
        `f_contact` [N] (θ [rad]: the estimate at contact): the tensions go back to those at contact without a length
        jump. (Going back to the lengths at contact in one command, as before, slid the face 2.7 mm over the paper on
        a traced run: those lengths were sent while the arm was still moving down and sideways.)"""
        c = self.config
        forces = -c.press_force * np.linspace(1.0, 0.0, c.release_steps + 1)[1:]
        stopped, state = self._ramp_face_force(state, theta, f_contact, forces, result)
        m = Measurement(None, "lift", None)
        self._record(result, "lift", 0, True, "release the press (tensions)", m, self.targets.x_ref, state, stopped)
        return state

    def _lift_off(self, state: BodyState, theta: np.ndarray, result: RoutineResult, base=None) -> BodyState:
        """Tensions for an upward face force of `lift_force` [N] (at θ [rad], the estimate at contact), added to the
        `base` tensions [N] (default: the present ones) in `lift_ramp` equal steps: the face leaves the paper before
        any sideways move (a plain command up dragged it over the paper)."""
        c = self.config
        base = state.tension.copy() if base is None else base
        forces = c.lift_force * np.linspace(0.0, 1.0, c.lift_ramp + 1)[1:]
        stopped, state = self._ramp_face_force(state, theta, base, forces, result)
        m = Measurement(None, "lift", None)
        reason = f"lift off: {c.lift_force:.0f} N up"
        self._record(result, "lift", 1, True, reason, m, self.targets.x_ref, state, stopped)
        return state

    def _servo_tensions(self, state: BodyState, tension: np.ndarray, result: RoutineResult) -> tuple[bool, BodyState]:
        """Up to `press_servo_steps` guarded commands that take the measured tensions to `tension` [N] (10,) at fixed
        joint angles (`stamp_task.press.tension_length_delta`); stops at a guard stop; returns (stopped, state)."""
        for _ in range(self.config.press_servo_steps):
            delta = tension_length_delta(state.tension, tension)
            out, state = self._execute(state, delta, result, free_space=False)
            if out.stopped:
                return True, state
        return False, state

    def _lift(self, state: BodyState, theta_ref: np.ndarray, result: RoutineResult, k: int = 0) -> BodyState:
        """Feedback steps from the paper up to x_ref: one per level (`final_level`, then every `descend_step`; levels
        below the measured face are skipped), the first plain (the face may still touch the paper: a dither would
        smear the print), the others dithered as in the descent. (A plain design-model command straight to x_ref
        dragged the face 40–50 mm over the paper: the joints held by friction moved sideways before the face left
        it.) Holds on invalid frames as everywhere."""
        c = self.config
        surface = self.targets.x_place[2]
        top = self.targets.x_ref[2] - surface
        first = min(c.final_level, top)
        levels = sorted({round(float(h), 6) for h in (first, *np.arange(c.descend_step, top, c.descend_step), top)})
        self._holds = 0
        m = self.source.measure(state)
        for n, h in enumerate(levels):
            while m.theta is None:
                state, m = self._hold(result, "lift", k, m, self.targets.x_place, state)
                k += 1
            self._valid_frame(state)
            if m.x_face is not None and h < m.x_face[2] - surface and h < top:  # already above it: next level
                continue
            x_level = self.targets.x_place + np.array([0.0, 0.0, h])
            self._outer(m, x_level, theta_ref, horizontal=True)
            theta_ref = self._solve(x_level, theta_ref)
            if self.dither is not None:
                self.dither.enabled = n > 0
                if n > 0:
                    self._descent_dither(h, theta_ref)
            out, state = self.feedback_step(state, theta_ref, m, result)
            m = self.source.measure(state)
            self._record(result, "lift", k, True, f"up to {h * 1e3:.0f} mm", m, x_level, state, out.stopped)
            k += 1
        if self.dither is not None:
            self.dither.enabled = False
        return state

    # --------------------------------------------------------------------------- phases
    def reach_waypoints(self, state: BodyState, result: RoutineResult) -> BodyState:
        """Feed-forward through the fixed joint-space waypoints (no target information used)."""
        for k, deg in enumerate(WAYPOINTS_DEG):
            delta = self.geo.motor_lengths(np.deg2rad(deg)) - state.length_ref
            _, state = self._execute(state, delta, result)
            if self.progress is not None:
                self.progress("waypoint", k)
        return state

    def feedback_step(self, state: BodyState, theta_ref: np.ndarray, m: Measurement, result, gain: float = 1.0):
        """One guarded feedback step from θ_cur = m.theta toward θ_ref (the controller's Δl times `gain`);
        returns (outcome, state)."""
        s = dataclasses.replace(state, theta=m.theta)
        return self._execute(state, gain * self.controller.delta_length(s, theta_ref), result)

    def run(self, state: BodyState | None = None, waypoints: bool = True) -> RoutineResult:
        """The whole routine; returns the record (never raises on tension stops or lost frames)."""
        result = RoutineResult(theta_ref=self.theta_ref)
        self.shift, self.tilt = np.zeros(3), np.zeros(2)
        self.placer = SecantPlacer()  # the fine placement's gain is learned afresh in every run
        self._holds = 0  # consecutive frames without a valid estimate (per phase)
        self._valid_lengths: np.ndarray | None = None
        self._stuck = (0, 0)  # consecutive failed frames at this pose: (board seen but rejected, board not seen)
        if self.dither is not None:
            self.dither.reset(theta_hint=self.theta_ref)
        self.recorder.watch(self.arm, self.x_place_true, lambda: self.dither is not None and self.dither.active)
        try:
            return self._run(state or self.arm.state(), waypoints, result)
        except _Abort as a:
            return self._abort(result, a.state, a.reason)
        finally:
            self.recorder.unwatch()
            if self.dither is not None:  # the full pattern again, with the Jacobian posture it started with
                self.dither.reset(theta_hint=self.theta_ref)

    def _run(self, state: BodyState, waypoints: bool, result: RoutineResult) -> RoutineResult:
        c = self.config
        if waypoints:
            state = self.reach_waypoints(state, result)
        # ---- approach: feedback to x_ref
        x_ref = self.targets.x_ref
        theta_ref = self.theta_ref
        m = self.source.measure(state)
        for k in range(c.approach_steps + 1):
            if m.theta is None:
                state, m = self._hold(result, "approach", k, m, x_ref, state)
                continue
            self._valid_frame(state)
            last = k == c.approach_steps
            rec = self._record(result, "approach", k, not last, "", m, x_ref, state)
            if last or (rec.error_vision is not None and rec.error_vision <= c.approach_tol):
                rec.commanded = False
                break
            self._outer(m, x_ref, theta_ref, horizontal=False)
            theta_ref = self._solve(x_ref, theta_ref)
            theta_before, tension_before, l_before = m.theta, state.tension, state.length_ref
            near = rec.error_vision is not None and rec.error_vision < c.near_error
            out, state = self.feedback_step(state, theta_ref, m, result, gain=c.near_gain if near else 1.0)
            rec.stopped = out.stopped
            m = self.source.measure(state)
            if self.learner is not None and not out.stopped and m.theta is not None:
                # the executed change includes the co-contraction relief
                self.learner.observe(theta_before, m.theta, state.length_ref - l_before, tension_before)
        # ---- descent: feedback every `descend_step` until contact
        surface = self.targets.x_place[2]
        h = self.targets.x_ref[2] - surface
        prev_z, last_drop = None, 0.0
        at_level = self._holds = retries = 0
        after_retry = False  # the last command was a re-placement's move up
        k, steps = -1, 0  # k: record index (holds included); steps: valid frames, at most `descend_max_steps` (holds
        # have their own limit, `max_holds` in a row, so occluded frames do not use up the descent)
        while steps < c.descend_max_steps:
            k += 1
            if m.theta is None:
                state, m = self._hold(result, "descend", k, m, self.targets.x_place, state)
                continue
            steps += 1
            self._valid_frame(state)
            contact = ""
            if m.x_face is not None and m.x_face[2] - surface <= c.contact_margin and h <= c.contact_level + 1e-9:
                contact = f"measured face {1e3 * (m.x_face[2] - surface):.1f} mm above the paper"
            elif state.tension.max() > c.contact_tension:
                contact = f"tension {state.tension.max():.0f} N > {c.contact_tension:.0f} N"
            elif prev_z is not None and m.x_face is not None and last_drop > 0 and h <= 1e-9:
                drop = prev_z - float(m.x_face[2])
                if drop < c.stall_fraction * last_drop and m.x_face[2] - surface <= c.stall_margin:
                    contact = f"stall: face moved {drop * 1e3:.1f} mm on a {last_drop * 1e3:.0f} mm step"
            x_level = self.targets.x_place + np.array([0.0, 0.0, h])
            rec = self._record(result, "descend", k, not contact, contact, m, x_level, state)
            result.descent_true.append(rec.error_true)
            e_xy = np.inf if m.x_face is None else float(np.linalg.norm((x_level - m.x_face)[:2]))
            if after_retry and contact and not c.retry_stuck:  # the move up did not leave the paper: press here
                retries = c.touchdown_retries
            retry = bool(contact) and c.fine_placement and retries < c.touchdown_retries and m.x_face is not None
            retry = after_retry = retry and e_xy > c.touchdown_tol
            if contact and not retry:
                result.contact_step, result.contact_reason = k, contact
                break
            h_prev = h
            if retry:  # touched the paper off target: straight up, then the final level, hover and touchdown again
                retries += 1
                result.touchdown_retries += 1
                rec.commanded = True
                rec.reason = f"{contact}, {e_xy * 1e3:.1f} mm off x_place: up and placed again (retry {retries})"
                h, at_level = c.final_level, 0
                self.placer.forget()
            elif h > 1e-9:  # levels above the paper: the next one once the horizontal error is small
                self._outer(m, x_level, theta_ref, horizontal=True)
                at_level += 1
                last_level = h <= c.final_level + 1e-9
                tol = c.final_level_tol if last_level else c.level_tol
                max_steps = c.final_level_steps if last_level else c.level_max_steps
                hover = c.touchdown_hover > 0 and h <= c.touchdown_hover + 1e-9
                if steps == 1 or e_xy <= tol or at_level >= max_steps or hover:
                    at_level = 0  # after the final level: the hover just above the paper (if any), then onto it
                    if not last_level:
                        h = max(h - c.descend_step, c.final_level)
                    else:
                        h = c.touchdown_hover if c.touchdown_hover > 0 and not hover else -c.touchdown_depth
            else:  # at or below the paper without contact: `touchdown_step` lower each time, to `descend_step` below
                self._outer(m, x_level, theta_ref, horizontal=True)
                h = max(h - c.touchdown_step, -c.descend_step)
            prev_z = None if m.x_face is None else float(m.x_face[2])
            # at the lowest aim the level stays while the feedback keeps pushing: expect a full step's drop again
            last_drop = h_prev - h if h < h_prev - 1e-9 else (c.touchdown_step if h <= 1e-9 else 0.0)
            theta_ref = self._solve(self.targets.x_place + np.array([0.0, 0.0, h]), theta_ref)
            self._descent_dither(h, theta_ref)
            delta = None
            if c.fine_placement and h <= c.final_level + 1e-9 and m.x_face is not None:
                # task-space steps with the secant gain (`stamp_task.placement`): dithered ones (the final level,
                # the hover) teach it; the hover and the plain ones onto the paper aim the whole way (gain 1)
                x_aim = self.targets.x_place + np.array([0.0, 0.0, h])
                if retry:  # straight up to `contact_level` (a sideways move on the paper drags the face)
                    x_aim = np.array([m.x_face[0], m.x_face[1], surface + c.contact_level])
                far = h > c.touchdown_hover + 1e-9
                # (the move up after an off-target touch starts on the paper: it does not teach B; gain 1)
                learn, gain = h > 1e-9 and not retry, None if far and not retry else 1.0
                u = self.placer.step(m.x_face, x_aim, learn=learn, gain=gain)
                try:
                    delta = face_move_lengths(self.geo, self.ik, m.theta, u)
                except OlfcError:  # near a singular posture: the joint-space step below instead
                    self.placer.forget()
            if delta is not None:
                out, state = self._execute(state, delta, result)
            else:
                out, state = self.feedback_step(state, theta_ref, m, result)
            rec.stopped = out.stopped
            m = self.source.measure(state)
        if result.contact_step is None:
            result.contact_reason = "no contact detected within the descent step limit (pressing anyway)"
        result.outer_correction = self.shift.copy()
        result.tilt_correction = self.tilt.copy()
        # ---- press and rocking (force press, or length offsets): feedback frozen; sample the imprint at rest
        self.recorder.unwatch()  # contacts from here on are the imprint, not stray marks
        if self.dither is not None:  # a dither in contact would slide the stamp over the paper
            self.dither.enabled = False
        l_contact = state.length_ref.copy()
        # The press aims `press_depth` below the paper, counted from the last descent command when it aimed at or
        # below the paper, else (contact seen on a level above it) from the measured face height: a contact read a
        # little above the paper still presses.
        if h <= 1e-9:  # h: the height the last descent command aimed at (it changes only when a command is sent)
            z_contact = max(h, -c.press_depth)
        else:
            z_contact = 0.0 if m.x_face is None else float(np.clip(m.x_face[2] - surface, 0.0, c.contact_level))
        theta_surface = self._solve(self.targets.x_place + np.array([0.0, 0.0, z_contact]), theta_ref)
        l_surface = self.geo.motor_lengths(theta_surface)
        theta_press = m.theta if m.theta is not None else theta_surface  # θ [rad] at contact (estimate)
        f_contact = state.tension.copy()  # [N] the tensions at contact, before the press
        if c.press_mode == "force":
            state = self._force_press(state, theta_press, result)
        else:
            state = self._offset_press(state, l_contact, theta_surface, l_surface, result)
        # ---- lift: release the press, then feedback steps up through the descent's levels (vision, outer loop kept
        # horizontal, dithered as on the way down once off the paper) to x_ref
        self.recorder.watch_lift(self.arm)
        servo_release = c.press_mode == "force" and c.release_steps > 0
        if servo_release:
            state = self._release_press(state, theta_press, f_contact, result)
        else:
            out, state = self._execute(state, l_contact - state.length_ref, result)
            self._record(result, "lift", 0, True, "release the press", Measurement(None, "lift", None), x_ref, state)
        if c.lift_force > 0:
            state = self._lift_off(state, theta_press, result, base=f_contact if servo_release else None)
        state = self._lift(state, theta_ref, result, k=2 if c.lift_force > 0 else 1)
        self.recorder.unwatch()
        return result


class _Abort(Exception):
    """Raised inside the routine to stop it; `run` relaxes the arm from `state` and records `reason`."""

    def __init__(self, state: BodyState, reason: str) -> None:
        super().__init__(reason)
        self.state, self.reason = state, reason


def _T_world_body(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    bid = model.body("torso").id
    T = np.eye(4)
    T[:3, :3] = data.xmat[bid].reshape(3, 3)
    T[:3, 3] = data.xpos[bid]
    return T
