"""Recorded data end to end: `--record` a small simulated calibration and estimation, solve both from the folder
alone, and check accuracy against the recording's ground truth; bad folders exit 2 with a one-line error."""

import json
import shutil

import cv2
import numpy as np
import pytest

import stamp_task.estimate_cli as estimate_cli
import stamp_task.sim_calibration as cal_cli
from calibration.files import Calibration, CameraIntrinsics, load_calibration, save_calibration
from calibration.recording import PoseFrame, poses_to_dict
from olfc.design import get_design

JOINT_NAMES, MUSCLE_NAMES = get_design().joint_names, get_design().muscle_names

SIZE = ["--width", "960", "--height", "720"]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A recording of a small simulated calibration (10 ChArUco views, 12 observed postures, 960x720 px)."""
    root = tmp_path_factory.mktemp("recorded")
    args = ["--out", str(root / "jig"), "--record", str(root / "rec"), "--views", "10", "--postures", "12"]
    assert cal_cli.main([*args, *SIZE, "--no-progress"]) == 0
    return root


def test_recorded_calibration_matches_truth_and_ignores_it(recorded, tmp_path, capsys):
    """From the images and joint angles alone: camera pose within 4 mm / 0.3 deg and the hand-board offset within
    5 mm / 1 deg of ground truth (an inverted or swapped transform is decimetres off), the
    camera_info YAML holds the intrinsics, and deleting truth.json changes nothing in the calibration."""
    rec = recorded / "rec"
    yaml_path = tmp_path / "camera_info.yaml"
    args = ["--images", str(rec), "--poses", str(rec / "poses.json"), "--no-progress"]
    assert cal_cli.main(["--out", str(tmp_path / "a"), *args, "--export-camera-info", str(yaml_path)]) == 0
    assert "hand-eye on" in capsys.readouterr().out
    m = json.loads((tmp_path / "a" / "metrics.json").read_text())
    t = m["truth"]
    assert t["camera_position_error_mm"] <= 4.0 and t["camera_rotation_error_deg"] <= 0.3, t
    assert t["hand_board_design_fk_position_error_mm"] <= 5.0, t
    assert t["hand_board_design_fk_rotation_error_deg"] <= 1.0, t
    assert t["fx_rel_error"] < 0.005 and m["status"] == "done"
    cal = load_calibration(tmp_path / "a" / "calibration.json")
    text = yaml_path.read_text()
    assert "image_width: 960\n" in text and f"data: [{cal.camera.fx!r}, 0.0, {cal.camera.cx!r}," in text

    bare = tmp_path / "bare"
    shutil.copytree(rec, bare)
    (bare / "truth.json").unlink()
    assert cal_cli.main(["--out", str(tmp_path / "b"), "--images", str(bare), "--poses", str(bare / "poses.json")]) == 0
    again = load_calibration(tmp_path / "b" / "calibration.json")
    assert np.array_equal(again.T_body_camera, cal.T_body_camera) and np.array_equal(
        again.T_hand_board, cal.T_hand_board
    )
    assert "truth" not in json.loads((tmp_path / "b" / "metrics.json").read_text())


def test_recorded_estimation_matches_live(recorded, tmp_path):
    """stamp-estimate on its own recorded images and muscle lengths gives the live run's estimates exactly."""
    calibration = recorded / "jig" / "calibration.json"
    live = ["--out", str(tmp_path / "live"), "--record", str(tmp_path / "rec"), "--calibration", str(calibration)]
    assert estimate_cli.estimate_main([*live, "--postures", "6", *SIZE, "--no-progress"]) == 0
    lengths = tmp_path / "rec" / "poses.json"
    assert all(f["theta"] is None and len(f["length"]) == 10 for f in json.loads(lengths.read_text())["frames"])
    args = ["--out", str(tmp_path / "rep"), "--images", str(tmp_path / "rec"), "--lengths", str(lengths)]
    assert estimate_cli.estimate_main([*args, "--no-progress"]) == 0  # the calibration copied into the recording
    a = json.loads((tmp_path / "live" / "metrics.json").read_text())
    b = json.loads((tmp_path / "rep" / "metrics.json").read_text())
    assert b["ground_truth"] and b["commanded"] == a["commanded"]
    for key in ("valid_fraction", "joint_error_deg_median", "joint_error_deg_p95", "init_error_deg_median"):
        assert b[key] == a[key], key
    live_rows = [r for r in a["frames"] if r["commanded"]]
    assert [r["theta_est_deg"] for r in b["frames"]] == [r["theta_est_deg"] for r in live_rows]
    assert b["board_region_fraction"] == a["board_region_fraction"]
    assert "render_ms_median" in a and "render_ms_median" not in b  # recorded images are read, not rendered
    for stage in ("frame", "detect", "estimate", "guess", "ik"):
        assert b[f"{stage}_ms_p95"] >= b[f"{stage}_ms_median"] > 0, stage
    for row in b["frames"]:
        assert row["frame_ms"] == pytest.approx(row["detect_ms"] + row["estimate_ms"])


