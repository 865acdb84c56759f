"""SimulatedArm: the "true" musculoskeletal arm, built from the design MJCF with seeded errors.

The true body differs from the design the way a built robot differs from its CAD model:
every muscle attachment site is moved by a seeded Gaussian error and the link lengths are off by a
few mm (`body_seed`); muscles wrap around bone geoms (the design's geometric model sees straight
lines only); the wires are pull-only and nonlinear elastic (`WireLaw`); the joints carry Coulomb
friction (MuJoCo `frictionloss` with noslip iterations, so friction does not creep), the source of
the reproducible, rate-independent hysteresis of the paper's Fig. 3; gravity acts.

Frames: torso frame = world frame at the shoulder centre, x forward, y left, z up (see the MJCF).
Units: m, rad, N, s everywhere.
"""

from __future__ import annotations

import dataclasses
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from olfc.body import BodyState
from olfc.design import DEFAULT_DESIGN, DESIGN_MJCF, Design, get_design
from olfc.errors import ConfigError, InvalidCommandError, OlfcError, TensionLimitError
from olfc.sim.muscle import WireLaw

__all__ = ["DESIGN_MJCF", "SimArmConfig", "SimulatedArm"]


#: Longest accepted command ramp [s]; a longer duration is rejected (it would run for hours).
MAX_COMMAND_DURATION_S = 600.0


