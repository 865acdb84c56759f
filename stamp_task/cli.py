"""`stamp-estimate --out DIR` (vision-only joint estimation) and `stamp-task --out DIR` (the stamp task, Fig. 10)."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import dataclasses
import logging
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from olfc.errors import OlfcError
from olfc.experiments.harness import DEFAULT_CACHE_DIR, Run, add_run_options, join_negative_values
from olfc.log import add_verbosity_options, apply_verbosity
from olfc.observing.session import add_observe_options, observe_options
from olfc.outputs import EXIT_BAD_INPUT, EXIT_DONE, EXIT_FAILED, prepare_dir, write_status
from olfc.protocol import command_posture
from olfc.variants import DEFAULT_LEARNED
from stamp_task.design_option import add_design_option, check_stamp_design
from stamp_task.outcome import check_common as _check_common
from stamp_task.outcome import failed as _failed
from stamp_task.outcome import goal_missed
from stamp_task.routine_options import add_routine_options, routine_overrides

log = logging.getLogger(__name__)

__all__ = [
    "EstimateConfig",
    "TaskConfig",
    "estimate_main",
    "run_estimation",
    "run_task",
    "task_main",
]

#: Where `stamp-task` caches the pretrained networks.
TASK_CACHE_DIR = Path(DEFAULT_CACHE_DIR)

#: Box of the random postures [deg] (S-r, S-p, S-y, E-p, E-y).
POSTURE_BOX_DEG = np.array([[0.0, 60.0], [-60.0, 0.0], [0.0, 60.0], [-100.0, -20.0], [0.0, 60.0]])


def _load_or_calibrate(config, out_dir: Path, calibration_file: Path | None, progress: bool = True):
    """The calibration of `calibration_file`, or a fresh one calibrated into `out_dir/calibration/`; the render
    size of `config` (width, height [px]) must match it. Returns (calibration, its file)."""
    from calibration.files import load_calibration

    if calibration_file is None:
        from stamp_task.sim_calibration import CalibrateConfig, run_calibration

        run_calibration(
            CalibrateConfig(seed=config.seed, body_seed=config.body_seed, width=config.width, height=config.height),
            out_dir / "calibration",
            progress,
        )
        calibration_file = out_dir / "calibration" / "calibration.json"
    cal = load_calibration(calibration_file)
    if (cal.camera.width, cal.camera.height) != (config.width, config.height):
        raise OlfcError(
            f"calibration is for {cal.camera.width}x{cal.camera.height} px, "
            f"the render is {config.width}x{config.height} px"
        )
    return cal, calibration_file


#: Stages of one `stamp-estimate` frame in the printed split (frame = render + detect + estimate).
_FRAME_STAGES = ("frame", "render", "detect", "estimate")


@dataclass(frozen=True)
class EstimateConfig:
    """Options of `stamp-estimate`: seeds, number of random postures, render size [px], frames to save."""

    seed: int = 0
    body_seed: int = 0
    postures: int = 40
    width: int = 1280
    height: int = 960
    saved_frames: int = 3

    def __post_init__(self) -> None:
        _check_common(self)
        if self.postures < 1:
            raise OlfcError(f"--postures must be >= 1, got {self.postures}")


def run_estimation(
    config: EstimateConfig,
    out_dir: Path,
    calibration_file: Path | None = None,
    progress: bool = True,
    record_dir: Path | None = None,
) -> dict:
    """Random postures with joint sensors off; θ_est vs ground truth; writes metrics.json, plots, frames.
    `progress`: show progress bars. `record_dir`: also write each commanded posture's image, the poses file (muscle
    lengths and tensions), ground truth and the calibration used there (`stamp_task.recorder`)."""
    import shutil

    import cv2

    from olfc.geometric import GeometricModel
    from olfc.sim import SimArmConfig, SimulatedArm
    from stamp_task.estimation import JointEstimator
    from stamp_task.estimation_report import TIMING_KEYS, frame_row, frame_timings_ms, plot_joint_errors, summarize
    from stamp_task.recorder import Recorder
    from stamp_task.scene import CAMERA_NAME, SceneConfig, StampScene
    from stamp_task.truth import true_intrinsics, true_T_body_camera
    from stamp_task.vision import MarkerTracker, SceneCamera

    record = Run("stamp-estimate", config, out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cal, calibration_file = _load_or_calibrate(config, out_dir, calibration_file, progress)
    scene_cfg = SceneConfig(width=config.width, height=config.height)
    scene = StampScene(scene_cfg)
    arm = SimulatedArm(
        SimArmConfig(body_seed=config.body_seed, joint_sensors=False), seed=config.seed, extend=scene.extend
    )
    geo = GeometricModel().with_zero_offset(arm.zero_posture_lengths())
    camera = SceneCamera(arm.model, CAMERA_NAME, config.width, config.height)
    estimator = JointEstimator(MarkerTracker(cal), geo, arm.joint_limits)
    recorder = None if record_dir is None else Recorder(record_dir)
    rng = np.random.default_rng(config.seed)
    rows, saved = [], 0
    timings: dict[str, list[float]] = {key: [] for key in TIMING_KEYS}
    for k in tqdm(range(config.postures), desc="postures", leave=False, disable=not progress):
        theta_cmd = np.deg2rad(rng.uniform(POSTURE_BOX_DEG[:, 0], POSTURE_BOX_DEG[:, 1]))
        try:
            state = command_posture(arm, geo, theta_cmd)
        except OlfcError as exc:
            rows.append({"index": k, "commanded": False, "reason": str(exc)})
            continue
        estimator.tracker.T_camera_board_prev = None  # postures are unrelated: no temporal prior
        t0 = time.perf_counter()
        if recorder is None:  # the camera renders the board's search region only while that holds the board
            image, render_s = None, None
            est = estimator.estimate_from(lambda region: camera.render(arm.data, region), state)
        else:  # recorded: the whole frame, estimated as `stamp-estimate --images` estimates it
            image = camera.render(arm.data)
            render_s = time.perf_counter() - t0
            est = estimator.estimate(image, state)
        t1 = time.perf_counter()
        truth = arm.true_theta()
        ms = frame_timings_ms(est, t1 - t0, render_s)
        for key, value in ms.items():
            timings[key].append(value)
        rows.append(frame_row(k, est, truth, timings_ms=ms, board_region=estimator.tracker.last_region is not None))
        if recorder is not None:
            recorder.add_pose(image, state, truth)
        if saved < config.saved_frames and (est.valid or saved == config.saved_frames - 1):
            img = estimator.tracker.draw(camera.render(arm.data) if image is None else image, est.frame)  # untimed
            cv2.imwrite(str(out_dir / f"frame_{k:03d}.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
            saved += 1
    if recorder is not None:
        recorder.write(
            arm.zero_posture_lengths(),
            true_intrinsics(arm.model, config.width, config.height),
            true_T_body_camera(arm.model, arm.data),
            scene_cfg.T_hand_board,
            {"tool": "stamp-estimate", "seed": config.seed, "body_seed": config.body_seed},
        )
        shutil.copyfile(calibration_file, recorder.out_dir / "calibration.json")
    camera.close()
    metrics = {"calibration_file": str(calibration_file), "postures": config.postures, **summarize(rows, timings)}
    metrics = record.write(metrics)
    plot_joint_errors(rows, out_dir / "joint_errors.png")
    return metrics


def estimate_main(argv: list[str] | None = None) -> int:
    """`stamp-estimate`: exit 0 done, 1 failed (no valid frame, or an error during the run; the reason on stderr
    and in metrics.json), 2 bad input (one-line error before any work, or a corrupt or mismatched recording)."""
    from calibration.files import load_calibration
    from calibration.recording import RecordingError
    from stamp_task.recorded_estimation import RecordedEstimateConfig, run_recorded_estimation

    p = argparse.ArgumentParser(prog="stamp-estimate", description="Vision-only joint estimation over random postures.")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--seed", type=int, default=0, help="seed of the postures (default 0)")
    p.add_argument("--body-seed", type=int, default=0, help="seed of the body's manufacturing errors (default 0)")
    p.add_argument(
        "--calibration",
        type=Path,
        default=None,
        help="calibration.json (default: calibrate into OUT first; with --images: IMAGES/calibration.json)",
    )
    p.add_argument("--postures", type=int, default=40, help="number of random postures (default 40)")
    p.add_argument("--width", type=int, default=1280, help="render width [px] (default 1280)")
    p.add_argument("--height", type=int, default=960, help="render height [px] (default 960)")
    p.add_argument("--record", type=Path, default=None, help="also write the images, poses.json and truth.json here")
    p.add_argument("--images", type=Path, default=None, help="estimate on this folder of recorded images instead")
    p.add_argument("--lengths", type=Path, default=None, help="poses file of --images: muscle lengths per image")
    add_run_options(p, "cache folder shared by the tools (this one trains no network and caches nothing)")
    add_design_option(p)
    add_verbosity_options(p)
    args = p.parse_args(join_negative_values(sys.argv[1:] if argv is None else list(argv)))
    apply_verbosity(args)
    recorded = args.images is not None or args.lengths is not None
    try:
        check_stamp_design(args.design)
        if recorded:
            if args.images is None or args.lengths is None:
                raise OlfcError("--images and --lengths go together")
            if args.record is not None:
                raise OlfcError("--record writes a simulated recording; it cannot be combined with --images")
            calibration = args.calibration or args.images / "calibration.json"
            if not calibration.is_file():
                raise OlfcError(f"no calibration file {str(calibration)!r}: give --calibration FILE")
            cfg = RecordedEstimateConfig(args.images, args.lengths, calibration)
            prepare_dir(args.out, "--out")
            load_calibration(calibration)
        else:
            cfg = EstimateConfig(args.seed, args.body_seed, args.postures, args.width, args.height)
            _preflight(cfg, args.out, args.calibration)
            if args.record is not None:
                prepare_dir(args.record, "--record")
    except (OlfcError, ValueError, OSError) as exc:
        log.error("stamp-estimate: error: %s", " ".join(str(exc).split()))
        return EXIT_BAD_INPUT
    try:
        if recorded:
            m = run_recorded_estimation(cfg, args.out, progress=not args.no_progress)
        else:
            record = {} if args.record is None else {"record_dir": args.record}
            m = run_estimation(cfg, args.out, args.calibration, progress=not args.no_progress, **record)
    except RecordingError as exc:
        write_status(args.out, "failed", str(exc))
        log.error("stamp-estimate: error: %s", " ".join(str(exc).split()))
        return EXIT_BAD_INPUT
    except (OlfcError, ValueError, OSError) as exc:
        return _failed("stamp-estimate", args.out, exc)
    if m["commanded"] == 0 or m["valid_fraction"] == 0:
        what = "images" if recorded else f"commanded postures (of {m['postures']})"
        reason = f"no valid frame in {m['commanded']} {what}"
        log.error("stamp-estimate: failed: %s", reason)
        write_status(args.out, "failed", reason)
        return EXIT_FAILED
    write_status(args.out, "done")

    def fmt(x: float | None) -> str:
        return "n/a" if x is None else f"{x:.2f}"

    print(
        f"valid {m['valid_fraction'] * 100:.0f} % of {m['commanded']} {'images' if recorded else 'postures'}; "
        f"joint error median {fmt(m['joint_error_deg_median'])} deg, p95 {fmt(m['joint_error_deg_p95'])} deg, "
        f"max valid {fmt(m['max_valid_error_deg'])} deg; frame {fmt(m['frame_ms_median'])} ms "
        f"-> {args.out / 'metrics.json'}"
    )
    print(
        "frame ms median / p95: "
        + ", ".join(
            f"{key} {fmt(m[f'{key}_ms_median'])} / {fmt(m[f'{key}_ms_p95'])}"
            for key in _FRAME_STAGES
            if f"{key}_ms_median" in m
        )
    )
    return 0


PRESS_MODES = ("force", "rotation")
PRESS_HELP = (
    "how the stamp presses once it touches: 'force' asks for the muscle tensions of a downward face force and "
    "rocking moments (the face stays where it touched); 'rotation' is the paper's press: the design-model length "
    "change of a pose 10 mm below the paper with the arm's rotation changed by +-3 deg about x and y in turn "
    "(default %(default)s)"
)
PRESS_FORCE_HELP = "face force [N] of the force press, 0-60 (default %(default)s)"
DITHER_HELP = (
    "first amplitude [deg] of the decaying per-joint dither after every free-space command, which erases the "
    "joint-friction history; each dithered command costs about 30 s of body time (default %(default)s = off, the "
    "paper's plain commands)"
)
VARIANT_HELP = (
    "the learned feedback controller: band_edge (the package's default learned controller) or a Type B variant "
    "(olfc-experiment structures --help lists them) (default %(default)s)"
)
CO_CONTRACTION_HELP = (
    "least tension [N] the band-edge controller plans for every muscle (co-contraction: stiffer joints, smaller "
    "stick-slip jumps); 0 = the controller's own setting (default %(default)s)"
)
GIMBAL_HELP = (
    "stiffness [N·m/rad] of the stamp face's self-aligning mount (two spring hinges, ±20 deg, like a stamp's foam "
    "cushion or a hand's grip); 0 = the face fixed rigidly to the forearm (default %(default)s)"
)


@dataclass(frozen=True)
class TaskConfig:
    """Options of `stamp-task` (CLI units: mm). Seeds, render size [px], desk-marker shift along x [mm],
    learning phase (episodes x trials), occluded fraction of frames, θ source, routine step limits."""

    seed: int = 0
    body_seed: int = 0
    width: int = 1280
    height: int = 960
    marker_offset_mm: float = 0.0
    learning: bool = True
    episodes: int = 10
    trials: int = 5
    occlude_fraction: float = 0.0
    joint_sensors: bool = False
    approach_steps: int = 8
    descend_max_steps: int = 30
    saved_frames: int = 6
    variant: str = DEFAULT_LEARNED
    slack_takeup: bool = False
    dither_deg: float = 0.0
    stamp_gimbal: float = 0.3
    press: str = "force"
    press_force_n: float = 20.0
    co_contraction_n: float = 100.0
    routine: tuple = ()  # ((RoutineConfig field, value), ...): the `--routine.<field>` overrides

    def __post_init__(self) -> None:
        from olfc.variants import VARIANTS
        from stamp_task.routine import RoutineConfig
        from stamp_task.routine_options import apply_routine_overrides

        _check_common(self)
        apply_routine_overrides(RoutineConfig(), self.routine)
        if self.press not in PRESS_MODES:
            raise OlfcError(f"--press must be one of {PRESS_MODES}, got {self.press!r}")
        if not 0.0 <= self.co_contraction_n <= 300.0:
            raise OlfcError(f"--co-contraction-N must be within [0, 300] N, got {self.co_contraction_n}")
        if not 0.0 < self.press_force_n <= 60.0:
            raise OlfcError(f"--press-force must be within (0, 60] N, got {self.press_force_n}")

        if not 0.0 <= self.stamp_gimbal <= 100.0:
            raise OlfcError(
                f"--stamp-gimbal must be within [0, 100] N·m/rad (0 = a rigid mount), got {self.stamp_gimbal}"
            )

        if not 0.0 <= self.dither_deg <= 30.0:
            raise OlfcError(f"--dither-deg must be within [0, 30] deg, got {self.dither_deg}")

        usable = [v for v in VARIANTS if v != "A"]
        if self.variant not in usable:
            raise OlfcError(f"--variant must be one of {usable}, got {self.variant!r}")
        if not 0.0 <= self.occlude_fraction <= 1.0:
            raise OlfcError(f"--occlude-fraction must be within [0, 1], got {self.occlude_fraction}")
        if not abs(self.marker_offset_mm) <= 100.0:
            raise OlfcError(f"--marker-offset-mm must be within ±100 mm, got {self.marker_offset_mm}")
        if self.episodes < 0 or self.trials < 1:
            raise OlfcError(f"--episodes must be >= 0 and --trials >= 1, got {self.episodes}, {self.trials}")
        if self.approach_steps < 1:
            raise OlfcError(f"--approach-steps must be >= 1, got {self.approach_steps}")


def _mm_list(values) -> list:
    return [None if v is None else float(v) * 1e3 for v in values]


def run_task(
    config: TaskConfig,
    out_dir: Path,
    calibration_file: Path | None = None,
    viewer: bool = False,
    progress: bool = True,
    cache_dir: Path | None = Path("runs/cache"),
    observe=None,
) -> dict:
    """The stamp task end to end: calibrate (if needed), targets, before run, learning, after run; writes
    metrics.json, plots and annotated frames into `out_dir` and returns the metrics. `viewer`: a live MuJoCo viewer
    refreshed every control tick; `observe`: an `olfc.observing.ObserveOptions` (video, Rerun log) or None.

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


