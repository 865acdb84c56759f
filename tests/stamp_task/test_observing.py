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