@dataclass(frozen=True)
class SimArmConfig:
    """Physics, sensors and scenario of the simulated arm. Defaults: the normal paper setup.

    Manufacturing errors (seeded by `body_seed`):
        site_error_mm: std of the Gaussian error on each coordinate of each muscle site [mm].
        link_error_mm: std of the error on the upper-arm and forearm lengths [mm].
    Muscles:
        wire: the pull-only wire law.
        tension_limit_N: hard limit per muscle; exceeding it stops the command [N].
        zero_tension_N: tension wound into every muscle at the zero posture [N].
        slack_threshold_N: below this a muscle is reported slack [N].
        slack_takeup: the muscle driver winds a slack wire until it carries `takeup_tension_N`
            (off by default: the paper's pure length control).
        takeup_tension_N: tension the slack take-up holds at least [N].
    Joints (in the design's joint order; None: the design's values, filled in at construction):
        joint_friction_Nm: Coulomb friction torque [N·m] (the hysteresis source).
        joint_damping: viscous damping [N·m·s/rad].
        joint_armature: rotor inertia [kg·m²].
    Integration:
        timestep_s: physics step [s]; control_dt_s: how often motor lengths are updated [s].
        settle_velocity_rad_s: the body counts as at rest below this joint speed [rad/s].
        settle_max_s: longest wait for rest after a command [s].
    Sensors:
        joint_sensors: False gives `theta is None` (vision-only mode).
        theta_noise_deg: std of Gaussian joint-angle noise [deg]; theta_resolution_deg: quantum [deg].
        tension_noise_N: std of Gaussian load-cell noise [N].
    Scenario:
        payload_kg: mass held in the hand [kg] (paper: 3.6).
        torso_bend_deg: torso bent forward about the torso y axis [deg] (paper: 45).
    Design:
        design: name of the design the true body is built from (`olfc.designs()`), or a path to its
            `NAME.json`.
    """

    body_seed: int = 0
    site_error_mm: float = 2.5
    link_error_mm: float = 3.0
    wire: WireLaw = field(default_factory=WireLaw)
    tension_limit_N: float = 800.0
    zero_tension_N: float = 20.0
    slack_threshold_N: float = 1.0
    slack_takeup: bool = False
    takeup_tension_N: float = 5.0
    joint_friction_Nm: tuple[float, ...] | None = None
    joint_damping: tuple[float, ...] | None = None
    joint_armature: tuple[float, ...] | None = None
    timestep_s: float = 0.002
    control_dt_s: float = 0.01
    settle_velocity_rad_s: float = 0.002
    settle_max_s: float = 3.0
    joint_sensors: bool = True
    theta_noise_deg: float = 0.0
    theta_resolution_deg: float = 0.0
    tension_noise_N: float = 0.0
    payload_kg: float = 0.0
    torso_bend_deg: float = 0.0
    design: str = DEFAULT_DESIGN

    def __post_init__(self) -> None:
        try:
            design = get_design(self.design)
        except OlfcError as exc:
            raise ConfigError(str(exc)) from exc
        for name in ("joint_friction_Nm", "joint_damping", "joint_armature"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, getattr(design, name))
        n_joints = design.n_joints
        if isinstance(self.body_seed, bool) or not isinstance(self.body_seed, (int, np.integer)) or self.body_seed < 0:
            raise ConfigError(f"body_seed must be an integer >= 0, got {self.body_seed!r}")
        if not isinstance(self.wire, WireLaw):
            raise ConfigError(f"wire must be a WireLaw, got {self.wire!r}")
        numbers = [f.name for f in dataclasses.fields(self) if f.type in (float, "float")]
        for name in numbers:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) or not np.isfinite(value):
                raise ConfigError(f"{name} must be a finite number, got {value!r}")
        for name in (
            "site_error_mm",
            "link_error_mm",
            "theta_noise_deg",
            "theta_resolution_deg",
            "tension_noise_N",
            "payload_kg",
            "zero_tension_N",
            "slack_threshold_N",
            "takeup_tension_N",
        ):
            if getattr(self, name) < 0:
                raise ConfigError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in ("tension_limit_N", "timestep_s", "control_dt_s", "settle_max_s", "settle_velocity_rad_s"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"{name} must be > 0, got {getattr(self, name)}")
        if not -90.0 <= self.torso_bend_deg <= 90.0:
            raise ConfigError(f"torso_bend_deg must be in [-90, 90] deg, got {self.torso_bend_deg}")
        if self.zero_tension_N >= self.tension_limit_N:
            raise ConfigError(f"zero_tension_N ({self.zero_tension_N} N) must be below tension_limit_N")
        for name in ("joint_friction_Nm", "joint_damping", "joint_armature"):
            values = getattr(self, name)
            try:
                arr = np.asarray(values, dtype=float)
            except (TypeError, ValueError) as exc:
                raise ConfigError(f"{name} must be {n_joints} numbers, got {values!r}") from exc
            if arr.shape != (n_joints,):
                raise ConfigError(f"{name} needs {n_joints} values (one per joint of {design.name!r}), got {values!r}")
            if not (np.all(np.isfinite(arr)) and np.all(arr >= 0)):
                raise ConfigError(f"{name} must be finite and >= 0 for every joint, got {values!r}")
        if self.control_dt_s < self.timestep_s:
            raise ConfigError("control_dt_s must be >= timestep_s")

    def to_dict(self) -> dict:
        """JSON-ready copy (for metrics.json)."""
        return dataclasses.asdict(self)

    def get_design(self) -> Design:
        """The `Design` named by `design`."""
        return get_design(self.design)


