"""`stamp-calibrate --out DIR`: calibrate the simulated head camera and the hand board, write calibration.json.

With `--record DIR` the run also writes its images and poses as a recording; with `--images DIR --poses FILE`
it calibrates from such a recording instead (`stamp_task.recorded_calibration`).

The simulated calibration run: it builds the stamp scene to produce images and poses, hands them to the
procedures of `calibration` (which know no scene, so the same procedures serve a real camera), and compares the
result with ground truth in metrics.json.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import logging
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from calibration.extrinsics import calibrate_camera_pose, calibrate_hand_board
from calibration.files import (
    Calibration,
    CalibrationError,
    HandBoardSpec,
    MarkerSpec,
    save_calibration,
)
from calibration.intrinsics import CharucoTarget, calibrate_intrinsics
from calibration.transforms import invert, look_at_rotation, make_transform, rotation_about, transform_errors
from olfc.errors import OlfcError
from olfc.experiments.harness import Run, add_run_options, join_negative_values
from olfc.log import add_verbosity_options, apply_verbosity
from olfc.outputs import EXIT_BAD_INPUT, EXIT_FAILED, prepare_dir, write_status
from olfc.protocol import command_posture
from stamp_task.design_option import add_design_option, check_stamp_design

__all__ = ["CalibrateConfig", "main", "run_calibration"]

log = logging.getLogger(__name__)

_JOINT_BOX_DEG = np.array([[0.0, 60.0], [-60.0, 0.0], [0.0, 60.0], [-100.0, -20.0], [0.0, 60.0]])


@dataclass(frozen=True)
class CalibrateConfig:
    """Options of `stamp-calibrate`: seeds, render size [px], ChArUco views, hand-board postures."""

    seed: int = 0
    body_seed: int = 0
    width: int = 1280
    height: int = 960
    views: int = 15
    postures: int = 30

    def __post_init__(self) -> None:
        for name in ("seed", "body_seed"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise CalibrationError(f"--{name.replace('_', '-')} must be an integer >= 0, got {value!r}")
        if self.views < 10:
            raise CalibrationError(f"--views must be >= 10 (intrinsics need 10 ChArUco views), got {self.views}")
        if self.postures < 3:
            raise CalibrationError(f"--postures must be >= 3, got {self.postures}")
        if not (160 <= self.width <= 4096 and 120 <= self.height <= 4096):
            raise CalibrationError(
                f"--width/--height must be within 160..4096 x 120..4096 px, got {self.width}x{self.height}"
            )


def _board_in_front(T_world_cam: np.ndarray, target, dist: float, u: float, v: float, tilt: np.ndarray) -> np.ndarray:
    """World pose of the ChArUco frame with its centre `dist` m in front of the camera, offset (u, v) in
    normalised image coordinates, facing the camera, tilted by `tilt` (rx, ry, rz) [rad]: rx about camera x, then
    -ry about y, then rz about z (the sign of ry is the one the seeded views were drawn with)."""
    sx, sy = target.squares[0] * target.square, target.squares[1] * target.square
    tilt_R = rotation_about("x", tilt[0]) @ rotation_about("y", -tilt[1]) @ rotation_about("z", tilt[2])
    R = T_world_cam[:3, :3] @ tilt_R  # board z ≈ camera z (into board)
    center_cam = np.array([u * dist, v * dist, dist])
    center_world = T_world_cam[:3, :3] @ center_cam + T_world_cam[:3, 3]
    return make_transform(R, center_world - R @ np.array([sx / 2.0, sy / 2.0, 0.0]))


def run_calibration(
    config: CalibrateConfig, out_dir: Path, progress: bool = True, record_dir: Path | None = None
) -> dict:
    """Calibrate in simulation; writes calibration.json and metrics.json into `out_dir`, returns the metrics.
    `progress`: show progress bars. `record_dir`: also write the ChArUco views, the image at every commanded
    hand-board posture, its poses file and ground truth there (`stamp_task.recorder`)."""
    from olfc.sim import SimArmConfig, SimulatedArm
    from stamp_task.kinematics import ArmKinematics
    from stamp_task.recorder import Recorder
    from stamp_task.scene import CAMERA_NAME, SceneConfig, StampScene
    from stamp_task.truth import (
        design_T_hand_board,
        true_intrinsics,
        true_site_pose,
        true_T_body_camera,
        true_T_world_body,
        true_upper_arm_length_error,
    )
    from stamp_task.vision import MarkerTracker, SceneCamera

    record = Run("stamp-calibrate", config, out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(config.seed)
    scene_cfg = SceneConfig(width=config.width, height=config.height, charuco=True)
    scene = StampScene(scene_cfg)
    arm = SimulatedArm(SimArmConfig(body_seed=config.body_seed), seed=config.seed, extend=scene.extend)
    model, data = arm.model, arm.data
    camera = SceneCamera(model, CAMERA_NAME, config.width, config.height)
    target = CharucoTarget(
        scene_cfg.charuco_squares, scene_cfg.charuco_square, scene_cfg.charuco_marker, scene_cfg.charuco_dictionary
    )

    # Where the camera was mounted (design values): only used to hold boards in front of it.
    T_world_body = true_T_world_body(model, data)
    T_body_cam_design = make_transform(
        look_at_rotation(np.array(scene_cfg.camera_pos), np.array(scene_cfg.camera_target))
        @ np.diag([1.0, -1.0, -1.0]),
        scene_cfg.camera_pos,
    )
    T_world_cam_design = T_world_body @ T_body_cam_design
    recorder = None if record_dir is None else Recorder(record_dir)
    t0 = time.perf_counter()

    # 1. Intrinsics: ChArUco views at random distances, offsets and tilts.
    views = []
    for _ in tqdm(range(config.views), desc="intrinsics views", leave=False, disable=not progress):
        dist = rng.uniform(0.45, 0.8)
        tilt = np.array([rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), rng.uniform(-0.3, 0.3)])
        T = _board_in_front(T_world_cam_design, target, dist, rng.uniform(-0.25, 0.25), rng.uniform(-0.2, 0.2), tilt)
        scene.set_charuco_pose(model, data, T)
        image = camera.render(data)
        views.append(target.detect(image))
        if recorder is not None:
            recorder.add_charuco(image)
    intr = calibrate_intrinsics(views, config.width, config.height)

    # 2. Camera pose from the board at three known jig poses in the body frame.
    jig = [
        (0.5, 0.0, 0.0, (0.35, 0.0, 0.0)),
        (0.6, -0.1, 0.05, (-0.3, 0.35, 0.1)),
        (0.7, 0.1, -0.05, (0.2, -0.4, -0.1)),
    ]
    T_body_boards, ext_views = [], []
    for dist, u, v, tilt in tqdm(jig, desc="extrinsics views", leave=False, disable=not progress):
        T_body_board = invert(T_world_body) @ _board_in_front(T_world_cam_design, target, dist, u, v, np.array(tilt))
        scene.set_charuco_pose(model, data, T_world_body @ T_body_board)
        ext_views.append(target.detect(camera.render(data)))
        T_body_boards.append(T_body_board)
    scene.set_charuco_pose(model, data, None)
    ext = calibrate_camera_pose(ext_views, T_body_boards, intr.camera)

    # 3. Hand board in the hand frame: postures with joint sensors, FK of the design vs observed board.
    markers = MarkerSpec(
        scene_cfg.dictionary,
        scene_cfg.desk_marker_id,
        scene_cfg.desk_marker_size,
        HandBoardSpec(
            scene_cfg.hand_board_ids,
            scene_cfg.hand_marker_size,
            tuple((float(a), float(b)) for a, b in scene_cfg.hand_marker_centers),
        ),
    )
    provisional = Calibration(intr.camera, ext.T_body_camera, markers, np.eye(4))
    tracker = MarkerTracker(provisional, min_board_markers=3)
    kin = ArmKinematics()
    from olfc.geometric import GeometricModel

    geo = GeometricModel().with_zero_offset(arm.zero_posture_lengths())
    hands, boards, true_boards, true_thetas, attempts = [], [], [], [], 0
    bar = tqdm(total=config.postures, desc="hand-board postures", leave=False, disable=not progress)
    while len(hands) < config.postures and attempts < 5 * config.postures:
        attempts += 1
        theta_cmd = np.deg2rad(rng.uniform(_JOINT_BOX_DEG[:, 0], _JOINT_BOX_DEG[:, 1]))
        try:
            state = command_posture(arm, geo, theta_cmd)
        except OlfcError:
            continue
        image = camera.render(data)
        T_body_board_true = invert(T_world_body) @ true_site_pose(model, data)
        true_boards.append(T_body_board_true)  # every commanded posture: the same reference as a recording's
        true_thetas.append(arm.true_theta())
        if recorder is not None:
            recorder.add_pose(image, state, arm.true_theta(), T_body_board_true)
        frame = tracker.observe(image)
        tracker.T_camera_board_prev = None
        if not frame.board.observed or state.theta is None:
            continue
        hands.append(kin.fk(state.theta))
        boards.append(ext.T_body_camera @ frame.board.T_camera_board)
        bar.update(1)
    bar.close()
    hb = calibrate_hand_board(hands, boards)
    cal = Calibration(
        intr.camera,
        ext.T_body_camera,
        markers,
        hb.T_hand_board,
        {"tool": "stamp-calibrate", "seed": config.seed, "body_seed": config.body_seed, "source": "simulation"},
    )
    save_calibration(out_dir / "calibration.json", cal)

    # Ground truth (simulation only): metrics.
    truth = true_intrinsics(model, config.width, config.height)
    if recorder is not None:
        recorder.write(
            arm.zero_posture_lengths(),
            truth,
            true_T_body_camera(model, data),
            scene_cfg.T_hand_board,
            {
                "tool": "stamp-calibrate",
                "seed": config.seed,
                "body_seed": config.body_seed,
                "upper_arm_length_error_mm": true_upper_arm_length_error(model) * 1e3,
            },
        )
    ep, er = transform_errors(ext.T_body_camera, true_T_body_camera(model, data))
    hp, hr = transform_errors(hb.T_hand_board, scene_cfg.T_hand_board)
    dp, dr = transform_errors(hb.T_hand_board, design_T_hand_board([kin.fk(t) for t in true_thetas], true_boards))
    metrics = {
        "intrinsics": {
            "views_used": intr.n_views,
            "reprojection_rms_px": intr.rms_px,
            "fx": intr.camera.fx,
            "fy": intr.camera.fy,
            "cx": intr.camera.cx,
            "cy": intr.camera.cy,
            "fx_rel_error": abs(intr.camera.fx - truth.fx) / truth.fx,
            "fy_rel_error": abs(intr.camera.fy - truth.fy) / truth.fy,
            "cx_error_px": abs(intr.camera.cx - truth.cx),
            "cy_error_px": abs(intr.camera.cy - truth.cy),
        },
        "extrinsics": {
            "views": len(ext.reprojection_px),
            "reprojection_px": list(ext.reprojection_px),
            "spread_mm": ext.spread_position * 1e3,
            "position_error_mm": ep * 1e3,
            "rotation_error_deg": float(np.rad2deg(er)),
        },
        "hand_marker": {
            "postures": hb.n_postures,
            "spread_mm": hb.spread_position * 1e3,
            "spread_deg": float(np.rad2deg(hb.spread_rotation)),
            "position_error_mm": hp * 1e3,
            "rotation_error_deg": float(np.rad2deg(hr)),
            "design_fk_position_error_mm": dp * 1e3,
            "design_fk_rotation_error_deg": float(np.rad2deg(dr)),
        },
        "wall_s": time.perf_counter() - t0,
    }
    metrics = record.write(metrics)
    camera.close()
    return metrics


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="stamp-calibrate", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True, help="output directory (calibration.json, metrics.json)")
    p.add_argument("--seed", type=int, default=0, help="seed of the board views and postures (default 0)")
    p.add_argument("--body-seed", type=int, default=0, help="seed of the simulated body's manufacturing errors")
    p.add_argument("--width", type=int, default=1280, help="render width [px] (default 1280)")
    p.add_argument("--height", type=int, default=960, help="render height [px] (default 960)")
    p.add_argument("--views", type=int, default=15, help="ChArUco views for the intrinsics (default 15, >= 10)")
    p.add_argument("--postures", type=int, default=30, help="arm postures for the hand-board offset (default 30)")
    p.add_argument(
        "--record", type=Path, default=None, help="also write the rendered images, poses.json and truth.json here"
    )
    p.add_argument(
        "--images", type=Path, default=None, help="calibrate from this folder of recorded images (with --poses)"
    )
    p.add_argument("--poses", type=Path, default=None, help="poses file of --images: joint angles per image")
    p.add_argument(
        "--intrinsics", type=Path, default=None, help="with --images: take the camera of this calibration.json"
    )
    p.add_argument(
        "--min-detected",
        type=float,
        default=0.25,
        help="with --images: fewest fraction of pose images that must show the board (default 0.25)",
    )
    p.add_argument("--export-camera-info", type=Path, default=None, help="also write the intrinsics as ROS YAML")
    add_run_options(p, "cache folder shared by the tools (this one trains no network and caches nothing)")
    add_design_option(p)
    add_verbosity_options(p)
    return p


def _check_modes(args: argparse.Namespace) -> None:
    """Option combinations of the two modes (simulated jig, recorded data); `CalibrationError` if they clash."""
    if (args.images is None) != (args.poses is None):
        raise CalibrationError("--images and --poses go together")
    if args.images is not None and args.record is not None:
        raise CalibrationError("--record writes a simulated recording; it cannot be combined with --images")
    if args.images is None and args.intrinsics is not None:
        raise CalibrationError("--intrinsics is for --images (the simulated run calibrates its own)")
    for option, path in (("--record", args.record), ("--export-camera-info", args.export_camera_info)):
        if path is not None:
            prepare_dir(path if option == "--record" else path.parent, option)


def main(argv: list[str] | None = None) -> int:
    """Console entry point: exit 0 done, 1 the calibration failed (reason on stderr and in metrics.json),
    2 bad input (one-line error: before any work, or a corrupt or mismatched recording)."""
    from calibration.camera_info import write_camera_info
    from calibration.files import load_calibration
    from calibration.recording import RecordingError
    from stamp_task.recorded_calibration import RecordedCalibrateConfig, run_recorded_calibration

    args = build_parser().parse_args(join_negative_values(sys.argv[1:] if argv is None else list(argv)))
    apply_verbosity(args)
    try:
        check_stamp_design(args.design)
        _check_modes(args)
        if args.images is None:
            config = CalibrateConfig(args.seed, args.body_seed, args.width, args.height, args.views, args.postures)
        else:
            config = RecordedCalibrateConfig(args.images, args.poses, args.intrinsics, args.min_detected)
        prepare_dir(args.out, "--out")
    except (OlfcError, ValueError, OSError) as exc:
        return _one_line_error(exc)
    try:
        if args.images is None:
            record = {} if args.record is None else {"record_dir": args.record}
            m = run_calibration(config, args.out, progress=not args.no_progress, **record)
        else:
            m = run_recorded_calibration(config, args.out, progress=not args.no_progress)
        if args.export_camera_info is not None:
            write_camera_info(args.export_camera_info, load_calibration(args.out / "calibration.json").camera)
    except RecordingError as exc:
        write_status(args.out, "failed", str(exc))
        return _one_line_error(exc)
    except (OlfcError, ValueError, OSError) as exc:
        log.error("stamp-calibrate: failed: %s", exc)
        try:
            write_status(args.out, "failed", str(exc))
        except OlfcError as write_exc:
            log.error("stamp-calibrate: %s", write_exc)
        return EXIT_FAILED
    write_status(args.out, "done")
    print(_summary(m) + f" -> {args.out / 'calibration.json'}")
    return 0


def _one_line_error(exc: Exception) -> int:
    log.error("stamp-calibrate: error: %s", " ".join(str(exc).split()))
    return EXIT_BAD_INPUT


def _summary(m: dict) -> str:
    """The one-line summary of a run's metrics (errors against ground truth where there is one)."""
    if m.get("method") == "recorded hand-eye":
        h = m["hand_eye"]
        line = f"hand-eye on {h['postures_used']} of {h['pose_images']} images (rms {h['reprojection_rms_px']:.2f} px)"
        t = m.get("truth")
        if t:
            line += (
                f"; camera pose {t['camera_position_error_mm']:.2f} mm / {t['camera_rotation_error_deg']:.3f} deg; "
                f"hand board {t['hand_board_position_error_mm']:.2f} mm / {t['hand_board_rotation_error_deg']:.3f} deg "
                f"({t['hand_board_design_fk_position_error_mm']:.2f} mm / "
                f"{t['hand_board_design_fk_rotation_error_deg']:.3f} deg vs the best design-model offset)"
            )
        return line
    i, e, h = m["intrinsics"], m["extrinsics"], m["hand_marker"]
    return (
        f"intrinsics: fx {i['fx_rel_error'] * 100:.3f} %, fy {i['fy_rel_error'] * 100:.3f} %, "
        f"cx {i['cx_error_px']:.2f} px, cy {i['cy_error_px']:.2f} px (rms {i['reprojection_rms_px']:.3f} px); "
        f"camera pose {e['position_error_mm']:.2f} mm / {e['rotation_error_deg']:.3f} deg; "
        f"hand board {h['position_error_mm']:.2f} mm / {h['rotation_error_deg']:.3f} deg "
        f"({h['design_fk_position_error_mm']:.2f} mm / {h['design_fk_rotation_error_deg']:.3f} deg vs the best "
        "design-model offset)"
    )


if __name__ == "__main__":
    raise SystemExit(main())
