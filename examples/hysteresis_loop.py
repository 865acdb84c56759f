"""Hysteresis of the simulated arm (paper Fig. 3): sweep the elbow E-p 0 → −90 → 0° and back, print the loop.

The target posture becomes motor lengths through the geometric model plus the zero-posture offset and is
streamed to the body; joint friction makes the return branch lag the outbound one at equal θ_ref.
Usage: python examples/hysteresis_loop.py [--cycles 3] [--half-period-s 10]
"""

import argparse

import numpy as np

from olfc.experiments.hysteresis import analyse_sweep, sweep_joint
from olfc.geometric import GeometricModel
from olfc.sim import SimArmConfig, SimulatedArm

ELBOW = 3  # E-p in JOINT_NAMES


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cycles", type=int, default=3, help="sweep cycles (>= 2; cycle 1 is discarded)")
    p.add_argument("--half-period-s", type=float, default=10.0, help="duration of 0 -> -90 deg [s]")
    p.add_argument("--command-dt-s", type=float, default=0.1, help="period of the streamed commands [s]")
    args = p.parse_args(argv)

    arm = SimulatedArm(SimArmConfig(body_seed=0), seed=0)
    geo = GeometricModel().with_zero_offset(arm.zero_posture_lengths())
    sweep = sweep_joint(
        arm, geo.motor_lengths, ELBOW, np.deg2rad(-90.0), args.cycles, args.half_period_s, args.command_dt_s, False
    )
    loop = analyse_sweep(sweep)
    print(f"E-p loop width {loop['loop_width_deg']:.1f} deg, cycle spread {loop['cycle_spread_deg']:.3f} deg")
    return loop


if __name__ == "__main__":
    main()