def build_true_model(
    config: SimArmConfig,
    design: Path | None = None,
    extend: Callable[[mujoco.MjSpec], None] | None = None,
) -> mujoco.MjModel:
    """Compile the true body: the design `config.design` (its MJCF, or `design` if given) with seeded errors,
    muscle law, friction and scenario.

    `extend(spec)` may add a scene around the arm (camera, desk, markers, massless attachments, light passive
    attachments such as the stamp's sprung face plate) before compiling; it must not change the arm's own joints,
    tendons or masses.
    """
    meta = config.get_design()
    spec = mujoco.MjSpec.from_file(str(meta.mjcf if design is None else design))
    rng = np.random.default_rng(config.body_seed)
    spec.option.timestep = config.timestep_s

    # Manufacturing errors: muscle attachment and via sites, then link lengths.
    muscle_sites = sorted({w.name for t in spec.tendons for w in _tendon_sites(t)})
    for name in muscle_sites:
        site = spec.site(name)
        site.pos = np.asarray(site.pos) + rng.normal(0.0, config.site_error_mm * 1e-3, 3)
    for body_name in meta.link_bodies:
        body = spec.body(body_name)
        body.pos = np.asarray(body.pos) + np.array([0.0, 0.0, rng.normal(0.0, config.link_error_mm * 1e-3)])

    for joint, fr, dmp, arm in zip(
        (spec.joint(n) for n in meta.joint_names),
        config.joint_friction_Nm,
        config.joint_damping,
        config.joint_armature,
        strict=True,
    ):
        joint.frictionloss = fr
        joint.damping = [dmp, 0.0, 0.0]  # MuJoCo 4: damping polynomial
        joint.armature = arm

    for tendon in spec.tendons:
        tendon.stiffness = [config.wire.k1, config.wire.k2, 0.0]
        tendon.springlength = [0.0, 1.0]  # dead band [0, l_motor]; l_motor is written each tick

    if config.payload_kg > 0:
        hand = spec.body(meta.hand_body)
        payload = hand.add_body(name="payload", pos=[0.0, 0.0, -0.03])
        payload.add_geom(
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[0.03, 0, 0],
            mass=config.payload_kg,
            contype=0,
            conaffinity=0,
            rgba=[0.3, 0.3, 0.3, 1],
        )
    if config.torso_bend_deg != 0:
        a = np.deg2rad(config.torso_bend_deg) / 2.0  # forward bend: rotate about +y
        spec.body(meta.torso_root).quat = [np.cos(a), 0.0, np.sin(a), 0.0]
    if extend is not None:
        extend(spec)
    return spec.compile()


def _tendon_sites(tendon: mujoco.MjsTendon) -> list:
    """The site wraps (origin, via, insertion) of a spec tendon, in path order."""
    return [w.target for w in tendon.path if w.type == mujoco.mjtWrap.mjWRAP_SITE]


