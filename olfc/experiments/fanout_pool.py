"""Where and in which order the runs of `olfc.experiments.fanout` run: in this process, in local worker
processes or as Ray tasks.

- **Order.** A run starts once the runs it names in `after` have finished (in an earlier call or in this
  one); among the runs ready, the first in list order starts, at most `jobs` at a time. A tool therefore lists
  the runs others wait for first (the sweep: the calibrations, then the stamp-task runs), and all its runs go
  into one call, so a run starts as soon as its own prerequisites are done, not when every prerequisite is.
- **Local workers.** `jobs > 1` runs in one pool of `jobs` processes per call, forked from a `forkserver`
  process that imports the run functions' modules, torch and `preload` once: a worker starts with those
  imports done (instead of importing torch, MuJoCo etc. itself, as a `spawn` worker does) and ends without
  tearing down an interpreter. The server starts at the first call with `WORKER_ENV` in its environment (one
  BLAS / OpenMP thread) and serves the later calls of the tool's process, with the first call's imports and
  `sys.path`. Where `forkserver` does not exist (Windows) the workers are spawned.
- **Ray.** Each run is a Ray task (one CPU), at most `jobs` in flight (`jobs` 0: one per CPU of the cluster).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Hashable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager
from typing import Any

from olfc.errors import OlfcError

__all__ = ["WORKER_ENV", "FanoutError", "run_local", "run_ray", "start_server"]

#: Environment of every worker process: one thread per BLAS / OpenMP pool.
WORKER_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}

#: `task(spec, out)` -> (run name, failure reason or None): runs one spec (`fanout.execute`, module-level).
Task = Callable[[Any, str], "tuple[str, str | None]"]
#: Called with (run name, failure reason or None) as each run ends; False: start no further run.
Report = Callable[[str, "str | None"], bool]


class FanoutError(OlfcError):
    """Bad fan-out options, a missing plan, or a worker that died."""


@contextmanager
def _environment(values: dict[str, str]) -> Iterator[None]:
    """`values` in os.environ while the block runs (inherited by the processes it starts)."""
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _drive(
    pending: list,
    jobs: int,
    finished: set[str],
    start: Callable[[Any], Hashable],
    wait_any: Callable[[dict], tuple[Hashable, tuple[str, str | None]]],
    report: Report,
) -> None:
    """Start the ready runs of `pending` (their `after` in `finished`) in list order, `jobs` at a time, until
    all have ended or `report` said stop; `start(spec)` returns a key, `wait_any({key: name})` the key of a run
    that ended and its result."""
    queue, running, go = list(pending), {}, True
    while running or (go and queue):
        while go and len(running) < jobs:
            spec = next((s for s in queue if finished.issuperset(s.after)), None)
            if spec is None:
                break
            queue.remove(spec)
            running[start(spec)] = spec.name
        if not running:
            raise FanoutError(f"runs waiting for runs that did not finish: {[s.name for s in queue]}")
        key, (name, reason) = wait_any(running)
        del running[key]
        if reason is None:
            finished.add(name)
        go = report(name, reason) and go


def start_server(modules: Iterable[str]) -> bool:
    """Start the forkserver of the local workers (with `WORKER_ENV`), importing `modules` while this process
    goes on; nothing if it runs already. False where there is no forkserver."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return False
    multiprocessing.get_context("forkserver").set_forkserver_preload(sorted(modules))
    from multiprocessing import forkserver

    with _environment(WORKER_ENV):
        forkserver.ensure_running()
    return True


def _pool(jobs: int, modules: Iterable[str]) -> ProcessPoolExecutor:
    """`jobs` worker processes forked from the forkserver (which imports `modules` once), or spawned."""
    context = multiprocessing.get_context("forkserver" if start_server(modules) else "spawn")
    return ProcessPoolExecutor(max_workers=jobs, mp_context=context)


def run_local(
    pending: list, task: Task, out: str, jobs: int, finished: set[str], report: Report, preload: Iterable[str] = ()
) -> None:
    """Run `pending` with `task` in this process (`jobs` 1) or in `jobs` worker processes that import the
    modules of `task`, of the specs' functions and `preload` before their first run. Ctrl-C or a dead worker
    ends the runs in progress (`FanoutError` for the latter)."""
    if jobs == 1:
        results: dict[str, tuple[str, str | None]] = {}

        def start(spec) -> str:
            results[spec.name] = task(spec, out)
            return spec.name

        _drive(pending, 1, finished, start, lambda running: (k := next(iter(running)), results.pop(k)), report)
        return
    modules = {"torch", task.__module__, *(s.fn.__module__ for s in pending), *preload}
    with _environment(WORKER_ENV):  # inherited by the forkserver or the spawned workers
        _run_pool(pending, task, out, jobs, finished, report, modules)


def _run_pool(pending: list, task: Task, out: str, jobs: int, finished: set[str], report: Report, modules) -> None:
    pool = _pool(jobs, modules)

    def wait_local(running: dict) -> tuple[Any, tuple[str, str | None]]:
        future = next(iter(wait(running, return_when=FIRST_COMPLETED)[0]))
        try:
            return future, future.result()
        except Exception as exc:  # BrokenProcessPool: a worker was killed (`task` returns the run's failures)
            raise FanoutError(f"a worker process died while running {running[future]} ({exc})") from exc

    try:
        _drive(pending, jobs, finished, lambda spec: pool.submit(task, spec, out), wait_local, report)
    except BaseException:  # Ctrl-C or a dead worker: end the runs in progress (the finished ones are saved)
        for p in list((getattr(pool, "_processes", None) or {}).values()):
            if p.is_alive():
                p.terminate()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def run_ray(
    pending: list, task: Task, out: str, jobs: int, address: str | None, finished: set[str], report: Report
) -> None:
    """Run `pending` with `task` as Ray tasks on a local Ray instance (started and stopped here) or the
    cluster at `address`; `jobs` in flight (0: one per CPU of the cluster)."""
    try:
        import ray
    except ImportError as exc:
        raise FanoutError("--backend ray needs ray: pip install 'olfc[ray]'") from exc
    env = {"env_vars": {**WORKER_ENV, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}}
    started = not ray.is_initialized()
    if started:
        kwargs = {"address": address} if address else {"num_cpus": jobs or os.cpu_count(), "include_dashboard": False}
        ray.init(runtime_env=env, log_to_driver=False, **kwargs)
    running: dict = {}
    try:
        window = jobs or max(1, int(ray.cluster_resources().get("CPU", 1)))
        remote = ray.remote(num_cpus=1)(task)

        def start(spec):
            ref = remote.remote(spec, out)
            running[ref] = spec.name
            return ref

        def wait_ray(waiting: dict) -> tuple[Any, tuple[str, str | None]]:
            ref = ray.wait(list(waiting), num_returns=1)[0][0]
            running.pop(ref, None)
            try:
                return ref, ray.get(ref)
            except Exception as exc:  # the worker died (`task` returns the run's own failures)
                raise FanoutError(f"the Ray worker running {waiting[ref]} failed: {exc}") from exc

        _drive(pending, window, finished, start, wait_ray, report)
    finally:
        for ref in running:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()