def _run_task(config, out_dir, calibration_file, viewer, progress, cache_dir, observation=None) -> dict:
    import cv2
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from calibration.transforms import invert
    from olfc.control.dither import DitherConfig, DitheredBody
    from olfc.geometric import GeometricModel
    from olfc.sim import SimArmConfig, SimulatedArm
    from olfc.variants import make_learned
    from stamp_task.estimation import JointEstimator
    from stamp_task.learning_phase import LearningConfig, run_learning_phase
    from stamp_task.metering import MeteredBody
    from stamp_task.routine import WAYPOINTS_DEG, JointSensorSource, RoutineConfig, StampRoutine, VisionSource
    from stamp_task.routine_options import apply_routine_overrides
    from stamp_task.scene import CAMERA_NAME, DESK_MARKER_SITE, SceneConfig, StampScene
    from stamp_task.sim_side import SimulatedHeadCamera, SimulationObserver
    from stamp_task.targets import StampIK, TargetConfig, stamp_targets
    from stamp_task.truth import true_site_pose, true_T_world_body
    from stamp_task.vision import MarkerTracker, SceneCamera

    record = Run("stamp-task", config, out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cal, calibration_file = _load_or_calibrate(config, out_dir, calibration_file, progress)
    base = SceneConfig()
    dx = config.marker_offset_mm * 1e-3
    scene_cfg = SceneConfig(
        width=config.width,
        height=config.height,
        desk_marker_xy=(base.desk_marker_xy[0] + dx, base.desk_marker_xy[1]),
        paper_center=(base.paper_center[0] + dx, base.paper_center[1]),
        stamp_gimbal_stiffness=config.stamp_gimbal or None,
    )
    arm = SimulatedArm(
        SimArmConfig(body_seed=config.body_seed, joint_sensors=config.joint_sensors, slack_takeup=config.slack_takeup),
        seed=config.seed,
        extend=StampScene(scene_cfg).extend,
    )
    geo = GeometricModel().with_zero_offset(arm.zero_posture_lengths())
    plant = arm  # what the controllers command: the arm, or the arm with dithered settling
    if config.dither_deg > 0:
        plant = DitheredBody(arm, geo, DitherConfig(amplitude=np.deg2rad(config.dither_deg)))
    body = MeteredBody(plant)  # the body clock and the command count of each phase
    camera = SceneCamera(arm.model, CAMERA_NAME, config.width, config.height)
    tracker = MarkerTracker(cal)
    estimator = JointEstimator(tracker, geo, arm.joint_limits)
    ik = StampIK(scene_cfg.stamp_face_center_hand)
    rng = np.random.default_rng(config.seed)

    # 1. The desk marker, once, with the arm resting (the hand hides it later).
    rest_image = camera.render(arm.data)
    rest_frame = tracker.observe(rest_image)
    tracker.T_camera_board_prev = None
    desk = cal.markers.desk_marker_id
    if desk not in rest_frame.markers:
        raise OlfcError(
            f"the desk marker (id {desk}) is not visible with the arm resting: "
            f"{rest_frame.rejected_markers.get(desk, 'not detected')}"
        )
    T_body_marker = cal.T_body_camera @ rest_frame.markers[desk].T_camera_marker
    targets = stamp_targets(T_body_marker, TargetConfig())
    T_body_world = invert(true_T_world_body(arm.model, arm.data))
    marker_true = (T_body_world @ true_site_pose(arm.model, arm.data, DESK_MARKER_SITE))[:3, 3]
    x_place_true = stamp_targets(np.block([[np.eye(3), marker_true[:, None]], [np.zeros((1, 3)), 1.0]])).x_place
    cv2.imwrite(
        str(out_dir / "frame_rest_desk_marker.png"),
        cv2.cvtColor(tracker.draw(rest_image, rest_frame), cv2.COLOR_RGB2BGR),
    )

    learned = make_learned(config.variant, geo, cache_dir=cache_dir, seed=config.seed)
    learned.learner.frozen = True
    with_co_contraction(learned.controller, config.co_contraction_n)
    watch = None
    if observation is not None:
        from stamp_task.observing import TaskObservation

        watch = TaskObservation(observation, tracker, x_place_true)
        observation.attach(arm, "stamp task")
        learned.controller = watch.observation.controller(learned.controller)
    if config.joint_sensors:
        source = JointSensorSource(ik)
    else:
        source = VisionSource(
            SimulatedHeadCamera(arm.model, arm.data, camera),
            estimator,
            scene_cfg,
            config.occlude_fraction,
            np.random.default_rng(config.seed + 7),
        )
    base_cfg = RoutineConfig()
    routine_cfg = dataclasses.replace(
        base_cfg,
        approach=dataclasses.replace(base_cfg.approach, max_steps=config.approach_steps),
        descent=dataclasses.replace(base_cfg.descent, max_steps=config.descend_max_steps),
        press=dataclasses.replace(base_cfg.press, mode=config.press, force_N=config.press_force_n),
    )
    routine_cfg = apply_routine_overrides(routine_cfg, config.routine)

    handle = None
    if viewer:
        from stamp_task.observing import open_viewer

        handle = open_viewer(arm)  # refreshed after every control tick
    # per run: waypoints, approach, descent (upper bounds), press (6) and lift (up to 8)
    total = 2 * (5 + config.approach_steps + 1 + config.descend_max_steps + 14) + (
        config.episodes if config.learning else 0
    )
    bar = tqdm(total=total, desc="stamp task", disable=not progress)
    saved: list[str] = []

    def on_progress(phase, k):
        bar.update(1)
        bar.set_postfix_str(phase)
        if watch is not None:
            watch.progress(phase)

    def frame_saver(tag):
        def save(phase, k, m):
            if watch is not None:
                watch.frame(phase, k, m)
            if m.image is None or m.frame is None:
                return
            first = (phase, k) in (("approach", 0), ("descend", 0))
            if len(saved) < config.saved_frames and (first or m.occluded or (phase == "descend" and m.theta is None)):
                name = f"frame_{tag}_{phase}_{k:02d}{'_occluded' if m.occluded else ''}.png"
                img = tracker.draw(m.image, m.frame)
                cv2.imwrite(str(out_dir / name), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
                saved.append(name)

        return save

    def run_once(tag):
        arm.reset()
        tracker.T_camera_board_prev = None
        source.reset()
        observer = SimulationObserver(plant, x_place_true)
        if watch is not None:
            watch.run(f"{tag} learning", observer)
        routine = StampRoutine(
            body, geo, learned.controller, source, ik, targets, routine_cfg, observer, frame_saver(tag), on_progress
        )
        t0 = time.perf_counter()
        result = routine.run()
        return routine, result, observer.imprint(), time.perf_counter() - t0

    def summary(result, imprint, wall):
        stderr_msgs = []
        if result.aborted:
            stderr_msgs.append(f"routine aborted: {result.abort_reason}")
        stray = imprint.stray
        return {
            "body_time_s": result.body_use.body_time_s,
            "commands": result.body_use.commands,
            "stray_contact_s": None if stray is None else stray.far_contact_s,
            "stray_face_max_distance_mm": None
            if stray is None or stray.far_max_distance is None
            else stray.far_max_distance * 1e3,
            "touchdown_misses": result.touchdown_misses,
            "touchdown_replacements": result.touchdown_replacements,
            "phases": result.phases,
            "position_error_mm": _mm_list(result.approach_true),
            "position_error_fk_mm": _mm_list(result.approach_fk),
            "position_error_vision_mm": _mm_list(result.approach_vision),
            "final_position_error_mm": float(result.approach_true[-1]) * 1e3 if result.approach_true else None,
            "descent_error_mm": _mm_list(result.descent_true),
            "contact_step": result.contact_step,
            "contact_reason": result.contact_reason,
            "holds": result.holds,
            "recoveries": result.recoveries,
            "guard_stops": result.guard_stops,
            "aborted": result.aborted,
            "abort_reason": result.abort_reason,
            "outer_correction_mm": (result.outer_correction * 1e3).tolist(),
            "tilt_correction_deg": np.rad2deg(result.tilt_correction).tolist(),
            "imprint": imprint.to_metrics(),
            "wall_s": wall,
            "steps": [
                {
                    k: (
                        float(v) * 1e3
                        if k in ("error_fk", "error_vision", "error_true", "height_true") and v is not None
                        else v
                    )
                    for k, v in dataclasses.asdict(r).items()
                }
                for r in result.steps
            ],
        }, stderr_msgs

    routine_b, res_b, imp_b, wall_b = run_once("before")
    before, msgs = summary(res_b, imp_b, wall_b)
    learning = None
    if config.learning:
        learning_cfg = LearningConfig(config.episodes, config.trials)
        if watch is not None:
            watch.run("learning")
        lsum = run_learning_phase(
            body,
            geo,
            learned.controller,
            learned.learner,
            source,
            ik,
            targets.x_ref,
            routine_b.theta_ref,
            rng,
            learning_cfg,
            on_progress,
            start_posture=np.deg2rad(WAYPOINTS_DEG[-1]),
        )
        learning = dataclasses.asdict(lsum) | {
            "target_offset_mm": [1e3 * v for v in learning_cfg.target_offset],
            "target_box_mm": [1e3 * v for v in learning_cfg.target_box],
        }
        _, res_a, imp_a, wall_a = run_once("after")
        after, msgs_a = summary(res_a, imp_a, wall_a)
        msgs += msgs_a
        final_res, final_imp = res_a, imp_a
    else:
        after, final_res, final_imp = None, res_b, imp_b
    bar.update(max(0, bar.total - bar.n))  # the step counts are upper bounds: the routine usually stops earlier
    bar.close()
    if handle is not None:
        handle.close()
    camera.close()
    observed = None if watch is None else watch.observation.close()
    for msg in msgs:
        log.warning("stamp-task: %s", msg)

    metrics = {
        "config": config.__dict__,
        "seed": config.seed,
        "body_seed": config.body_seed,
        "calibration_file": str(calibration_file),
        "theta_source": "joint_sensors" if config.joint_sensors else "vision",
        "routine_config": {
            k: (float(v) if isinstance(v, float | np.floating) else v)
            for k, v in dataclasses.asdict(routine_cfg).items()
        },
        "targets": {
            "x_place_mm": (targets.x_place * 1e3).tolist(),
            "x_ref_mm": (targets.x_ref * 1e3).tolist(),
            "x_place_true_mm": (x_place_true * 1e3).tolist(),
            "x_place_estimate_error_mm": float(np.linalg.norm(targets.x_place - x_place_true) * 1e3),
            "theta_ref_deg": np.rad2deg(routine_b.theta_ref).tolist(),
            "theta_place_deg": np.rad2deg(routine_b.theta_place).tolist(),
        },
        "before": before,
        "after": after,
        "learning": learning,
        "imprint": final_imp.to_metrics(),
        "imprint_run": "after" if after is not None else "before",
        "aborted": final_res.aborted,
        "abort_reason": final_res.abort_reason,
        "frames": {
            "saved": saved,
            "rendered": getattr(source, "frames", 0),
            "occluded": getattr(source, "occluded_frames", 0),
        },
        "dither": None
        if not isinstance(plant, DitheredBody)
        else {
            **{k: float(v) for k, v in dataclasses.asdict(plant.config).items()},
            "amplitude_deg": float(np.rad2deg(plant.config.amplitude)),
            "dithered_commands": plant.dithers,
            "body_time_per_dithered_command_s": 2 * plant.config.cycles * plant.config.half_cycle_s
            + plant.config.half_cycle_s,
            "stopped_by_tension_limit": plant.dither_stops,
        },
        "runtime_s": record.runtime_s,
    }
    if observed is not None:
        metrics["observed"] = observed
    metrics = record.write(metrics)

    fig, ax = plt.subplots(figsize=(6.5, 4))
    for name, run in (("before learning", before), ("after learning", after)):
        if run is not None:
            y = [np.nan if v is None else v for v in run["position_error_mm"]]
            ax.plot(range(len(y)), y, "o-", label=name)
    ax.set(
        xlabel="feedback step",
        ylabel="‖x_ref − x_cur‖ [mm] (ground truth)",
        yscale="log",
        title="stamp approach: error per step",
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out_dir / "error_per_step.png", dpi=100)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5.5, 5))
    xy = final_imp.face_xy * 1e3
    ok = final_imp.touched
    ax.scatter(xy[ok, 0], xy[ok, 1], c=final_imp.max_sphere_force[ok], cmap="viridis", s=40, label="touched")
    ax.plot(*(x_place_true[:2] * 1e3), "r+", ms=14, mew=2, label="x_place (true)")
    ax.plot(*(targets.x_place[:2] * 1e3), "bx", ms=10, mew=2, label="x_place (vision)")
    if final_imp.center is not None:
        ax.plot(*(final_imp.center[:2] * 1e3), "k*", ms=12, label="imprint centre")
    if final_imp.stray is not None and final_imp.stray.farthest_xy is not None:
        ax.plot(*(final_imp.stray.farthest_xy * 1e3), "mv", ms=10, label="farthest stray mark (before the press)")
    r = scene_cfg.stamp_radius * 1e3
    ax.add_patch(plt.Circle(tuple(x_place_true[:2] * 1e3), r, fill=False, ls="--", color="r"))
    ax.set(
        xlabel="x [mm]",
        ylabel="y [mm]",
        aspect="equal",
        title=f"imprint: coverage {final_imp.coverage * 100:.0f} %, peak {final_imp.peak_force:.1f} N",
    )
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out_dir / "imprint_map.png", dpi=100)
    plt.close(fig)
    return metrics


