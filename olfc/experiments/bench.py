"""Benchmark `bench`: median time of a Type B Δl solve, an online update, a Type A and a BFC step.

Timings are measured here and reported, never asserted in tests. Each figure is the median over
`calls` calls at random postures of the start box (CPU, torch with one thread).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from olfc.body import BodyState
from olfc.experiments.harness import Run
from olfc.experiments.olfc_common import ExperimentBase, bfc_controller
from olfc.experiments.report import plt, save_figure
from olfc.geometric import GeometricModel
from olfc.protocol import draw_starts
from olfc.variants import make_learned

__all__ = ["BenchConfig", "run"]


@dataclass(frozen=True)
class BenchConfig(ExperimentBase):
    calls: int = field(default=200, metadata={"help": "calls per timing (>= 100)"})


def _median_ms(fn, args_list) -> float:
    times = []
    for args in args_list:
        t = time.perf_counter()
        fn(*args)
        times.append((time.perf_counter() - t) * 1e3)
    return float(np.median(times))


def run(config: BenchConfig, out_dir: Path, progress: bool = True) -> dict:
    record = Run("bench", config, out_dir)
    rng = np.random.default_rng(config.seed)
    geo = GeometricModel(config.design)
    n = max(100, config.calls)
    box = geo.design.start_range_deg
    thetas, refs = draw_starts(rng, n, box), draw_starts(rng, n, box)
    m = geo.n_muscles
    states = [BodyState(t, np.zeros(m), rng.uniform(0, 100, m), np.zeros(m), 0.0, np.zeros(m, bool)) for t in thetas]
    pre = config.pretrain()
    b, a, bt = (
        make_learned(v, geo, Path(config.cache_dir), config.seed, progress=progress, pretrain=pre)
        for v in ("B", "A", "B_tension")
    )
    bfc = bfc_controller(geo)
    for k in range(b.learner.config.n_thre + 1):  # fill the store past N_thre
        b.learner.store.add(thetas[k], refs[k], rng.normal(0, 0.01, m), states[k].tension)
    cases = list(zip(states, refs, strict=True))
    metrics = {
        "type_b_solve_ms": _median_ms(b.controller.delta_length, cases),
        "type_b_tension_solve_ms": _median_ms(bt.controller.delta_length, cases),
        "type_a_step_ms": _median_ms(a.controller.delta_length, cases),
        "bfc_step_ms": _median_ms(bfc.delta_length, cases),
        "online_update_ms": _median_ms(b.learner.update, [()] * n),
        "calls": n,
        "torch_threads": __import__("torch").get_num_threads(),
    }
    keys = [k for k in metrics if k.endswith("_ms")]
    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.barh(keys, [metrics[k] for k in keys], color="C0")
    ax.axvline(2.0, color="k", ls=":", label="Type B goal 2 ms")
    ax.set_xlabel(f"median time per call [ms] ({n} calls)")
    ax.legend()
    ax.grid(alpha=0.3, axis="x")
    save_figure(fig, Path(out_dir), "bench.png")
    metrics = record.write(metrics)
    return metrics
