"""The experiment harness: what every tool's run records, how its metrics.json is written, the shared options.

Every tool (each `olfc-experiment` subcommand, `stamp-calibrate`, `stamp-estimate`, `stamp-task`,
`stamp-sweep`) records the same things about a run: its name (`experiment`), its seeds (`seed`, and
`body_seed` where the config has one), its `config`, its wall time `runtime_s` [s] and a `provenance`
block (package versions, git commit, python, platform, argv). `Run.write` puts them around the tool's own
results and writes strict JSON (numpy values converted, non-finite floats as null) atomically.

Randomness is injected: the harness records the seeds; it sets no global random state, so a run's
numbers depend only on the seeds its config hands to the code.

The command-line pieces every tool shares live here too: `--no-progress`, `--cache-dir` and negative
numbers as option values (`--target-deg -10,...`).
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path
from typing import Any

from olfc.experiments.report import provenance, to_jsonable, write_metrics

__all__ = [
    "DEFAULT_CACHE_DIR",
    "SEED_FIELDS",
    "Run",
    "add_run_options",
    "join_negative_values",
    "provenance",
    "to_jsonable",
    "write_metrics",
]

#: Where pretrained networks are cached unless `--cache-dir` says otherwise.
DEFAULT_CACHE_DIR = "runs/cache"
#: Config fields recorded at the top level of metrics.json when the config has them.
SEED_FIELDS = ("seed", "body_seed")


def _config_dict(config: Any) -> dict:
    if dataclasses.is_dataclass(config) and not isinstance(config, type):
        return dataclasses.asdict(config)
    return dict(vars(config))


class Run:
    """One run of a tool: its name, config (a dataclass or a namespace) and output folder, timed from creation.

    `write(results)` writes `out_dir/metrics.json` = {experiment, **results, runtime_s, seed[, body_seed],
    config, **extra, provenance} and returns that dict (numpy values as given; the file is strict JSON).
    """

    def __init__(self, experiment: str, config: Any, out_dir: Path | str) -> None:
        self.experiment = experiment
        self.config = config
        self.out_dir = Path(out_dir)
        self.t0 = time.perf_counter()

    def __repr__(self) -> str:
        return f"Run({self.experiment!r}, out_dir={str(self.out_dir)!r})"

    @property
    def runtime_s(self) -> float:
        """Wall time since the run started [s]."""
        return time.perf_counter() - self.t0

    @property
    def path(self) -> Path:
        """The run's metrics.json."""
        return self.out_dir / "metrics.json"

    def seeds(self) -> dict:
        """The config's seeds (`SEED_FIELDS` it has)."""
        return {k: getattr(self.config, k) for k in SEED_FIELDS if hasattr(self.config, k)}

    def metrics(self, results: dict, config: dict | None = None, **extra: Any) -> dict:
        """The run's record around `results`; `config` replaces the config's own dict (e.g. with paths as text)."""
        record = {"experiment": self.experiment, **results, "runtime_s": self.runtime_s, **self.seeds()}
        record["config"] = _config_dict(self.config) if config is None else config
        return {**record, **extra}

    def write(self, results: dict, config: dict | None = None, **extra: Any) -> dict:
        """Write metrics.json (see the class docstring); returns the metrics."""
        metrics = self.metrics(results, config, **extra)
        write_metrics(self.out_dir, metrics)
        return metrics


def add_run_options(
    parser: argparse.ArgumentParser,
    cache_help: str = "where pretrained networks are cached",
    cache_default: Path | str | None = DEFAULT_CACHE_DIR,
) -> None:
    """The options every tool takes: `--no-progress` (hide progress bars) and `--cache-dir DIR` (default
    `cache_default`; `cache_help` says what the tool keeps there)."""
    parser.add_argument("--no-progress", action="store_true", help="hide progress bars")
    default = None if cache_default is None else Path(cache_default)
    parser.add_argument("--cache-dir", type=Path, default=default, help=f"{cache_help} (default: %(default)s)")


def join_negative_values(argv: list[str]) -> list[str]:
    """`--opt -10,...` → `--opt=-10,...`: argparse would read a negative value as a flag."""
    out: list[str] = []
    for token in argv:
        if out and out[-1].startswith("--") and "=" not in out[-1] and token[:2].replace(".", "").startswith("-"):
            if len(token) > 1 and (token[1].isdigit() or token[1] == "."):
                out[-1] = f"{out[-1]}={token}"
                continue
        out.append(token)
    return out
