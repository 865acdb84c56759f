"""The simulated musculoskeletal arm (MuJoCo): one implementation of the body interface."""

from olfc.sim.arm import DESIGN_MJCF, SimArmConfig, SimulatedArm
from olfc.sim.muscle import WireLaw
from olfc.sim.scenarios import SCENARIOS, scenario_config

__all__ = ["DESIGN_MJCF", "SCENARIOS", "SimArmConfig", "SimulatedArm", "WireLaw", "scenario_config"]
