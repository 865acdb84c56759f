"""`olfc/StampApproach-v0`: the stamp task's approach as a Gymnasium environment (needs `olfc[gym]`).

The arm stands in the stamp scene (desk, paper, desk marker, the stamp in the hand). θ_ref is the stamp task's
5-constraint IK (`stamp_task.targets.StampIK`) of x_ref, the point `approach_height` (50 mm) above x_place on the
paper, solved from the routine's last waypoint, exactly as `stamp_task.routine.StampRoutine` does; x_place comes
from the desk marker's true pose in the body frame (the stamp task measures it with the head camera after a
calibration; the environment skips both).

An episode starts as the routine's does: feed-forward through the routine's waypoints (`WAYPOINTS_DEG`: from the
hanging pose, over the desk edge), each a guarded command with the routine's co-contraction relief, and no
feed-forward move to θ_ref. An unseeded `reset` on a body that already ran an episode goes back to the last
waypoint only (the arm is already over the desk). Steps, reward, `terminated` and `truncated` are those of
`olfc.envs.MusculoskeletalArmEnv` (one protocol feedback step per action).

Observation θ: the joint sensors (`theta_source = "joint_sensors"`, also in `info`), not the head camera's θ_est,
which needs the camera calibration first (`stamp-calibrate`). `info["face_error_m"]`: distance [m] of the stamp
face centre from x_ref by the design kinematics at the measured θ.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from olfc.body import BodyState
from olfc.control.safety import SafetyGuard
from olfc.envs.arm_env import TOLERANCE_DEG, MusculoskeletalArmEnv
from olfc.errors import ConfigError
from olfc.protocol import ProtocolConfig, TransitionObserver
from olfc.sim import SimArmConfig, SimulatedArm
from stamp_task.routine import WAYPOINTS_DEG, RoutineConfig
from stamp_task.scene import DESK_MARKER_SITE, SceneConfig, StampScene
from stamp_task.targets import StampIK, StampTargets, TargetConfig, stamp_targets
from stamp_task.truth import true_site_pose, true_T_world_body

__all__ = ["StampApproachEnv"]


class StampApproachEnv(MusculoskeletalArmEnv):
    """The approach to the stamp target above the paper (module docstring).

    Args:
        body_seed: seed of the simulated body's manufacturing errors.
        marker_offset_m: desk marker and paper moved along body x [m] (as `stamp-task --marker-offset-mm`).
        n_trial, tolerance_deg, protocol, body_config, learner, render_mode, width, height: as
            `olfc.envs.MusculoskeletalArmEnv`.
    """

    reset_options: ClassVar[tuple[str, ...]] = ("body_seed", "n_trial")
    theta_source: ClassVar[str] = "joint_sensors"

    def __init__(
        self,
        body_seed: int = 0,
        marker_offset_m: float = 0.0,
        n_trial: int | None = None,
        tolerance_deg: float | None = TOLERANCE_DEG,
        protocol: ProtocolConfig | None = None,
        body_config: dict | None = None,
        learner: TransitionObserver | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
    ) -> None:
        if not (isinstance(marker_offset_m, (int, float)) and abs(marker_offset_m) <= 0.05):
            raise ConfigError(f"marker_offset_m must be within [-0.05, 0.05] m, got {marker_offset_m!r}")
        self.marker_offset_m = float(marker_offset_m)
        self.scene_config = SceneConfig().desk_shifted(self.marker_offset_m)
        self.routine_config = RoutineConfig()
        self.ik = StampIK(self.scene_config.stamp_face_center_hand)
        super().__init__(
            body_seed, None, n_trial, tolerance_deg, protocol, body_config, learner, render_mode, width, height
        )

    def _make_body(self) -> SimulatedArm:
        config = SimArmConfig(body_seed=self.body_seed, **self.body_config)
        return SimulatedArm(config, seed=self._sensor_seed, extend=StampScene(self.scene_config).extend)

    def _build_body(self) -> None:
        """A fresh arm in the scene, its stamp targets and θ_ref (raises `UnreachableTargetError` before moving)."""
        super()._build_body()
        T_body_world = np.linalg.inv(true_T_world_body(self.body.model, self.body.data))
        T_body_marker = T_body_world @ true_site_pose(self.body.model, self.body.data, DESK_MARKER_SITE)
        self.targets: StampTargets = stamp_targets(T_body_marker, TargetConfig())
        self.theta_ref = self.ik.solve(self.targets.x_ref, np.deg2rad(WAYPOINTS_DEG[-1])).theta
        self._at_rest_pose = True  # the fresh arm hangs at θ = 0

    def _initial_target(self, target_deg) -> np.ndarray:
        return self.theta_ref

    def _start_episode(self, options: dict) -> BodyState:
        """The routine's waypoints (all of them from the hanging pose, else the last one)."""
        g = self.routine_config.guard
        guard = SafetyGuard(g.c_length_m, slack_tension_N=g.slack_tension_N, slack_step_m=g.slack_step_m)
        waypoints = WAYPOINTS_DEG if self._at_rest_pose else WAYPOINTS_DEG[-1:]
        state = self.body.state()
        for deg in waypoints:
            delta = self.geo.motor_lengths(np.deg2rad(deg)) - state.length_ref
            state = guard.execute(self.body, state, delta, self.routine_config.command_s).state
            state = guard.relieve(self.body, state, g.relief_tension_N, g.relief_step_m)
        self._at_rest_pose = False
        return state

    def _info(self, executed: np.ndarray) -> dict:
        face, _ = self.ik.face_pose(self.measured_theta(self._state))
        return {
            **super()._info(executed),
            "theta_source": self.theta_source,
            "face_error_m": float(np.linalg.norm(face - self.targets.x_ref)),
        }
