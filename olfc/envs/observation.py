"""The environments' observation: the body's sensor readings and the target, as a Gymnasium `Dict` space.

Keys (SI, in the body's joint and muscle order): `theta` θ [rad] (n_joints,), `theta_ref` θ_ref [rad] (n_joints,),
`length` motor-side lengths l [m] (n_muscles,) (unbounded in the space: the motor travel
`body.length_range` differs from body to body), `length_ref` the last commanded l_ref [m] (n_muscles,) (an action
Δl is added to it), `tension` f [N] (n_muscles,), `slack` 1 where a muscle is slack (n_muscles,). All floats are
float64, so a controller reading the observation sees exactly the numbers of `olfc.body.BodyState`.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from olfc.body import BodyState, MusculoskeletalBody

__all__ = ["observation", "observation_space", "state_from_observation"]


def observation_space(body: MusculoskeletalBody) -> spaces.Dict:
    """The `Dict` space of `observation` for `body` (sizes and bounds from the body, never fixed constants)."""
    joints = body.joint_limits  # (n_joints, 2) [rad]
    n_muscles = len(body.muscle_names)
    return spaces.Dict(
        {
            "theta": spaces.Box(-np.pi, np.pi, shape=(len(body.joint_names),), dtype=np.float64),
            "theta_ref": spaces.Box(joints[:, 0], joints[:, 1], dtype=np.float64),
            "length": spaces.Box(-np.inf, np.inf, shape=(n_muscles,), dtype=np.float64),
            "length_ref": spaces.Box(-np.inf, np.inf, shape=(n_muscles,), dtype=np.float64),
            "tension": spaces.Box(0.0, np.inf, shape=(n_muscles,), dtype=np.float64),
            "slack": spaces.MultiBinary(n_muscles),
        }
    )


def observation(state: BodyState, theta: np.ndarray, theta_ref: np.ndarray) -> dict[str, np.ndarray]:
    """The observation of `state` with θ = `theta` [rad] (the joint sensors, or θ_est) and the target [rad]."""
    return {
        "theta": np.array(theta, dtype=np.float64),
        "theta_ref": np.array(theta_ref, dtype=np.float64),
        "length": np.array(state.length, dtype=np.float64),
        "length_ref": np.array(state.length_ref, dtype=np.float64),
        "tension": np.array(state.tension, dtype=np.float64),
        "slack": np.asarray(state.slack, dtype=np.int8),
    }


def state_from_observation(obs: dict[str, np.ndarray], time_s: float = 0.0) -> BodyState:
    """The `BodyState` an observation was made from (body clock `time_s` [s], which the observation omits), so any
    `olfc` controller can answer `delta_length(state_from_observation(obs), obs["theta_ref"])`."""
    return BodyState(
        theta=np.array(obs["theta"], dtype=float),
        length=np.array(obs["length"], dtype=float),
        tension=np.array(obs["tension"], dtype=float),
        length_ref=np.array(obs["length_ref"], dtype=float),
        time=float(time_s),
        slack=np.asarray(obs["slack"]).astype(bool),
    )
