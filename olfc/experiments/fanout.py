"""Fan-out of independent runs: one folder and one metrics.json per run, resumable, on local processes or Ray.

A tool that repeats one experiment over a grid (`stamp-sweep`: body × desk offset × seed; `olfc-experiment
benchmark`: body × target) describes each cell as a `RunSpec`: a folder name under the output folder, a
module-level function `fn(config, run_dir, **extra)` that writes `run_dir/metrics.json`, and the run's
config. `run_all` runs the specs and returns every run's metrics (loaded from its metrics.json) in spec order.

- **Resume.** A run is finished when its metrics.json holds `config_hash`, the hash of its function and its
  config (`config_hash`); `run_all` stamps it there after the function returns, atomically. A finished run
  with the same hash is skipped; one with another hash is run again (and said so on stderr). A run that was
  interrupted, killed or failed has no hash and runs again. `extra` (paths, the network cache) is not hashed.
- **Determinism.** Each run starts from its own seed (torch, numpy's and Python's global generators seeded
  from its hash) on one thread (`torch.set_num_threads(1)`; `OMP_NUM_THREADS=1` etc. in worker processes),
  so its numbers do not depend on `jobs`, on the backend or on what ran before it in the process.
- **Order.** A run with `after` starts once those runs have finished; a tool passes all its runs to one
  `run_all` call (prerequisites first) so that no run waits for more than its own prerequisites.
- **Backends.** `jobs=1` (local) runs in this process; `jobs>1` in that many worker processes, forked from a
  server that imported the run modules once; `backend="ray"` as Ray tasks, on a local instance or the cluster
  at `address`; `jobs=0`: one per CPU (olfc.experiments.fanout_pool).
- **Failures.** A failed run records `status: failed` and its traceback in its metrics.json; no new run
  starts and `RunFailedError` names it. Ctrl-C or a killed worker loses only the runs in progress.
- **Merge.** `write_plan` / `read_plan`: the tool's options in `OUT/fanout.json`, for `--merge OUT`.

Usage, folders and the cluster's requirements: docs/parallel_runs.md.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.util
import json
import logging
import os
import random
import traceback
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from olfc.errors import OlfcError
from olfc.experiments.fanout_pool import FanoutError, run_local, run_ray, start_server
from olfc.experiments.report import to_jsonable
from olfc.outputs import write_status, write_text_atomic

__all__ = [
    "BACKENDS",
    "FanoutError",
    "FanoutOptions",
    "RunFailedError",
    "RunSpec",
    "add_fanout_options",
    "collect",
    "config_hash",
    "execute",
    "fanout_options",
    "read_plan",
    "run_all",
    "start_workers",
    "write_plan",
]

BACKENDS = ("local", "ray")
#: The plan file of a fanned-out tool in its output folder.
PLAN_FILE = "fanout.json"

log = logging.getLogger(__name__)


class RunFailedError(OlfcError):
    """A run of the fan-out failed; the message is its reason followed by the run's folder name."""


@dataclass(frozen=True)
class RunSpec:
    """One run: its folder `name` under the output folder, `fn(config, run_dir, **extra)` (a module-level
    function that writes `run_dir/metrics.json`) and its `config` (hashed); `extra` is passed along unhashed.
    `after`: names of runs listed before it in the same `run_all` call that must finish before it starts (not
    hashed: what the run takes from them belongs in its config)."""

    name: str
    fn: Callable[..., Any]
    config: Any
    extra: dict = field(default_factory=dict)
    after: tuple[str, ...] = ()

    @property
    def config_hash(self) -> str:
        return config_hash(self.fn, self.config)


