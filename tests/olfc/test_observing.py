"""The observers of a simulated run: the video (body-time sampling, captions, streamed mp4), the Rerun log, the
transparent controller wrapper, and the one-line exit 2 when an extra is missing."""

import json

import numpy as np
import pytest

from olfc.errors import ConfigError
from olfc.observing import MissingExtraError, Observation, ObservedController, ObserveOptions, RunStatus, extras
from olfc.sim import SimArmConfig, SimulatedArm


@pytest.fixture(scope="module")
def fresh_arm() -> SimulatedArm:
    return SimulatedArm(SimArmConfig(body_seed=0), seed=0)


def _ramp(arm: SimulatedArm, seconds: float) -> None:
    """Command a small shortening of every muscle over `seconds` of body time (no settling: exactly
    seconds / control_dt ticks)."""
    arm.command(arm.state().length_ref - 0.002, duration=seconds, settle=False)


class _Constant:
    """A controller that proposes the same Δl every step and counts its resets."""

    name = "constant"

    def __init__(self) -> None:
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def delta_length(self, state, theta_ref):
        return np.full(10, 1e-3)


def test_observed_controller_is_transparent_and_counts_episodes_and_trials(fresh_arm):
    """The wrapper returns the wrapped controller's Δl unchanged, forwards its attributes and resets, and counts
    episodes (resets) and trials (steps) with the last θ_ref in the status."""
    inner, status, steps = _Constant(), RunStatus(), []
    c = ObservedController(inner, status, steps.append)
    c.reset()
    theta_ref = np.deg2rad([10.0, -20.0, 0.0, -40.0, 5.0])
    for _ in range(3):
        assert np.array_equal(c.delta_length(fresh_arm.state(), theta_ref), np.full(10, 1e-3))
    assert (status.episode, status.trial, inner.resets, c.name) == (1, 3, 1, "constant")
    assert np.allclose(status.theta_ref, theta_ref) and len(steps) == 3
    c.reset()
    assert (status.episode, status.trial) == (2, 0)
    assert status.caption(theta_ref)[-1] == "|theta_ref - theta| 0.00 deg"


def test_options_reject_bad_values():
    with pytest.raises(ConfigError, match="--video-fps"):
        ObserveOptions(video_fps=0.0)
    with pytest.raises(ConfigError, match=r"\.mp4"):
        ObserveOptions(video="run.avi")
    with pytest.raises(ConfigError, match=r"\.rrd"):
        ObserveOptions(rerun="run.txt")


@pytest.mark.parametrize("module", ["imageio", "imageio_ffmpeg", "rerun"])
def test_a_missing_extra_is_a_one_line_install_hint(monkeypatch, module):
    """With the module unimportable, `require_*` raises `MissingExtraError` whose message is the install hint."""
    real = extras._import

    def without(name):
        if name == module:
            raise ImportError(f"No module named {name!r}")
        return real(name)

    monkeypatch.setattr(extras, "_import", without)
    rerun = module == "rerun"
    require, hint = (extras.require_rerun, extras.VIZ_HINT) if rerun else (extras.require_video, extras.VIDEO_HINT)
    with pytest.raises(MissingExtraError) as info:
        require()
    assert str(info.value) == hint


def _hide(monkeypatch, module: str) -> None:
    real = extras._import

    def without(name):
        if name == module:
            raise ImportError(name)
        return real(name)

    monkeypatch.setattr(extras, "_import", without)


def test_olfc_experiment_video_without_the_extra_exits_2_before_any_work(tmp_path, capsys, monkeypatch):
    from olfc.experiments import cli

    def never(*args, **kwargs):
        raise AssertionError("the experiment ran although --video cannot be honoured")

    config_cls, _, desc = cli.EXPERIMENTS["hysteresis"]
    monkeypatch.setitem(cli.EXPERIMENTS, "hysteresis", (config_cls, never, desc))
    _hide(monkeypatch, "imageio_ffmpeg")
    out = tmp_path / "out"
    assert cli.main(["hysteresis", "--out", str(out), "--video", str(out / "run.mp4")]) == 2
    err = capsys.readouterr().err
    assert err.strip().splitlines() == [f"olfc-experiment hysteresis: error: {extras.VIDEO_HINT}"]


def test_stamp_task_rerun_without_the_extra_exits_2_before_any_work(tmp_path, capsys, monkeypatch):
    import stamp_task.cli as stamp_cli

    monkeypatch.setattr(stamp_cli, "run_task", lambda *a, **k: pytest.fail("the task ran"))
    _hide(monkeypatch, "rerun")
    assert stamp_cli.task_main(["--out", str(tmp_path), "--rerun", str(tmp_path / "run.rrd")]) == 2
    assert capsys.readouterr().err.strip() == f"stamp-task: error: {extras.VIZ_HINT}"


