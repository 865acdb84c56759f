"""The stamp task's observers: each sensing step reaches the captions (face − x_place from the simulator) and the
Rerun log (θ_est, face from vision and truth, the annotated frame)."""

import numpy as np
import pytest

from olfc.observing import Observation, ObserveOptions
from stamp_task.observing import TaskObservation


class _Truth:
    def true_face(self):
        return np.array([0.303, -0.004, -0.29]), 2.0


class _Tracker:
    def __init__(self):
        self.drawn = 0

    def draw(self, image, frame):
        self.drawn += 1
        return image


class _Measurement:
    theta = np.zeros(5)
    x_face = np.array([0.30, 0.0, -0.29])
    image = np.zeros((960, 1280, 3), np.uint8)
    frame = object()


def test_a_sensing_step_captions_the_face_error_and_logs_the_frame(tmp_path):
    pytest.importorskip("rerun")
    from olfc.sim import SimulatedArm

    obs = Observation(ObserveOptions(rerun=tmp_path / "run.rrd"))
    obs.attach(SimulatedArm(), "stamp task")
    tracker = _Tracker()
    watch = TaskObservation(obs, tracker, np.array([0.30, 0.0, -0.30]))
    watch.run("before learning", _Truth())
    watch.progress("approach")
    watch.frame("approach", 0, _Measurement())
    assert obs.status.heading == "before learning | approach"
    assert obs.status.error_text == "face - x_place: xy 5.0 mm, z 10.0 mm"
    # theta/est, face/vision, face/truth, face/vision_error_mm, camera/head
    assert tracker.drawn == 1 and obs.rerun.entries == 5
    obs.close()
    assert (tmp_path / "run.rrd").stat().st_size > 0


def test_the_viewer_is_synced_after_every_control_tick(monkeypatch):
    """`open_viewer` registers a tick observer: a 0.1 s command (10 ticks) syncs the viewer 10 times."""
    import mujoco.viewer

    from olfc.sim import SimulatedArm
    from stamp_task.observing import open_viewer

    class Handle:
        syncs = 0

        def is_running(self):
            return True

        def sync(self):
            Handle.syncs += 1

    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(mujoco.viewer, "launch_passive", lambda model, data: Handle())
    arm = SimulatedArm()
    assert isinstance(open_viewer(arm), Handle)
    arm.command(arm.state().length_ref, duration=0.1, settle=False)
    assert Handle.syncs == 10


def test_without_a_display_the_viewer_is_skipped_with_a_message(monkeypatch, capsys):
    from olfc.log import configure_logging
    from olfc.sim import SimulatedArm
    from stamp_task.observing import open_viewer

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    configure_logging(0)
    arm = SimulatedArm()
    assert open_viewer(arm) is None and arm.tick_observers == []
    assert "--viewer needs a display" in capsys.readouterr().err