class SimulatedArm:
    """The simulated arm behind the body interface (`olfc.body.MusculoskeletalBody`).

    Args:
        config: physics, sensors and scenario (`SimArmConfig`).
        seed: seed of the sensor noise (independent of `config.body_seed`).
        extend: optional scene builder `extend(spec)` (see `build_true_model`), e.g. the stamp scene.
    """

    def __init__(
        self,
        config: SimArmConfig | None = None,
        seed: int | None = 0,
        extend: Callable[[mujoco.MjSpec], None] | None = None,
    ) -> None:
        self.config = config or SimArmConfig()
        if not isinstance(self.config, SimArmConfig):
            raise ConfigError(f"config must be a SimArmConfig, got {self.config!r}")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
            raise ConfigError(f"seed must be an integer >= 0 or None, got {seed!r}")
        self.design = self.config.get_design()
        self.joint_names: tuple[str, ...] = self.design.joint_names
        self.muscle_names: tuple[str, ...] = self.design.muscle_names
        self.model = build_true_model(self.config, extend=extend)
        self.data = mujoco.MjData(self.model)
        self._seed = seed
        self._nstep = max(1, round(self.config.control_dt_s / self.config.timestep_s))
        self._joint_qpos = np.array([self.model.jnt_qposadr[self.model.joint(n).id] for n in self.joint_names])
        self._joint_dof = np.array([self.model.jnt_dofadr[self.model.joint(n).id] for n in self.joint_names])
        self._tendon_ids = np.array([self.model.tendon(n).id for n in self.muscle_names])
        self._scratch = mujoco.MjData(self.model)
        self._zero_lengths = self.path_lengths(np.zeros((1, self.design.n_joints)))[0] - self.config.wire.elongation(
            self.config.zero_tension_N
        )
        self._length_range = self._reachable_length_range()
        self.sim_seconds = 0.0  #: simulated time spent stepping [s]
        self.wall_seconds = 0.0  #: wall time spent stepping [s]
        #: ground-truth observers called after every control tick (metrics only, e.g. the stamp task's
        #: stray-mark monitor); controllers never see them
        self.tick_observers: list = []
        self.reset()

    def __repr__(self) -> str:
        c = self.config
        design = "" if c.design == DEFAULT_DESIGN else f"design={c.design!r}, "
        return (
            f"SimulatedArm({design}body_seed={c.body_seed}, payload_kg={c.payload_kg}, "
            f"torso_bend_deg={c.torso_bend_deg}, joint_sensors={c.joint_sensors}, "
            f"slack_takeup={c.slack_takeup})"
        )

    # ----------------------------------------------------------------------------- interface
    @property
    def joint_limits(self) -> np.ndarray:
        """Joint limits [rad], (n_joints, 2)."""
        return self.design.joint_limits

    @property
    def length_range(self) -> np.ndarray:
        """Reachable motor-side lengths [m], (n_muscles, 2)."""
        return self._length_range.copy()

    @property
    def tension_limit(self) -> np.ndarray:
        """Hard tension limit per muscle [N], (n_muscles,)."""
        return np.full(len(self.muscle_names), self.config.tension_limit_N)

    def zero_posture_lengths(self) -> np.ndarray:
        """Motor lengths [m] holding `zero_tension_N` in every muscle with the joints at θ = 0."""
        return self._zero_lengths.copy()

    def reset(self) -> BodyState:
        """Back to the initial state: θ = 0, muscles wound to the zero-posture lengths, at rest."""
        mujoco.mj_resetData(self.model, self.data)
        self._rng = np.random.default_rng(self._seed)
        self._length_ref = self._zero_lengths.copy()
        self._motor = self._zero_lengths.copy()
        self._write_motor(self._motor)
        mujoco.mj_forward(self.model, self.data)
        self._settle(check=False)
        self.data.time = 0.0
        return self.state()

    def state(self) -> BodyState:
        """Current sensor readings (with the configured noise)."""
        c = self.config
        theta = None
        if c.joint_sensors:
            theta = self.true_theta()
            if c.theta_noise_deg > 0:
                theta = theta + self._rng.normal(0.0, np.deg2rad(c.theta_noise_deg), theta.shape)
            if c.theta_resolution_deg > 0:
                q = np.deg2rad(c.theta_resolution_deg)
                theta = np.round(theta / q) * q
        true_tension = self.true_tension()
        tension = true_tension
        if c.tension_noise_N > 0:
            tension = np.maximum(tension + self._rng.normal(0.0, c.tension_noise_N, tension.shape), 0.0)
        return BodyState(
            theta=theta,
            length=self._motor.copy(),
            tension=tension,
            length_ref=self._length_ref.copy(),
            time=float(self.data.time),
            slack=true_tension < c.slack_threshold_N,
        )

    def command(self, length_ref: np.ndarray, duration: float = 3.0, settle: bool = True) -> BodyState:
        """Ramp the motor lengths linearly to `length_ref` [m] over `duration` [s].

        See `olfc.body.MusculoskeletalBody.command`. On over-tension the ramp stops, the motors
        return to the lengths held before this command, and `TensionLimitError` is raised.
        """
        target = self._validate(length_ref, duration)
        start = self._motor.copy()
        start_ref = self._length_ref.copy()
        n_ticks = max(1, round(duration / self.config.control_dt_s))
        for k in range(1, n_ticks + 1):
            self._tick(start + (target - start) * (k / n_ticks))
            self._check_tension(start, start_ref)
        self._length_ref = target.copy()
        if settle:
            self._settle(check=True, safe=(start, start_ref))
        return self.state()

    # ----------------------------------------------------------------------- ground truth
    def snapshot(self) -> dict:
        """The whole simulator state (physics, motors, sensor-noise generator): for `restore`.

        Simulation only (a real body cannot be rewound); the oracle of the benchmark uses it to try
        commands on the true body and undo them.
        """
        data = mujoco.MjData(self.model)
        mujoco.mj_copyData(data, self.model, self.data)
        return {
            "data": data,
            "motor": self._motor.copy(),
            "length_ref": self._length_ref.copy(),
            "rng": self._rng.bit_generator.state,
            "clock": (self.sim_seconds, self.wall_seconds),
        }

    def restore(self, snapshot: dict) -> None:
        """Go back to a `snapshot` (the clocks of `sim_seconds` / `wall_seconds` included)."""
        mujoco.mj_copyData(self.data, self.model, snapshot["data"])
        self._motor = snapshot["motor"].copy()
        self._length_ref = snapshot["length_ref"].copy()
        self._write_motor(self._motor)
        self._rng.bit_generator.state = snapshot["rng"]
        self.sim_seconds, self.wall_seconds = snapshot["clock"]

    def true_theta(self) -> np.ndarray:
        """Joint angles of the simulation [rad], (n_joints,), without sensor effects (ground truth)."""
        return self.data.qpos[self._joint_qpos].copy()

    def true_tension(self) -> np.ndarray:
        """Muscle tensions [N], (n_muscles,), without sensor noise: the wire law with the stiffness the physics uses
        (`model.tendon_stiffness`, `tendon_stiffnesspoly`), so a muscle whose stiffness is changed in the model
        (a fault) also reads differently."""
        x = np.maximum(self.data.ten_length[self._tendon_ids] - self._motor, 0.0)
        k1 = self.model.tendon_stiffness[self._tendon_ids]
        k2 = self.model.tendon_stiffnesspoly[self._tendon_ids, 0]
        return k1 * x + k2 * x * x

    def path_lengths(self, theta: np.ndarray) -> np.ndarray:
        """Muscle path lengths of the true body [m], (N, n_muscles), at postures `theta` [rad], (N, n_joints).

        Kinematic only (wraps included, no dynamics); for calibration, tests and metrics.
        """
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        out = np.empty((theta.shape[0], len(self.muscle_names)))
        d = self._scratch
        for i, q in enumerate(theta):
            d.qpos[self._joint_qpos] = q
            mujoco.mj_fwdPosition(self.model, d)
            out[i] = d.ten_length[self._tendon_ids]
        return out

    def moment_arms(self, theta: np.ndarray, step_rad: float = 1e-5) -> np.ndarray:
        """True muscle Jacobian ∂l/∂θ [m/rad], (n_muscles, n_joints), at the posture `theta` [rad], (n_joints,): central
        differences of `path_lengths` (ground truth, for metrics and tests)."""
        theta = np.asarray(theta, dtype=float)
        probes = [theta + step_rad * e for e in np.eye(len(theta))] + [theta - step_rad * e for e in np.eye(len(theta))]
        paths = self.path_lengths(np.vstack(probes))
        n = len(theta)
        return ((paths[:n] - paths[n:]) / (2 * step_rad)).T

    # ----------------------------------------------------------------------------- internals
    def _validate(self, length_ref: np.ndarray, duration: float) -> np.ndarray:
        try:
            target = np.array(length_ref, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidCommandError(f"length_ref must be numeric, got {length_ref!r}") from exc
        if target.shape != (len(self.muscle_names),):
            raise InvalidCommandError(f"length_ref must have shape ({len(self.muscle_names)},) [m], got {target.shape}")
        bad = ~np.isfinite(target)
        if bad.any():
            names = [self.muscle_names[i] for i in np.flatnonzero(bad)]
            raise InvalidCommandError(f"length_ref is NaN/inf for muscles {names}")
        numeric = isinstance(duration, (int, float, np.number)) and not isinstance(duration, bool)
        if not (numeric and 0 < duration <= MAX_COMMAND_DURATION_S):
            raise InvalidCommandError(
                f"duration must be a number of seconds in (0, {MAX_COMMAND_DURATION_S:.0f}], got {duration!r}"
            )
        lo, hi = self._length_range[:, 0], self._length_range[:, 1]
        out = (target < lo) | (target > hi)
        if out.any():
            i = int(np.flatnonzero(out)[0])
            raise InvalidCommandError(
                f"length_ref for {self.muscle_names[i]!r} is {target[i] * 1e3:.1f} mm, outside the "
                f"reachable range [{lo[i] * 1e3:.1f}, {hi[i] * 1e3:.1f}] mm "
                f"({int(out.sum())} muscle(s) out of range)"
            )
        return target

    def _write_motor(self, motor: np.ndarray) -> None:
        self.model.tendon_lengthspring[self._tendon_ids, 1] = motor

    def _tick(self, motor_cmd: np.ndarray) -> None:
        """Hold `motor_cmd` for one control period (slack take-up applied if enabled)."""
        motor = motor_cmd
        if self.config.slack_takeup:
            taut = self.data.ten_length[self._tendon_ids] - self.config.wire.elongation(self.config.takeup_tension_N)
            motor = np.minimum(motor_cmd, taut)
        self._motor = np.asarray(motor, dtype=float).copy()
        self._write_motor(self._motor)
        t0 = _time.perf_counter()
        mujoco.mj_step(self.model, self.data, nstep=self._nstep)
        self.wall_seconds += _time.perf_counter() - t0
        self.sim_seconds += self._nstep * self.model.opt.timestep
        for observe in self.tick_observers:
            observe()

    def _check_tension(self, safe_motor: np.ndarray, safe_ref: np.ndarray) -> None:
        tension = self.true_tension()
        over = tension > self.config.tension_limit_N
        if not over.any():
            return
        i = int(np.argmax(tension - self.config.tension_limit_N))
        muscle, value = self.muscle_names[i], float(tension[i])
        held = self._relax_to(safe_motor)
        self._length_ref = np.where(held != safe_motor, held, safe_ref)
        raise TensionLimitError(muscle, value, self.config.tension_limit_N, self.state())

    def _relax_to(self, motor: np.ndarray, duration: float = 1.0) -> np.ndarray:
        """Ramp back to `motor`; then unwind (lengthen) any muscle still above 90 % of its limit.

        Friction can leave the body elsewhere than where `motor` was safe, so the lengths held
        before the command are not always safe again; unwinding only ever lowers a wire's tension.
        Returns the motor lengths finally held.
        """
        start = self._motor.copy()
        n_ticks = max(1, round(duration / self.config.control_dt_s))
        for k in range(1, n_ticks + 1):
            self._tick(start + (motor - start) * (k / n_ticks))
        self._settle(check=False, hold=motor)
        held = motor.copy()
        for _ in range(50):
            over = self.true_tension() > 0.9 * self.config.tension_limit_N
            if not over.any():
                break
            held = np.where(over, held + 0.002, held)
            self._settle(check=False, hold=held)
        return held

    def _settle(
        self, check: bool, safe: tuple[np.ndarray, np.ndarray] | None = None, hold: np.ndarray | None = None
    ) -> None:
        """Hold the motors (at `hold`, default l_ref) until every joint is slower than the rest
        threshold for 0.1 s."""
        hold = self._length_ref if hold is None else hold
        still_needed = max(1, round(0.1 / self.config.control_dt_s))
        still = 0
        max_ticks = round(self.config.settle_max_s / self.config.control_dt_s)
        for _ in range(max_ticks):
            self._tick(hold)
            if check and safe is not None:
                self._check_tension(*safe)
            if np.abs(self.data.qvel[self._joint_dof]).max() < self.config.settle_velocity_rad_s:
                still += 1
                if still >= still_needed:
                    return
            else:
                still = 0

    def _reachable_length_range(self) -> np.ndarray:
        """Motor travel [m], (n_muscles, 2): from the path lengths over the joint range, with margins.

        Lower end: the shortest path minus the elongation at the tension limit (shorter would
        break the wire in any posture); upper end: the longest path plus 50 mm of slack.
        """
        rng = np.random.default_rng(12345)
        lim = self.joint_limits
        n = len(lim)
        samples = rng.uniform(lim[:, 0], lim[:, 1], size=(2000, n))
        corners = np.array(np.meshgrid(*lim)).reshape(n, -1).T
        lengths = self.path_lengths(np.vstack([samples, corners, np.zeros((1, n))]))
        lo = lengths.min(axis=0) - self.config.wire.elongation(self.config.tension_limit_N)
        hi = lengths.max(axis=0) + 0.05
        return np.stack([lo, hi], axis=1)
