"""`RerunLog`: a run's time series and images in a Rerun recording (.rrd) on the "body_time" timeline.

Entity paths, each a plot of one series per joint or muscle (named as the observed body's): per tick, sampled every
1/`samples_per_body_s` s of body time: `theta/cur` [deg] (simulator truth) and `tension` [N]; per controller
step: `theta/ref` and `theta/in` [deg] (the θ the controller was handed: sensors or θ_est), `delta_l` [mm]; per
sensing step of the stamp task: `theta/est` [deg],
`face/vision` and `face/truth` (points [m], body frame), `face/vision_error_mm`, `camera/head` (the head-camera
frame with its detections, JPEG); `status` (text: label and phase when they change).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from olfc.design import get_design
from olfc.observing.extras import require_rerun
from olfc.observing.status import StepRecord

__all__ = ["APPLICATION_ID", "RerunLog"]

#: The Rerun application id of every recording.
APPLICATION_ID = "olfc"
#: Timeline of every entry [s of body time].
TIMELINE = "body_time"


class RerunLog:
    """A Rerun recording streamed to `path` (written as it goes: memory stays bounded)."""

    def __init__(self, path: Path | str, recording_name: str, clock, samples_per_body_s: float = 30.0) -> None:
        self.rr = require_rerun()
        self.path, self.clock = Path(path), clock
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.rec = self.rr.RecordingStream(APPLICATION_ID, send_properties=False)
        self.rec.save(str(self.path))
        self.rec.send_recording_name(recording_name)
        self.period_s = 1.0 / samples_per_body_s
        self._next_s = clock.seconds
        self._status = ""
        self._named: set[str] = set()
        self.entries = 0
        default = get_design()  # until `use_body`: the default design's names
        self.joint_names, self.muscle_names = default.joint_names, default.muscle_names

    def use_body(self, body) -> None:
        """Name the series after `body`'s joints and muscles (`MusculoskeletalBody.joint_names` / `muscle_names`)."""
        self.joint_names, self.muscle_names = tuple(body.joint_names), tuple(body.muscle_names)

    def __repr__(self) -> str:
        return f"RerunLog({str(self.path)!r}, entries={self.entries})"

    def _time(self) -> None:
        self.rec.set_time(TIMELINE, duration=float(self.clock.seconds))

    def _scalars(self, path: str, names, values, scale: float = 1.0) -> None:
        """One entry of len(names) series at `path` (the series named once, statically)."""
        if path not in self._named:
            self.rec.log(path, self.rr.SeriesLines(names=list(names)), static=True)
            self._named.add(path)
        self.rec.log(path, self.rr.Scalars(np.asarray(values, dtype=float) * scale))
        self.entries += 1

    def tick(self, theta_true: np.ndarray, tension: np.ndarray) -> None:
        """After a control tick: θ_cur [rad] and tensions [N], on the sampling grid of body time."""
        if self.clock.seconds + 1e-9 < self._next_s:
            return
        self._next_s = max(self._next_s + self.period_s, self.clock.seconds)
        self._time()
        self._scalars("theta/cur", self.joint_names, np.rad2deg(theta_true))
        self._scalars("tension", self.muscle_names, tension)

    def status(self, text: str) -> None:
        """The label and phase, logged when they change."""
        if text and text != self._status:
            self._status = text
            self._time()
            self.rec.log("status", self.rr.TextLog(text))
            self.entries += 1

    def step(self, step: StepRecord) -> None:
        """A controller step: θ_ref, the θ it was handed [deg] and its Δl [mm]."""
        self._time()
        self._scalars("theta/ref", self.joint_names, np.rad2deg(step.theta_ref))
        if step.theta_in is not None:
            self._scalars("theta/in", self.joint_names, np.rad2deg(step.theta_in))
        self._scalars("delta_l", self.muscle_names, step.delta_length, 1e3)

    def theta_ref(self, theta_ref: np.ndarray) -> None:
        """A commanded posture without a controller (e.g. a sweep's θ_ref) [rad]."""
        self._time()
        self._scalars("theta/ref", self.joint_names, np.rad2deg(theta_ref))

    def sensing(
        self,
        theta_est: np.ndarray | None,
        face_vision: np.ndarray | None,
        face_truth: np.ndarray | None,
        image: np.ndarray | None = None,
    ) -> None:
        """A sensing step of the stamp task: θ_est [rad], the face centre from vision and from the simulator [m]
        (body frame; None when unknown), the annotated head-camera image (RGB uint8)."""
        self._time()
        if theta_est is not None:
            self._scalars("theta/est", self.joint_names, np.rad2deg(theta_est))
        for name, x in (("vision", face_vision), ("truth", face_truth)):
            if x is not None and np.all(np.isfinite(x)):
                self.rec.log(f"face/{name}", self.rr.Points3D([np.asarray(x, dtype=float)], radii=0.004))
                self.entries += 1
        if face_vision is not None and face_truth is not None and np.all(np.isfinite(face_truth)):
            err = float(np.linalg.norm(np.asarray(face_vision) - np.asarray(face_truth)) * 1e3)
            self.rec.log("face/vision_error_mm", self.rr.Scalars(err))
            self.entries += 1
        if image is not None:
            self.rec.log("camera/head", self.rr.Image(image).compress(jpeg_quality=80))
            self.entries += 1

    def close(self) -> None:
        """Flush and finish the file."""
        self.rec.flush()
        self.rec.disconnect()