def task_main(argv: list[str] | None = None) -> int:
    """`stamp-task`: the stamp routine before/after online learning. Exit 0 done (a missed imprint goal is said on
    stderr), 1 the routine aborted or the run failed (the reason on stderr and in metrics.json), 2 bad input."""
    p = argparse.ArgumentParser(prog="stamp-task", description="The stamp task (paper Fig. 10) in simulation.")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--seed", type=int, default=0, help="seed of learning targets, occlusion, sensors (default 0)")
    p.add_argument("--body-seed", type=int, default=0, help="seed of the body's manufacturing errors (default 0)")
    p.add_argument("--calibration", type=Path, default=None, help="calibration.json (default: calibrate first)")
    p.add_argument("--marker-offset-mm", type=float, default=0.0, help="shift desk marker and paper along x [mm]")
    p.add_argument("--no-learning", action="store_true", help="skip the learning phase and the after run")
    p.add_argument("--episodes", type=int, default=10, help="learning episodes (default 10)")
    p.add_argument("--trials", type=int, default=5, help="feedback trials per learning episode (default 5)")
    p.add_argument("--occlude-fraction", type=float, default=0.0, help="fraction of frames with the hand board hidden")
    p.add_argument("--joint-sensors", action="store_true", help="θ_cur from the joint sensors instead of vision")
    steps_help = "approach step limit (default %(default)s)"
    p.add_argument("--approach-steps", type=int, default=TaskConfig.approach_steps, help=steps_help)
    p.add_argument("--width", type=int, default=1280, help="render width [px] (default 1280)")
    p.add_argument("--height", type=int, default=960, help="render height [px] (default 960)")
    p.add_argument(
        "--viewer", action="store_true", help="open the MuJoCo viewer, refreshed every control tick (needs a display)"
    )
    add_observe_options(p)
    add_verbosity_options(p)
    p.add_argument(
        "--slack-takeup",
        action="store_true",
        help="the simulated muscle drivers wind slack wires to 5 N (default off: the paper's pure length control)",
    )
    p.add_argument("--dither-deg", type=float, default=TaskConfig.dither_deg, help=DITHER_HELP)
    p.add_argument("--variant", default=TaskConfig.variant, help=VARIANT_HELP)
    p.add_argument("--stamp-gimbal", type=float, default=TaskConfig.stamp_gimbal, help=GIMBAL_HELP)
    p.add_argument("--press", choices=PRESS_MODES, default=TaskConfig.press, help=PRESS_HELP)
    p.add_argument("--press-force", type=float, default=TaskConfig.press_force_n, help=PRESS_FORCE_HELP)
    p.add_argument("--co-contraction-N", type=float, default=TaskConfig.co_contraction_n, help=CO_CONTRACTION_HELP)
    add_routine_options(p)
    add_run_options(p, cache_default=TASK_CACHE_DIR)
    add_design_option(p)
    args = p.parse_args(join_negative_values(sys.argv[1:] if argv is None else list(argv)))
    apply_verbosity(args)
    try:
        check_stamp_design(args.design)
        observe = observe_options(args)
        cfg = TaskConfig(
            co_contraction_n=args.co_contraction_N,
            routine=routine_overrides(args),
            seed=args.seed,
            body_seed=args.body_seed,
            width=args.width,
            height=args.height,
            marker_offset_mm=args.marker_offset_mm,
            learning=not args.no_learning,
            episodes=args.episodes,
            trials=args.trials,
            occlude_fraction=args.occlude_fraction,
            joint_sensors=args.joint_sensors,
            approach_steps=args.approach_steps,
            variant=args.variant,
            slack_takeup=args.slack_takeup,
            dither_deg=args.dither_deg,
            stamp_gimbal=args.stamp_gimbal,
            press=args.press,
            press_force_n=args.press_force,
        )
        _preflight(cfg, args.out, args.calibration, args.cache_dir)
    except (OlfcError, ValueError, OSError) as exc:
        log.error("stamp-task: error: %s", exc)
        return EXIT_BAD_INPUT
    try:
        m = run_task(
            cfg,
            args.out,
            args.calibration,
            viewer=args.viewer,
            progress=not args.no_progress,
            cache_dir=args.cache_dir,
            observe=observe,
        )
    except (OlfcError, ValueError, OSError) as exc:
        return _failed("stamp-task", args.out, exc)

    def last(run):
        v = None if run is None else run["final_position_error_mm"]
        return "n/a" if v is None else f"{v:.1f}"

    imp = m["imprint"]
    ce = "n/a" if imp["center_error_mm"] is None else f"{imp['center_error_mm']:.1f}"
    sm = "n/a" if imp.get("smear_mm") is None else f"{imp['smear_mm']:.1f}"
    print(
        f"approach error before {last(m['before'])} mm, after {last(m['after'])} mm; imprint centre {ce} mm from "
        f"x_place, peak {imp['peak_force_N']:.1f} N, mean {imp['mean_force_N']:.1f} N, coverage "
        f"{imp['coverage'] * 100:.0f} %, smear {sm} mm; {_stray_and_time(m)}; "
        f"{m['runtime_s']:.0f} s -> {args.out / 'metrics.json'}"
        + (f" (aborted: {m['abort_reason']})" if m["aborted"] else "")
    )
    if m["aborted"]:
        log.error("stamp-task: failed: the routine aborted: %s", m["abort_reason"])
        write_status(args.out, "aborted", str(m["abort_reason"]))
        return EXIT_FAILED
    missed = goal_missed(imp)
    if missed:
        log.warning("stamp-task: goal missed: %s", missed)
    write_status(args.out, "done", missed, goal_met=not missed)
    return EXIT_DONE


