"""The stamp task end to end (paper Fig. 10): calibrate if needed, locate the targets, the routine before learning,
the learning phase, the routine after it; metrics.json, plots and annotated frames into the output folder."""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from olfc.experiments.harness import Run
from stamp_task.calibration_input import load_or_calibrate

log = logging.getLogger(__name__)

__all__ = ["run_task"]


def run_task(
    config,
    out_dir: Path,
    calibration_file: Path | None = None,
    viewer: bool = False,
    progress: bool = True,
    cache_dir: Path | None = Path("runs/cache"),
    observe=None,
) -> dict:
    """The stamp task of `config` (a `stamp_task.task_config.TaskConfig`) end to end: calibrate (if needed),
    targets, before run, learning, after run; writes metrics.json, plots and annotated frames into `out_dir` and
    returns the metrics. `viewer`: a live MuJoCo viewer refreshed every control tick; `observe`: an
    `olfc.observing.ObserveOptions` (video, Rerun log) or None.

    Torch runs on one intra-op thread during the task (restored afterwards): the after-learning run is chaotic in
    the last bits of the learned weights, and a multi-threaded sum changes them with the machine's core count
    (on body 0 the imprint moved from 19.8 to 5.4 mm between 2 threads and 1). One thread makes a seed repeatable
    across machines."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    observation = None
    if observe is not None and observe.any:
        from olfc.observing import Observation

        observation = Observation(observe, "stamp-task")
    try:
        return _run_task(config, out_dir, calibration_file, viewer, progress, cache_dir, observation)
    finally:
        torch.set_num_threads(threads)
        if observation is not None:
            observation.close()  # a failed run's video and log are finished too


class _RoutineRuns:
    """The routine runs and the learning phase of one task on `setup` (a `TaskSetup`): one progress bar over all
    of them, the first annotated frames of each run saved into `out_dir`, the observation's hooks."""

    def __init__(self, config, setup, out_dir: Path, progress: bool) -> None:
        self.config, self.setup, self.out_dir = config, setup, out_dir
        # per run: waypoints, approach, descent (upper bounds), press (6) and lift (up to 8)
        total = 2 * (5 + config.approach_steps + 1 + config.descend_max_steps + 14) + (
            config.episodes if config.learning else 0
        )
        self.bar = tqdm(total=total, desc="stamp task", disable=not progress)
        self.saved: list[str] = []

    def on_progress(self, phase, k) -> None:
        self.bar.update(1)
        self.bar.set_postfix_str(phase)
        if self.setup.watch is not None:
            self.setup.watch.progress(phase)

    def _frame_saver(self, tag: str):
        import cv2

        watch, tracker = self.setup.watch, self.setup.tracker

        def save(phase, k, m):
            if watch is not None:
                watch.frame(phase, k, m)
            if m.image is None or m.frame is None:
                return
            first = (phase, k) in (("approach", 0), ("descend", 0))
            wanted = first or m.occluded or (phase == "descend" and m.theta is None)
            if len(self.saved) < self.config.saved_frames and wanted:
                name = f"frame_{tag}_{phase}_{k:02d}{'_occluded' if m.occluded else ''}.png"
                img = tracker.draw(m.image, m.frame)
                cv2.imwrite(str(self.out_dir / name), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
                self.saved.append(name)

        return save

    def run(self, tag: str):
        """The routine from rest, `tag` "before" or "after" (learning). Returns (the `StampRoutine`, its
        `RunOutcome`, the messages for stderr)."""
        from stamp_task.routine import StampRoutine
        from stamp_task.sim_side import SimulationObserver
        from stamp_task.task_metrics import RunOutcome, run_summary

        s = self.setup
        s.arm.reset()
        s.tracker.T_camera_board_prev = None
        s.source.reset()
        observer = SimulationObserver(s.plant, s.x_place_true)
        if s.watch is not None:
            s.watch.run(f"{tag} learning", observer)
        routine = StampRoutine(
            s.body,
            s.geo,
            s.learned.controller,
            s.source,
            s.ik,
            s.targets,
            s.routine,
            observer,
            self._frame_saver(tag),
            self.on_progress,
        )
        t0 = time.perf_counter()
        result = routine.run()
        imprint = observer.imprint()
        summary, msgs = run_summary(result, imprint, time.perf_counter() - t0)
        return routine, RunOutcome(summary, result, imprint), msgs

    def learn(self, theta_ref: np.ndarray) -> dict:
        """The learning phase toward x_ref from the last waypoint, θ_ref [rad] the before run's; its metrics."""
        from stamp_task.learning_phase import LearningConfig, run_learning_phase
        from stamp_task.routine import WAYPOINTS_DEG
        from stamp_task.task_metrics import learning_metrics

        s = self.setup
        learning_cfg = LearningConfig(self.config.episodes, self.config.trials)
        if s.watch is not None:
            s.watch.run("learning")
        lsum = run_learning_phase(
            s.body,
            s.geo,
            s.learned.controller,
            s.learned.learner,
            s.source,
            s.ik,
            s.targets.x_ref,
            theta_ref,
            s.rng,
            learning_cfg,
            self.on_progress,
            start_posture=np.deg2rad(WAYPOINTS_DEG[-1]),
        )
        return learning_metrics(lsum, learning_cfg)

    def close(self) -> None:
        self.bar.update(max(0, self.bar.total - self.bar.n))  # the step counts are upper bounds: runs stop earlier
        self.bar.close()


def _run_task(config, out_dir, calibration_file, viewer, progress, cache_dir, observation=None) -> dict:
    from stamp_task.task_metrics import task_metrics
    from stamp_task.task_plots import plot_error_per_step, plot_imprint_map
    from stamp_task.task_setup import set_up_task

    record = Run("stamp-task", config, out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cal, calibration_file = load_or_calibrate(config, out_dir, calibration_file, progress)
    setup = set_up_task(config, cal, out_dir, cache_dir, observation)
    handle = None
    if viewer:
        from stamp_task.observing import open_viewer

        handle = open_viewer(setup.arm)  # refreshed after every control tick
    runs = _RoutineRuns(config, setup, out_dir, progress)
    routine_b, before, msgs = runs.run("before")
    learning, after = None, None
    if config.learning:
        learning = runs.learn(routine_b.theta_ref)
        _, after, msgs_a = runs.run("after")
        msgs += msgs_a
    runs.close()
    if handle is not None:
        handle.close()
    setup.camera.close()
    observed = None if setup.watch is None else setup.watch.observation.close()
    for msg in msgs:
        log.warning("stamp-task: %s", msg)

    metrics = task_metrics(config, setup, calibration_file, routine_b, before, after, learning, runs.saved)
    metrics["runtime_s"] = record.runtime_s
    if observed is not None:
        metrics["observed"] = observed
    metrics = record.write(metrics)
    plot_error_per_step(before.summary, None if after is None else after.summary, out_dir / "error_per_step.png")
    final = before if after is None else after
    plot_imprint_map(
        final.imprint, setup.x_place_true, setup.targets.x_place, setup.scene.stamp_radius, out_dir / "imprint_map.png"
    )
    return metrics
