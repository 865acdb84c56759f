"""BFC and the learned controller driving the Gymnasium environment, on the seeds of `olfc-experiment benchmark`.

The controller computes Δl from the observation, the environment executes it. The sequence is the benchmark's for
one body and one target: evaluation starts then learning starts drawn from `--seed`; BFC on a fresh body over the
evaluation starts; the learned controller (`DEFAULT_LEARNED`, band edge) on another fresh body, learning online on
the learning starts (5 trials each), then frozen over the evaluation starts. Its printed errors per trial [deg] are
those of `olfc-experiment benchmark` with the same options (`--oracle-starts 0`), rows BFC and band_edge.
Usage: python examples/gym_episode.py [--seed 0] [--body-seed 0] [--target-deg 30,-30,30,-60,30] [--eval-starts 5]
"""

import argparse
import sys

import gymnasium
import numpy as np

from olfc.control import GeometricFeedback
from olfc.envs import state_from_observation  # importing olfc.envs registers olfc/MusculoskeletalArm-v0
from olfc.experiments.harness import join_negative_values
from olfc.protocol import THETA_0_DEG, draw_starts, parse_target_deg
from olfc.variants import DEFAULT_LEARNED, make_learned

LEARN_TRIALS = 5  # trials of a learning episode (the benchmark's)


def rollout(env, controller, start: np.ndarray, n_trial: int, fresh_body: dict | None = None) -> list:
    """One episode from `start` [rad]: errors ‖θ_ref − θ‖ [deg] of trials 0..n_trial (a stop repeats the last one).
    With `fresh_body` ({"seed", "body_seed"}) a seeded reset builds a fresh body, else the episode goes on with the
    body the last one left."""
    options = {"start_deg": np.rad2deg(start), "n_trial": n_trial}
    seed = None
    if fresh_body is not None:
        seed, options["body_seed"] = fresh_body["seed"], fresh_body["body_seed"]
    obs, info = env.reset(seed=seed, options=options)
    controller.reset()
    errors = [info["error_deg"]]
    done = False
    while not done:
        delta = controller.delta_length(state_from_observation(obs, info["time_s"]), obs["theta_ref"])
        obs, _, terminated, truncated, info = env.step(delta)
        errors.append(info["error_deg"])
        done = terminated or truncated
    return errors + [errors[-1]] * (n_trial + 1 - len(errors))


def episodes(env, controller, starts: np.ndarray, n_trial: int, fresh_body: dict | None = None) -> list:
    """One episode per start [rad], in order; the first on a fresh body if `fresh_body` is given."""
    return [rollout(env, controller, s, n_trial, fresh_body if k == 0 else None) for k, s in enumerate(starts)]


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=0, help="seed of the starts (and the body's sensor noise)")
    p.add_argument("--body-seed", type=int, default=0, help="seed of the body's manufacturing errors")
    p.add_argument("--target-deg", default=",".join(str(v) for v in THETA_0_DEG), help="θ_ref [deg]")
    p.add_argument("--learn-episodes", type=int, default=10, help="learning episodes of the learned controller")
    p.add_argument("--eval-starts", type=int, default=5, help="evaluation starts")
    p.add_argument("--trials", type=int, default=10, help="feedback trials per evaluation episode")
    args = p.parse_args(join_negative_values(sys.argv[1:] if argv is None else list(argv)))
    target_deg = np.rad2deg(parse_target_deg(args.target_deg))
    rng = np.random.default_rng(args.seed)  # the benchmark's order: evaluation starts first
    eval_starts, learn_starts = draw_starts(rng, args.eval_starts), draw_starts(rng, args.learn_episodes)
    env = gymnasium.make(
        "olfc/MusculoskeletalArm-v0",
        body_seed=args.body_seed,
        target_deg=target_deg,
        n_trial=args.trials,
        tolerance_deg=None,  # every trial runs, as in the protocol
    )
    fresh = {"seed": args.seed, "body_seed": args.body_seed}

    # the design's geometric model calibrated to the zero posture of body `--body-seed` (the same for every fresh
    # body of that seed, so the controllers can be made before their first seeded reset)
    geo = env.unwrapped.geo

    # BFC on a fresh body (the first reset is seeded), the evaluation episodes one after the other on it
    bfc = GeometricFeedback(geo)
    bfc_errors = episodes(env, bfc, eval_starts, args.trials, fresh)

    # the learned controller on another fresh body: online learning, then frozen
    learned = make_learned(DEFAULT_LEARNED, geo, cache_dir=None, seed=args.seed)
    env.unwrapped.learner = learned.learner
    learn_errors = episodes(env, learned.controller, learn_starts, LEARN_TRIALS, fresh)
    learned.learner.frozen, env.unwrapped.learner = True, None  # evaluation: frozen, no learner, as the benchmark's
    eval_errors = episodes(env, learned.controller, eval_starts, args.trials)
    env.close()

    table = (("BFC", bfc_errors), (f"{DEFAULT_LEARNED} learning", learn_errors), (DEFAULT_LEARNED, eval_errors))
    for name, rows in table:
        for k, row in enumerate(rows):
            print(f"{name:>20} episode {k}: error per trial [deg] {np.round(row, 2).tolist()}")
    print(f"mean over evaluation starts [deg]: BFC {np.round(np.mean(bfc_errors, axis=0), 2).tolist()}")
    print(f"mean over evaluation starts [deg]: {DEFAULT_LEARNED} {np.round(np.mean(eval_errors, axis=0), 2).tolist()}")
    return {"BFC": np.array(bfc_errors), DEFAULT_LEARNED: np.array(eval_errors), "learn": np.array(learn_errors)}


if __name__ == "__main__":
    main()
