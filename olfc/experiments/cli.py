"""`olfc-experiment NAME --out DIR [options]`: run one of the paper's experiments.

Options are generated from each experiment's frozen config dataclass (field name with dashes,
help text from the field metadata). Exit codes: 0 done; 1 the run failed (one-line reason on stderr
and `status` / `status_reason` in `OUT/metrics.json`); 2 bad input (one-line error), found before
any work starts: the config, `--out` and `--cache-dir` are checked first.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import json
import logging
import math
import sys
from collections.abc import Callable
from pathlib import Path

from olfc.errors import ConfigError, OlfcError
from olfc.experiments import (
    bench,
    benchmark,
    bfc,
    hysteresis,
    jmm,
    losses,
    model_accuracy,
    quantitative,
    report_all,
    situations,
    structures,
)
from olfc.experiments.harness import join_negative_values
from olfc.experiments.report import to_jsonable
from olfc.log import add_verbosity_options, apply_verbosity
from olfc.observing.session import add_observe_options, observe_options
from olfc.outputs import EXIT_BAD_INPUT, EXIT_DONE, EXIT_FAILED, prepare_dir, write_status

__all__ = ["EXPERIMENTS", "OBSERVABLE", "join_negative_values", "main"]

log = logging.getLogger(__name__)

#: name -> (config class, run function, one-line description)
EXPERIMENTS: dict[str, tuple[type, Callable, str]] = {
    "hysteresis": (
        hysteresis.HysteresisConfig,
        hysteresis.run,
        "paper Fig. 3: E-p 0→-90→0 and S-r 0→60→0 sweeps, loop width and reproducibility",
    ),
    "jmm": (jmm.JMMTrainConfig, jmm.run, "train the JMM h(θ, f) on geometric then self-body data; save the checkpoint"),
    "bfc": (
        bfc.BFCConfig,
        bfc.run,
        "paper Fig. 4: basic feedback control before/after training the JMM on sensor data",
    ),
    "structures": (
        structures.StructuresConfig,
        structures.run,
        "paper Figs. 6-7: Type A vs Type B (and variants) before, during and after online learning, with noise",
    ),
    "losses": (losses.LossesConfig, losses.run, "paper Fig. 8: Type B with losses L0, L1, L2 after learning"),
    "situations": (
        situations.SituationsConfig,
        situations.run,
        "paper Fig. 9: learned Type B with 3.6 kg in the hand and the torso bent 45 deg",
    ),
    "quantitative": (
        quantitative.QuantitativeConfig,
        quantitative.run,
        "finding 7: 5 random targets before/after 20 random-to-random learning episodes",
    ),
    "benchmark": (
        benchmark.BenchmarkConfig,
        benchmark.run,
        "every controller against BFC over bodies and targets (plain commands), with the oracle",
    ),
    "model-accuracy": (
        model_accuracy.ModelAccuracyConfig,
        model_accuracy.run,
        "simulation only: the band-edge model's one-step prediction and torque errors against the true body",
    ),
    "bench": (bench.BenchConfig, bench.run, "median Type B solve, online update, Type A and BFC step times [ms]"),
    "all": (report_all.AllConfig, report_all.run, "every experiment into one folder with report.md"),
}


def _observable(run: Callable) -> bool:
    """True for a run function that takes an `observation` (an experiment that moves a simulated arm and can be
    filmed and logged: `--video`, `--rerun`)."""
    return "observation" in inspect.signature(run).parameters


#: The experiments that take `--video` / `--video-fps` / `--rerun`.
OBSERVABLE = tuple(name for name, (_, run, _) in EXPERIMENTS.items() if _observable(run))


def _add_config_options(parser: argparse.ArgumentParser, config_cls: type) -> None:
    for f in dataclasses.fields(config_cls):
        flag = "--" + f.name.replace("_", "-")
        helptext = f.metadata.get("help", "")
        if f.type in (bool, "bool"):
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=f.default, help=helptext)
        else:
            kind = {"int": int, "float": float, "str": str}.get(str(f.type), f.type)
            parser.add_argument(flag, type=kind, default=f.default, help=f"{helptext} (default: %(default)s)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="olfc-experiment", description="Run an OLFC paper experiment on the simulated arm."
    )
    sub = parser.add_subparsers(dest="name", required=True, metavar="NAME")
    for name, (config_cls, _, description) in EXPERIMENTS.items():
        p = sub.add_parser(name, help=description, description=description)
        p.add_argument("--out", type=Path, default=Path("runs") / name, help="output folder (default: %(default)s)")
        p.add_argument("--no-progress", action="store_true", help="hide progress bars")
        add_verbosity_options(p)
        if name in OBSERVABLE:
            add_observe_options(p)
        _add_config_options(p, config_cls)
    return parser


#: Integer options that count something that must exist (>= 1); every other integer option is >= 0.
_AT_LEAST_ONE = {
    "cycles",
    "design_error_postures",
    "self_body_samples",
    "pretrain_samples",
    "pretrain_epochs",
    "n_eval",
    "n_rand_max",
    "n_targets",
    "calls",
}


def check_fields(config) -> None:
    """Checks every generated option shares (`ConfigError`): integers are >= 0 (counts that must exist >= 1),
    floats are finite, noise levels >= 0."""
    for f in dataclasses.fields(config):
        value, flag = getattr(config, f.name), "--" + f.name.replace("_", "-")
        if isinstance(value, int) and not isinstance(value, bool):
            least = 1 if f.name in _AT_LEAST_ONE else 0
            if value < least:
                raise ConfigError(f"{flag} must be an integer >= {least}, got {value!r}")
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"{flag} must be a finite number, got {value!r}")
        if "noise" in f.name and isinstance(value, float) and value < 0:
            raise ConfigError(f"{flag} must be >= 0, got {value!r}")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(join_negative_values(sys.argv[1:] if argv is None else list(argv)))
    apply_verbosity(args)
    import torch

    torch.set_num_threads(1)  # small networks: one thread is faster than two on 2 cores
    config_cls, run, _ = EXPERIMENTS[args.name]
    values = {f.name: getattr(args, f.name) for f in dataclasses.fields(config_cls)}
    prog = f"olfc-experiment {args.name}"
    try:
        config = config_cls(**values)
        check_fields(config)
        observe = observe_options(args) if args.name in OBSERVABLE else None
        prepare_dir(args.out, "--out")
        if getattr(config, "cache_dir", None):
            prepare_dir(config.cache_dir, "--cache-dir")
    except OlfcError as exc:
        log.error("%s: error: %s", prog, exc)
        return EXIT_BAD_INPUT
    observation = None
    if observe is not None and observe.any:
        from olfc.observing import Observation

        observation = Observation(observe, prog)
    kwargs = {} if observation is None else {"observation": observation}
    try:
        metrics = run(config, args.out, progress=not args.no_progress, **kwargs)
    except ConfigError as exc:  # bad input only the run could see (e.g. a target outside the joint limits)
        log.error("%s: error: %s", prog, exc)
        return EXIT_BAD_INPUT
    except OlfcError as exc:
        log.error("%s: failed: %s", prog, exc)
        try:
            write_status(args.out, "failed", str(exc), experiment=args.name)
        except OlfcError as write_exc:
            log.error("%s: %s", prog, write_exc)
        return EXIT_FAILED
    finally:
        if observation is not None:
            observation.close()
    write_status(args.out, "done", experiment=args.name)
    if args.name == "benchmark" and "summary" in metrics:  # a completed run that misses a goal says so
        from olfc.experiments.benchmark_report import goal_lines

        for line in goal_lines(to_jsonable(metrics))[:3]:
            if "not met" in line:
                log.warning("%s: goal missed: %s", prog, line[2:].replace("**", ""))
    summary = to_jsonable({k: v for k, v in metrics.items() if k not in ("config", "body_config")})
    print(json.dumps(_short(summary), indent=1)[:4000])
    print(f"wrote {args.out}/metrics.json and plots")
    return EXIT_DONE


def _short(obj):
    """Drop long lists from the console summary (they are in metrics.json)."""
    if isinstance(obj, dict):
        return {k: _short(v) for k, v in obj.items() if not isinstance(v, list)}
    return obj


if __name__ == "__main__":
    sys.exit(main())