# ------------------------------------------------------------------------------------------- bad folders
def _folder(root, n=4, blank=True):
    """n gray pose images with joint angles, lengths and zero-posture lengths, and an intrinsics file."""
    root.mkdir(parents=True, exist_ok=True)
    frames = []
    for k in range(n):
        cv2.imwrite(str(root / f"pose_{k:03d}.png"), np.full((120, 160, 3), 200 if blank else 0, np.uint8))
        frames.append(PoseFrame(f"pose_{k:03d}.png", np.zeros(5), np.full(10, 0.3), np.full(10, 20.0)))
    (root / "poses.json").write_text(json.dumps(poses_to_dict(frames, JOINT_NAMES, MUSCLE_NAMES, np.full(10, 0.3))))
    return root


def _intrinsics(path):
    """A calibration file for 160x120 px images with the stamp scene's markers."""
    from stamp_task.recorded_calibration import scene_targets

    camera = CameraIntrinsics(160, 120, 86.0, 86.0, 79.5, 59.5)
    save_calibration(path, Calibration(camera, np.eye(4), scene_targets()[1], np.eye(4)))
    return path


CORRUPTIONS = {
    "missing image": (lambda d: (d / "pose_002.png").unlink(), "is missing"),
    "count mismatch": (lambda d: shutil.copyfile(d / "pose_000.png", d / "pose_009.png"), "does not name"),
    "unreadable image": (lambda d: (d / "pose_001.png").write_bytes(b"\x89PNG broken"), "cannot read image"),
    "bad json": (lambda d: (d / "poses.json").write_text('{"frames": [}'), "not valid JSON"),
    "board not detected": (lambda d: None, "hand board detected"),
}


@pytest.mark.parametrize("kind", list(CORRUPTIONS))
def test_bad_recording_exits_2_with_one_line(tmp_path, capsys, kind):
    """Each kind of corrupt or mismatched folder: exit code 2 and a single stderr line saying what is wrong."""
    corrupt, message = CORRUPTIONS[kind]
    folder = _folder(tmp_path / "rec")
    corrupt(folder)
    intr = _intrinsics(tmp_path / "intr.json")
    args = ["--out", str(tmp_path / "o"), "--images", str(folder), "--poses", str(folder / "poses.json")]
    assert cal_cli.main([*args, "--intrinsics", str(intr), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("stamp-calibrate: error: ") and message in err and err.count("\n") == 1, err
    if kind != "board not detected":
        est = ["--out", str(tmp_path / "e"), "--images", str(folder), "--lengths", str(folder / "poses.json")]
        assert estimate_cli.estimate_main([*est, "--calibration", str(intr), "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("stamp-estimate: error: ") and message in err and err.count("\n") == 1, err


def test_mode_options_checked_before_any_work(tmp_path, capsys, monkeypatch):
    """--images without --poses, --record with --images, and no ChArUco views without --intrinsics exit 2."""
    monkeypatch.setattr(cal_cli, "run_calibration", lambda *a, **k: pytest.fail("ran with bad input"))
    folder = _folder(tmp_path / "rec")
    out = ["--out", str(tmp_path / "o")]
    assert cal_cli.main([*out, "--images", str(folder)]) == 2
    assert "--images and --poses go together" in capsys.readouterr().err
    both = ["--images", str(folder), "--poses", str(folder / "poses.json"), "--record", str(tmp_path / "r")]
    assert cal_cli.main([*out, *both]) == 2
    assert "cannot be combined" in capsys.readouterr().err
    assert cal_cli.main([*out, "--images", str(folder), "--poses", str(folder / "poses.json")]) == 2
    assert "no ChArUco views" in capsys.readouterr().err
    assert estimate_cli.estimate_main([*out, "--images", str(folder), "--lengths", str(folder / "poses.json")]) == 2
    assert "give --calibration" in capsys.readouterr().err
