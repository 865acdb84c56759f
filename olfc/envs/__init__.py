"""Gymnasium environments of the simulated arm (optional extra `olfc[gym]`); importing this package registers them.

- `olfc/MusculoskeletalArm-v0` (`MusculoskeletalArmEnv`): the trial protocol's episode toward a target posture.
- `olfc/StampApproach-v0` (`stamp_task.approach_env.StampApproachEnv`): the stamp task's approach toward θ_ref of
  the stamp target above the paper. Registered by its import path only: `olfc` imports nothing of `stamp_task`.

`gymnasium.make("olfc/MusculoskeletalArm-v0")` after `import olfc.envs`, or in one line
`gymnasium.make("olfc.envs:olfc/MusculoskeletalArm-v0")`. Nothing else in `olfc` imports gymnasium.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # off-screen rendering; must precede the first mujoco import

try:
    import gymnasium
except ImportError as exc:  # pragma: no cover - depends on the installation
    raise ImportError("olfc.envs needs gymnasium: pip install 'olfc[gym]'") from exc

from olfc.envs.arm_env import MusculoskeletalArmEnv
from olfc.envs.observation import observation_space, state_from_observation

__all__ = ["ENV_IDS", "MusculoskeletalArmEnv", "observation_space", "register_envs", "state_from_observation"]

#: Environment id → entry point.
ENV_IDS: dict[str, str] = {
    "olfc/MusculoskeletalArm-v0": "olfc.envs.arm_env:MusculoskeletalArmEnv",
    "olfc/StampApproach-v0": "stamp_task.approach_env:StampApproachEnv",
}


def register_envs() -> None:
    """Register every id of `ENV_IDS` with gymnasium (again is harmless: ids already known are skipped)."""
    for env_id, entry_point in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point)


register_envs()
