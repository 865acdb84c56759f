"""Named scenarios of the paper (Sec. IV-C): payload in the hand, torso bent, no joint sensors."""

from __future__ import annotations

import dataclasses

from olfc.errors import ConfigError
from olfc.sim.arm import SimArmConfig

__all__ = ["SCENARIOS", "scenario_config"]

#: Scenario name -> overrides of `SimArmConfig` fields. Paper values: 3.6 kg, 45 deg.
SCENARIOS: dict[str, dict[str, object]] = {
    "normal": {},
    "payload": {"payload_kg": 3.6},
    "bent": {"torso_bend_deg": 45.0},
    "no_joint_sensors": {"joint_sensors": False},
}


def scenario_config(name: str, base: SimArmConfig | None = None) -> SimArmConfig:
    """`base` (default config if None) with the overrides of scenario `name`."""
    if name not in SCENARIOS:
        raise ConfigError(f"unknown scenario {name!r}; choose one of {sorted(SCENARIOS)}")
    return dataclasses.replace(base or SimArmConfig(), **SCENARIOS[name])
