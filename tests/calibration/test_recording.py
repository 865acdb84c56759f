"""The poses file of a recording: round trip, units, and one clear RecordingError per kind of bad folder."""

import json

import cv2
import numpy as np
import pytest

from calibration.recording import PoseFrame, RecordingError, load_recording, poses_to_dict, read_image
from olfc.design import get_design

JOINT_NAMES, MUSCLE_NAMES = get_design().joint_names, get_design().muscle_names


def _folder(tmp_path, n=3):
    """n gray pose images and a poses file with θ, lengths and tensions."""
    frames = []
    for k in range(n):
        cv2.imwrite(str(tmp_path / f"pose_{k:03d}.png"), np.full((48, 64, 3), 128, np.uint8))
        frames.append(PoseFrame(f"pose_{k:03d}.png", np.full(5, 0.1 * k), np.full(10, 0.3), np.full(10, 20.0)))
    poses = tmp_path / "poses.json"
    poses.write_text(json.dumps(poses_to_dict(frames, JOINT_NAMES, MUSCLE_NAMES, np.full(10, 0.3))))
    return poses


def test_round_trip_and_degrees(tmp_path):
    """What poses_to_dict writes loads back exactly; angle_unit deg is converted to rad, length_unit mm to m."""
    poses = _folder(tmp_path)
    rec = load_recording(tmp_path, poses, require=("theta", "length"))
    assert [f.image for f in rec.frames] == ["pose_000.png", "pose_001.png", "pose_002.png"]
    assert np.array_equal(rec.frames[2].theta, np.full(5, 0.2)) and np.array_equal(rec.zero_posture_lengths, [0.3] * 10)
    data = json.loads(poses.read_text())
    data.update(angle_unit="deg", length_unit="mm")
    poses.write_text(json.dumps(data))
    rec = load_recording(tmp_path, poses)
    assert np.allclose(rec.frames[2].theta, np.deg2rad(0.2)) and np.allclose(rec.frames[0].length, 3e-4)


@pytest.mark.parametrize(
    ("corrupt", "message"),
    [
        (lambda d, p: (d / "pose_001.png").unlink(), "image 'pose_001.png' is missing"),
        (lambda d, p: p.write_text("{not json"), "is not valid JSON"),
        (lambda d, p: cv2.imwrite(str(d / "pose_009.png"), np.zeros((4, 4, 3), np.uint8)), "does not name"),
        (lambda d, p: _edit(p, lambda j: j["frames"][0].update(theta=[1, 2])), r"theta must be a list of 5"),
        (lambda d, p: _edit(p, lambda j: j["frames"][1].pop("theta")), "has no 'theta'"),
        (lambda d, p: _edit(p, lambda j: j.update(angle_unit="grad")), "angle_unit must be one of"),
        (lambda d, p: _edit(p, lambda j: j.update(format="other")), "expected format"),
        (lambda d, p: _edit(p, lambda j: j["frames"].append(dict(j["frames"][0]))), "listed twice"),
        (lambda d, p: _edit(p, lambda j: j["frames"][0].update(image="../x.png")), "must be a file name"),
        (lambda d, p: _edit(p, lambda j: j["frames"][0].update(length=[float("nan")] * 10)), "NaN or inf"),
    ],
)
def test_bad_folders_are_one_line_errors(tmp_path, corrupt, message):
    """Each corruption is a RecordingError whose single-line message names the problem."""
    poses = _folder(tmp_path)
    corrupt(tmp_path, poses)
    with pytest.raises(RecordingError, match=message) as info:
        load_recording(tmp_path, poses, require=("theta",))
    assert "\n" not in str(info.value)


def test_unreadable_image(tmp_path):
    """A file that is not an image is a RecordingError naming it."""
    bad = tmp_path / "pose_000.png"
    bad.write_bytes(b"not a png")
    with pytest.raises(RecordingError, match="cannot read image"):
        read_image(bad)


def _edit(path, change):
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))
