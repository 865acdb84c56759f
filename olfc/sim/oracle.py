"""The oracle: a simulation-only controller that tries its commands on the true body first.

It shows what perfect one-step foresight gives, never a deployable controller: before every step
it rewinds the simulated arm (`SimulatedArm.snapshot` / `restore`) and rolls out up to `n_rollouts`
candidate commands on the true body, keeping the best. The candidates come from a band-edge planner
(`olfc.control.band_edge`) whose band edges and escalation are updated from each rollout (the true
rest reached, the true tensions), and the basic-feedback step. It is a greedy search, not a proven
optimum or bound: it learns nothing across episodes.
"""

from __future__ import annotations

import numpy as np

from olfc.body import BodyState
from olfc.control.band_edge import BandEdgeConfig, BandEdgeController
from olfc.control.base import FeedbackController
from olfc.errors import ConfigError, TensionLimitError
from olfc.geometric import GeometricModel
from olfc.sim.arm import SimulatedArm
from olfc.statics import LearnedStatics

__all__ = ["OracleController"]


class OracleController(FeedbackController):
    """Best of `n_rollouts` commands tried on the simulated arm itself (see the module docstring).

    Args:
        arm: the simulated arm the episode runs on (rewound after every rollout).
        geo: the geometric model (for the planner and the basic-feedback candidate).
        n_rollouts: candidate commands tried per step.
    """

    name = "oracle"

    def __init__(self, arm: SimulatedArm, geo: GeometricModel, n_rollouts: int = 8) -> None:
        if not isinstance(arm, SimulatedArm):
            raise ConfigError(f"the oracle needs a SimulatedArm (it rewinds the simulation), got {type(arm).__name__}")
        if n_rollouts < 1:
            raise ConfigError(f"n_rollouts must be >= 1, got {n_rollouts}")
        self.arm, self.geo, self.n_rollouts = arm, geo, n_rollouts
        self.design = geo.design
        friction = np.asarray(arm.config.joint_friction_Nm, float)
        self._planner = BandEdgeController(
            LearnedStatics(geo, edge_prior_Nm=friction), BandEdgeConfig(budget_N=0.9 * arm.config.tension_limit_N)
        )
        self.rollouts = 0

    def __repr__(self) -> str:
        return f"OracleController(n_rollouts={self.n_rollouts}, rollouts={self.rollouts})"

    def reset(self) -> None:
        self._planner.reset()

    def delta_length(self, state: BodyState, theta_ref: np.ndarray) -> np.ndarray:
        theta = self.current_theta(state)
        theta_ref = np.asarray(theta_ref, float)
        both = self.geo.lengths(np.stack([theta_ref, theta]))
        candidates = [both[0] - both[1]]
        snap = self.arm.snapshot()
        planner = self._planner
        planner.observe_step(state, theta_ref)  # the real step that led here
        best_dl, best_err = np.zeros(len(self.arm.muscle_names)), float(np.linalg.norm(theta_ref - theta))
        try:
            for i in range(self.n_rollouts):
                dl = candidates[0] if i == 0 else planner.plan_step(state, theta_ref)
                outcome = self._rollout(state, dl)
                self.arm.restore(snap)
                if outcome is None:
                    continue
                err = float(np.linalg.norm(theta_ref - outcome.theta))
                if err < best_err:
                    best_dl, best_err = dl, err
                planner.learn_from_rollout(state, outcome, theta_ref)
        finally:
            self.arm.restore(snap)
        return best_dl

    def _rollout(self, state: BodyState, dl: np.ndarray) -> BodyState | None:
        self.rollouts += 1
        lo, hi = self.arm.length_range.T
        try:
            return self.arm.command(np.clip(state.length_ref + dl, lo, hi))
        except TensionLimitError:
            return None