def with_co_contraction(controller, tension_N: float):
    """Configure a band-edge controller to keep every muscle at `tension_N` [N] or more in its plans (its least
    planned tension; the tension of its fallback plan 1.5 times that). The co-contraction stiffens the joints, so a
    plain command's stick-slip lands closer to its target: on body 0 the descent's steps landed 2–5 mm from their
    levels with 100 N against 5–25 mm with the controller's own 3 N (docs/stamp_task.md). Other controllers and
    0 N: unchanged. Returns the controller."""
    from olfc.control.band_edge import BandEdgeController

    if isinstance(controller, BandEdgeController) and tension_N > 0:
        c = controller.config
        nominal = max(c.tension_nominal_N, 1.5 * tension_N)
        controller.config = dataclasses.replace(c, tension_min_N=tension_N, tension_nominal_N=nominal)
    return controller


def _stray_and_time(m: dict) -> str:
    """The summary line's stray contact (> 3 mm from x_place, before the press) and body time of each phase."""

    def s(v) -> str:
        return "n/a" if v is None else f"{v:.1f}"

    runs = [(name, m[name]) for name in ("before", "after") if m.get(name)]
    stray = ", ".join(f"{name} {s(r.get('stray_contact_s'))} s" for name, r in runs)
    parts = [f"{name} {s(r.get('body_time_s'))} s ({r.get('commands')} commands)" for name, r in runs]
    if m.get("learning"):
        lr = m["learning"]
        parts.insert(1, f"learning {s(lr.get('body_time_s'))} s ({lr.get('body_commands')} commands)")
    return f"stray contact {stray}; body time {', '.join(parts)}"


def _preflight(config, out_dir: Path, calibration_file: Path | None, cache_dir: Path | None = None) -> None:
    """Bad input found before any work: unusable output/cache folders, an invalid calibration file or one
    for another render size."""
    prepare_dir(out_dir, "--out")
    if cache_dir is not None:
        prepare_dir(cache_dir, "--cache-dir")
    if calibration_file is not None:
        _load_or_calibrate(config, out_dir, calibration_file)