def test_only_the_experiments_that_move_the_arm_take_the_video_options():
    from olfc.experiments import cli

    assert {"hysteresis", "benchmark"} <= set(cli.OBSERVABLE) and "bench" not in cli.OBSERVABLE
    args = cli.build_parser().parse_args(["hysteresis", "--video", "v.mp4", "--video-fps", "10"])
    assert (str(args.video), args.video_fps, args.rerun) == ("v.mp4", 10.0, None)
    with pytest.raises(SystemExit):
        cli.build_parser().parse_args(["bench", "--video", "v.mp4"])


@pytest.mark.parametrize("fps", [30.0, 10.0])
def test_video_samples_body_time_and_streams_a_readable_mp4(tmp_path, fresh_arm, fps):
    """A 0.3 s ramp (30 control ticks of 10 ms) filmed at `fps` frames per body second: one frame as the arm stands
    and one per 1/fps s after, written at 30 fps playback; imageio reads back the same count at 640x480."""
    pytest.importorskip("imageio_ffmpeg")
    import imageio.v2 as iio

    obs = Observation(ObserveOptions(video=tmp_path / "run.mp4", video_fps=fps))
    obs.attach(fresh_arm, "test")
    _ramp(fresh_arm, 0.3)
    summary = obs.close()
    expected = 1 + round(0.3 * fps)
    assert summary["video_frames"] == expected
    assert summary["body_time_s"] == pytest.approx(0.3)
    assert fresh_arm.tick_observers == []  # let go at close
    reader = iio.get_reader(str(tmp_path / "run.mp4"))
    assert reader.count_frames() == expected
    assert reader.get_meta_data()["size"] == (640, 480) and reader.get_meta_data()["fps"] == 30.0
    frame = reader.get_data(expected - 1)
    assert frame.std() > 5  # an image, not a blank frame


def test_recording_stops_after_max_episodes(tmp_path, fresh_arm):
    """With max_episodes=1 the recorder writes nothing once the wrapped controller begins episode 2."""
    pytest.importorskip("imageio_ffmpeg")
    obs = Observation(ObserveOptions(video=tmp_path / "run.mp4", video_fps=100.0))
    obs.attach(fresh_arm, "first only", max_episodes=1)
    c = obs.controller(_Constant())
    c.reset()
    _ramp(fresh_arm, 0.1)
    first = obs.writer.frames
    c.reset()
    _ramp(fresh_arm, 0.1)
    assert first == 11 and obs.writer.frames == first and not obs.recording
    obs.close()


def test_rerun_log_is_a_loadable_rrd(tmp_path, fresh_arm):
    """A tiny run logged to .rrd: the file is written and `rerun rrd verify` (the SDK's own check) accepts it."""
    pytest.importorskip("rerun")
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    obs = Observation(ObserveOptions(rerun=tmp_path / "run.rrd", video_fps=50.0))
    obs.attach(fresh_arm, "rerun test")
    c = obs.controller(_Constant())
    c.reset()
    c.delta_length(fresh_arm.state(), np.zeros(5))
    obs.sensing(np.zeros(5), np.array([0.3, 0.0, -0.2]), np.array([0.301, 0.0, -0.2]), np.zeros((48, 64, 3), np.uint8))
    _ramp(fresh_arm, 0.1)
    summary = obs.close()
    # per tick: theta/cur and tension every 20 ms (6 samples); the step: theta/ref, theta/in, delta_l; the sensing
    # step: theta/est, two face points, the error, the image; the status text once
    assert summary["rerun_entries"] == 2 * 6 + 3 + 5 + 1
    path = tmp_path / "run.rrd"
    assert path.stat().st_size > 0
    exe = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    if not Path(exe).exists():
        pytest.skip("the rerun command is not installed")
    done = subprocess.run([exe, "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def test_summary_is_json_ready(tmp_path):
    obs = Observation(ObserveOptions())
    assert json.loads(json.dumps(obs.close())) == {"video": None, "video_fps": 30.0, "rerun": None, "body_time_s": 0.0}


def test_hysteresis_cli_films_the_sweeps(tmp_path, capsys):
    """`olfc-experiment hysteresis --video`: the mp4 holds one frame per 1/fps s of the sweeps' body time (plus the
    first), and metrics.json says so."""
    pytest.importorskip("imageio_ffmpeg")
    import imageio.v2 as iio

    from olfc.experiments.cli import main

    out = tmp_path / "out"
    argv = ["hysteresis", "--out", str(out), "--no-progress", "--cycles", "2", "--half-period-s", "0.2"]
    argv += ["--design-error-postures", "5", "--video", str(out / "run.mp4"), "--video-fps", "20"]
    assert main(argv) == 0
    observed = json.loads((out / "metrics.json").read_text())["observed"]
    body_s = 2 * 2 * 2 * 0.2  # two joints, two cycles, out and back
    assert observed["body_time_s"] == pytest.approx(body_s)
    assert observed["video_frames"] == 1 + round(body_s * 20)
    assert iio.get_reader(str(out / "run.mp4")).count_frames() == observed["video_frames"]
    assert "video:" in capsys.readouterr().err