@dataclass(frozen=True)
class FanoutOptions:
    """How to run the runs: `jobs` at a time (0: one per CPU) on `backend`; Ray at `address` (None: local)."""

    jobs: int = 1
    backend: str = "local"
    address: str | None = None
    progress: bool = True

    def __post_init__(self) -> None:
        if self.jobs < 0:
            raise FanoutError(f"--jobs must be an integer >= 0 (0: one per CPU), got {self.jobs}")
        if self.backend not in BACKENDS:
            raise FanoutError(f"--backend must be one of {BACKENDS}, got {self.backend!r}")
        if self.address and self.backend != "ray":
            raise FanoutError("--address needs --backend ray")
        if self.backend == "ray" and importlib.util.find_spec("ray") is None:
            raise FanoutError("--backend ray needs ray: pip install 'olfc[ray]'")


def config_hash(fn: Callable, config: Any) -> str:
    """Hash of a run: `fn`'s qualified name and `config` as canonical JSON (16 hex digits)."""
    text = json.dumps({"run": f"{fn.__module__}.{fn.__qualname__}", "config": to_jsonable(config)}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def add_fanout_options(parser: argparse.ArgumentParser) -> None:
    """`--jobs`, `--backend`, `--address` and `--merge` (see the module docstring)."""
    g = parser.add_argument_group("parallel runs (see docs/parallel_runs.md)")
    g.add_argument("--jobs", type=int, default=1, help="runs at a time (0: one per CPU; default 1)")
    g.add_argument("--backend", choices=BACKENDS, default="local", help="local processes or Ray (default local)")
    g.add_argument("--address", default=None, help="address of a running Ray cluster (default: start a local one)")
    g.add_argument("--merge", type=Path, default=None, metavar="DIR", help="rebuild DIR's summary, run nothing")


def fanout_options(args: argparse.Namespace) -> FanoutOptions:
    """The `FanoutOptions` of parsed `add_fanout_options` arguments (`FanoutError` for bad values)."""
    return FanoutOptions(args.jobs, args.backend, args.address, not getattr(args, "no_progress", False))


def start_workers(argv: list[str], modules: Iterable[str]) -> None:
    """Start the local workers' server, importing `modules` (those of the run functions and `preload`), if
    `argv` asks for local workers (`--jobs` other than 1, no `--merge`): a tool calls it before its own heavy
    imports, so that both import at once. Options it cannot read start nothing; `run_all` starts the server
    anyway."""
    p = argparse.ArgumentParser(add_help=False, allow_abbrev=False, exit_on_error=False)
    add_fanout_options(p)
    try:
        args = p.parse_known_args(argv)[0]
    except argparse.ArgumentError:
        return
    if args.jobs != 1 and args.backend == "local" and args.merge is None:
        start_server(["torch", __name__, *modules])


def write_plan(out_dir: Path, tool: str, config: dict) -> Path:
    """Record `tool` and its `config` (JSON) in `out_dir/fanout.json` for `--merge`."""
    path = Path(out_dir) / PLAN_FILE
    text = json.dumps(to_jsonable({"tool": tool, "config": config}), indent=1, default=str)
    return write_text_atomic(path, text + "\n")


def read_plan(out_dir: Path, tool: str) -> dict:
    """The config `write_plan` recorded in `out_dir` for `tool`; `FanoutError` if there is none."""
    path = Path(out_dir) / PLAN_FILE
    try:
        plan = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise FanoutError(f"--merge {out_dir}: no readable {PLAN_FILE} (not an output folder of {tool})") from exc
    if not isinstance(plan, dict) or plan.get("tool") != tool or not isinstance(plan.get("config"), dict):
        raise FanoutError(f"--merge {out_dir}: {path.name} was written by {plan.get('tool')!r}, not {tool}")
    return plan["config"]


def _load(run_dir: Path) -> dict | None:
    try:
        metrics = json.loads((run_dir / "metrics.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return metrics if isinstance(metrics, dict) else None


def collect(specs: list[RunSpec], out_dir: Path) -> tuple[dict[str, dict], list[str], list[str]]:
    """The finished runs' metrics by name, the names of runs not finished, and those finished with another
    config hash (stale)."""
    done, missing, stale = {}, [], []
    for spec in specs:
        m = _load(Path(out_dir) / spec.name)
        if m is not None and m.get("config_hash") == spec.config_hash:
            done[spec.name] = m
        else:
            missing.append(spec.name)
            if m is not None and "config_hash" in m:
                stale.append(spec.name)
    return done, missing, stale


def execute(spec: RunSpec, out_dir: str) -> tuple[str, str | None]:
    """Run `spec` in `out_dir` seeded from its hash on one torch thread; stamp its hash into its metrics.json.
    Returns (name, None) or (name, reason) when it failed (reason, traceback in its metrics.json)."""
    import torch

    run_dir, digest = Path(out_dir) / spec.name, spec.config_hash
    seed = int(digest[:8], 16)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    np.random.seed(seed)  # noqa: NPY002  (the global generator, for code that uses it)
    random.seed(seed)
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        spec.fn(spec.config, run_dir, **spec.extra)
        metrics = _load(run_dir)
        if metrics is None:
            raise FanoutError(f"{spec.fn.__qualname__} wrote no metrics.json")
        write_text_atomic(run_dir / "metrics.json", json.dumps({**metrics, "config_hash": digest}, indent=2) + "\n")
        return spec.name, None
    except Exception as exc:
        reason = str(exc) if isinstance(exc, OlfcError) else f"{type(exc).__name__}: {exc}"
        write_status(run_dir, "failed", reason, traceback=traceback.format_exc())
        return spec.name, reason
    finally:
        torch.set_num_threads(threads)


def _check_order(specs: list[RunSpec]) -> None:
    names: set[str] = set()
    for spec in specs:
        if spec.name in names:
            raise FanoutError(f"run names must be unique, got {[s.name for s in specs]}")
        if not names.issuperset(spec.after):
            later = sorted(set(spec.after) - names)
            raise FanoutError(f"run {spec.name} comes after runs not listed before it: {later}")
        names.add(spec.name)


def run_all(
    specs: list[RunSpec],
    out_dir: Path,
    options: FanoutOptions = FanoutOptions(),
    desc: str = "runs",
    preload: Iterable[str] = (),
) -> list:
    """Run the unfinished `specs` (see the module docstring), each once its `after` runs have finished, and
    return every run's metrics in spec order. `preload`: modules local worker processes import once before
    their first run, besides torch and the run functions' modules (olfc.experiments.fanout_pool).
    `RunFailedError` names the first run that failed, after the runs in progress have finished."""
    _check_order(specs)
    names = [s.name for s in specs]
    out = str(Path(out_dir).resolve())
    done, missing, stale = collect(specs, out_dir)
    if done:
        log.info("%s: %d of %d runs already finished, kept", desc, len(done), len(specs))
    if stale:
        log.warning("%s: config changed, running again: %s", desc, ", ".join(stale))
    pending = [s for s in specs if s.name in set(missing)]
    failures: list[tuple[str, str]] = []
    if pending:
        bar = tqdm(total=len(specs), initial=len(done), desc=desc, disable=not options.progress)

        def report(name: str, reason: str | None) -> bool:
            bar.update(1)
            if reason is not None:
                failures.append((name, reason))
            return not failures

        with bar:
            if options.backend == "ray":
                run_ray(pending, execute, out, options.jobs, options.address, set(done), report)
            else:
                jobs = min(options.jobs or os.cpu_count() or 1, len(pending))
                run_local(pending, execute, out, jobs, set(done), report, preload)
    if failures:
        name, reason = failures[0]
        more = f"; {len(failures) - 1} more failed" if len(failures) > 1 else ""
        raise RunFailedError(f"{reason} (run {name}{more})")
    finished, missing, _ = collect(specs, out_dir)
    if missing:
        raise FanoutError(f"runs without a finished metrics.json: {missing}")
    return [finished[n] for n in names]
