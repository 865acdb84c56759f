"""Online-update cost against the store size: `python -m olfc.learning.benchmark [SIZES ...]`.

For each store size N a store is filled with N random transitions (rad, m, N), then the median
wall time of `OnlineLearner.update` (one batch of N_data + N_limit + N_const samples, N_epoch Adam
steps) is measured over `--calls` updates, the sizes timed in turns. An untrained Type B network
on a small geometric pool is enough: the cost of an update does not depend on what the network has
learned. Prints one line per size and the ratio of the largest to the smallest.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time

import numpy as np
import torch

from olfc.geometric import GeometricModel
from olfc.learning.online import OnlineConfig, OnlineLearner
from olfc.learning.pretraining import PretrainConfig, geometric_transitions
from olfc.log import add_verbosity_options, apply_verbosity
from olfc.networks.transition import TypeBNetwork

__all__ = ["main", "update_times_ms"]

#: Untimed updates before each timing (warm-up).
_WARM_UP_CALLS = 10
log = logging.getLogger(__name__)


def _learner(n_store: int, seed: int = 0) -> OnlineLearner:
    """A learner on an untrained, scaled Type B network with `n_store` random samples in memory."""
    rng = np.random.default_rng(seed)
    geo = GeometricModel()
    pool = geometric_transitions(geo, 300, PretrainConfig(), seed=seed)
    torch.manual_seed(seed)
    net = TypeBNetwork.create()
    nj, nm = geo.n_joints, geo.n_muscles
    x, y = net.inputs_targets(pool)
    net.mlp.set_scaling(x, y)
    learner = OnlineLearner(net, pool, OnlineConfig(), rng=seed)
    for _ in range(n_store):
        learner.store.add(
            rng.normal(0, 0.3, nj), rng.normal(0, 0.3, nj), rng.normal(0, 0.01, nm), rng.uniform(0, 50, nm)
        )
    return learner


def update_times_ms(sizes: list[int], calls: int = 200, rounds: int = 5, seed: int = 0) -> dict[int, float]:
    """Median time of one online update [ms] per store size.

    The sizes are timed in turns (`rounds` rounds of `calls // rounds` updates each), so a change of the
    machine's load during the measurement affects every size alike.
    """
    learners = {n: _learner(n, seed) for n in sizes}
    times: dict[int, list[float]] = {n: [] for n in sizes}
    for learner in learners.values():
        for _ in range(_WARM_UP_CALLS):
            learner.update()
    per_round = max(1, calls // rounds)
    for _ in range(rounds):
        for n, learner in learners.items():
            for _ in range(per_round):
                t = time.perf_counter()
                learner.update()
                times[n].append((time.perf_counter() - t) * 1e3)
    return {n: float(np.median(t)) for n, t in times.items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m olfc.learning.benchmark", description=__doc__.splitlines()[0])
    parser.add_argument("sizes", nargs="*", type=int, default=[300, 20000], help="store sizes (default: 300 20000)")
    parser.add_argument("--calls", type=int, default=200, help="updates timed per size (default: 200)")
    add_verbosity_options(parser)
    args = parser.parse_args(argv)
    apply_verbosity(args)
    if not args.sizes or min(args.sizes) < 1 or args.calls < 1:
        log.error("benchmark: error: sizes and --calls must be >= 1")
        return 2
    torch.set_num_threads(1)
    results = update_times_ms(args.sizes, args.calls)
    for n, ms in results.items():
        print(f"store {n:>7d} samples: online update {ms:.2f} ms (median of {args.calls})")
    lo, hi = min(results), max(results)
    print(f"ratio {hi} / {lo} samples: {results[hi] / results[lo]:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
