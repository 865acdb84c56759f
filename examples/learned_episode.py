"""Online learning feedback control: a Type B network learns the body while it reaches θ_0.

The network is pretrained on geometric transitions (small settings here; the experiments use 60 000
samples and 150 epochs), learns online during a few episodes, then runs one frozen evaluation episode.
Usage: python examples/learned_episode.py [--samples 20000] [--epochs 30] [--learn 3] [--trials 5]
"""

import argparse

import numpy as np

from olfc.geometric import GeometricModel
from olfc.learning.pretraining import PretrainConfig
from olfc.protocol import THETA_0_DEG, ProtocolConfig, draw_starts, run_episode
from olfc.sim import SimArmConfig, SimulatedArm
from olfc.variants import make_learned


def main(argv: list[str] | None = None) -> np.ndarray:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--samples", type=int, default=20000, help="geometric pretraining samples")
    p.add_argument("--epochs", type=int, default=30, help="geometric pretraining epochs")
    p.add_argument("--learn", type=int, default=3, help="learning episodes (random starts)")
    p.add_argument("--trials", type=int, default=5, help="feedback trials per episode")
    args = p.parse_args(argv)

    arm = SimulatedArm(SimArmConfig(body_seed=0), seed=0)
    geo = GeometricModel().with_zero_offset(arm.zero_posture_lengths())
    learned = make_learned("B", geo, cache_dir=None, pretrain=PretrainConfig(samples=args.samples, epochs=args.epochs))
    theta_ref = np.deg2rad(THETA_0_DEG)
    rng = np.random.default_rng(0)
    proto = ProtocolConfig(n_trial_max=args.trials)
    learned.learn(arm, theta_ref, draw_starts(rng, args.learn), geo.motor_lengths, proto)  # online learning on
    result = run_episode(arm, learned.controller, theta_ref, draw_starts(rng, 1)[0], geo.motor_lengths, proto)
    print(f"{learned.learner!r}")
    print("after learning, error per trial [deg]:", np.round(result.error_deg, 1))
    return result.error_deg


if __name__ == "__main__":
    main()
