"""`Observation`: what a tool asked to see of its run (video, Rerun log) and the recorders that do it.

A tool adds the options (`add_observe_options`), turns them into `ObserveOptions` (`observe_options`: raises
`MissingExtraError` before any work when an extra is missing), and hands an `Observation` to its run. The run
calls `attach(arm, label)` for every simulated arm it moves (a fresh arm per controller: one after the other
into the same video), wraps its controllers with `controller(c)` and may tell the steps it knows of
(`sensing`, `theta_ref`). `close()` finishes the files.
"""

from __future__ import annotations

import argparse
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from olfc.errors import ConfigError
from olfc.observing.extras import require_rerun, require_video
from olfc.observing.status import ObservedController, RunStatus, StepRecord

__all__ = ["BodyClock", "Observation", "ObserveOptions", "add_observe_options", "observe_options"]

log = logging.getLogger(__name__)

#: Default video sampling [frames per body second].
DEFAULT_VIDEO_FPS = 30.0


@dataclass(frozen=True)
class ObserveOptions:
    """video: mp4 path (None: no video); video_fps: frames per second of body time; rerun: .rrd path (None: no
    log)."""

    video: Path | None = None
    video_fps: float = DEFAULT_VIDEO_FPS
    rerun: Path | None = None

    def __post_init__(self) -> None:
        if not (np.isfinite(self.video_fps) and 0.01 <= self.video_fps <= 1000.0):
            raise ConfigError(f"--video-fps must be within [0.01, 1000] frames per body second, got {self.video_fps}")
        if self.video is not None and Path(self.video).suffix.lower() != ".mp4":
            raise ConfigError(f"--video must name an .mp4 file, got {str(self.video)!r}")
        if self.rerun is not None and Path(self.rerun).suffix.lower() != ".rrd":
            raise ConfigError(f"--rerun must name an .rrd file, got {str(self.rerun)!r}")

    @property
    def any(self) -> bool:
        return self.video is not None or self.rerun is not None

    def to_dict(self) -> dict:
        """JSON-ready (for metrics.json)."""
        return {
            "video": None if self.video is None else str(self.video),
            "video_fps": self.video_fps,
            "rerun": None if self.rerun is None else str(self.rerun),
        }


def add_observe_options(parser: argparse.ArgumentParser) -> None:
    """`--video FILE.mp4`, `--video-fps N`, `--rerun FILE.rrd`."""
    parser.add_argument(
        "--video",
        type=Path,
        default=None,
        help="film the arm with a free camera into this .mp4 (needs the video extra: pip install 'olfc[video]')",
    )
    parser.add_argument(
        "--video-fps",
        type=float,
        default=DEFAULT_VIDEO_FPS,
        help="video frames per second of body time; played at 30 fps, so below 30 the video is sped up "
        "(default %(default)s)",
    )
    parser.add_argument(
        "--rerun",
        type=Path,
        default=None,
        help="log θ, Δl, tensions (and the stamp task's camera and face) into this .rrd on the body_time "
        "timeline (needs the viz extra: pip install 'olfc[viz]')",
    )


def observe_options(args: argparse.Namespace) -> ObserveOptions:
    """The options of `args`; `MissingExtraError` (a `ConfigError`) when `--video` / `--rerun` lack their extra,
    `ConfigError` for bad values."""
    options = ObserveOptions(
        getattr(args, "video", None), getattr(args, "video_fps", DEFAULT_VIDEO_FPS), getattr(args, "rerun", None)
    )
    if options.video is not None:
        require_video()
    if options.rerun is not None:
        require_rerun()
    return options


class BodyClock:
    """Body time of a run [s]: the control ticks seen, summed over every arm attached (resets of an arm and
    fresh arms do not turn it back)."""

    def __init__(self) -> None:
        self.seconds = 0.0

    def __repr__(self) -> str:
        return f"BodyClock({self.seconds:.2f} s)"


def _tick_seconds(arm) -> float:
    c = arm.config
    return max(1, round(c.control_dt_s / c.timestep_s)) * c.timestep_s


class Observation:
    """The recorders of one run (see the module docstring); `name` names the recording."""

    def __init__(self, options: ObserveOptions, name: str = "run") -> None:
        from olfc.observing.video import PLAYBACK_FPS, VideoWriter

        self.options, self.name = options, name
        self.status, self.clock = RunStatus(), BodyClock()
        self.writer = None if options.video is None else VideoWriter(options.video, PLAYBACK_FPS)
        self.rerun = None
        if options.rerun is not None:
            from olfc.observing.rerun_log import RerunLog

            self.rerun = RerunLog(options.rerun, name, self.clock, options.video_fps)
        self._arm = self._observer = self._video = None
        self._max_episodes: int | None = None
        self._closed: dict | None = None

    def __repr__(self) -> str:
        return f"Observation({self.options!r})"

    # ------------------------------------------------------------------ arms and controllers
    def attach(self, arm, label: str = "", max_episodes: int | None = None) -> None:
        """Observe `arm` (a `SimulatedArm`) from now on, captioned `label`; the previous arm is let go. With
        `max_episodes`, recording stops once the wrapped controller begins episode `max_episodes` + 1."""
        self.detach()
        self.status.label, self.status.phase = label, ""
        self.status.episode, self.status.trial, self.status.theta_ref = 0, None, None
        self.status.error_text = ""
        self._arm, self._max_episodes = arm, max_episodes
        if self.rerun is not None:
            self.rerun.use_body(arm)
        if self.writer is not None:
            from olfc.observing.video import VideoRecorder

            self._video = VideoRecorder(arm, self.writer, self.status, self.clock, self.options.video_fps)
        dt = _tick_seconds(arm)

        def on_tick() -> None:
            self.clock.seconds += dt
            if self._max_episodes is not None and self.status.episode > self._max_episodes:
                return
            if self._video is not None:
                self._video()
            if self.rerun is not None:
                self.rerun.status(self.status.heading)
                self.rerun.tick(arm.true_theta(), arm.true_tension())

        self._observer = on_tick
        arm.tick_observers.append(on_tick)
        if self._video is not None:
            self._video()  # the first frame: the arm as it stands

    def detach(self) -> None:
        """Let the attached arm go (its tick observer removed, its renderer freed)."""
        if self._arm is not None and self._observer in self._arm.tick_observers:
            self._arm.tick_observers.remove(self._observer)
        if self._video is not None:
            self._video.close()
        self._arm = self._observer = self._video = None

    @property
    def recording(self) -> bool:
        """True while steps are recorded (an arm attached, within `max_episodes`)."""
        return self._arm is not None and (self._max_episodes is None or self.status.episode <= self._max_episodes)

    def controller(self, controller) -> ObservedController:
        """`controller` wrapped so that its episodes and steps reach the captions and the log."""
        return ObservedController(controller, self.status, self._step)

    # ------------------------------------------------------------------ what the run tells
    def _step(self, step: StepRecord) -> None:
        if self.rerun is not None and self.recording:
            self.rerun.step(step)

    def phase(self, text: str) -> None:
        """The caption's phase."""
        self.status.phase = text

    def theta_ref(self, theta_ref: np.ndarray) -> None:
        """A commanded posture [rad] (5,) without a controller: the captions' error and the log's θ_ref."""
        self.status.theta_ref = np.array(theta_ref, dtype=float)
        if self.rerun is not None and self.recording:
            self.rerun.theta_ref(self.status.theta_ref)

    def sensing(self, theta_est, face_vision, face_truth, image=None, error_text: str = "") -> None:
        """A sensing step (see `RerunLog.sensing`); `error_text` becomes the caption's error line."""
        self.status.error_text = error_text
        if self.rerun is not None and self.recording:
            self.rerun.sensing(theta_est, face_vision, face_truth, image)

    def summary(self) -> dict:
        """What was asked and what has been written so far (for metrics.json): the options, the video's frames
        and playback rate, the log's entries, the body time observed [s]."""
        out = self.options.to_dict()
        if self.writer is not None:
            out["video_frames"] = self.writer.frames
            out["video_playback_fps"] = self.writer.fps
        if self.rerun is not None:
            out["rerun_entries"] = self.rerun.entries
        out["body_time_s"] = self.clock.seconds
        return out

    def close(self) -> dict:
        """Finish the files (idempotent); returns `summary()`."""
        self.detach()
        if self._closed is not None:
            return self._closed
        out = self.summary()
        if self.writer is not None:
            self.writer.close()
            frames, fps = self.writer.frames, self.writer.fps
            log.info("video: %d frames (%.1f s at %g fps) -> %s", frames, frames / fps, fps, self.writer.path)
        if self.rerun is not None:
            self.rerun.close()
            log.info("rerun: %d entries -> %s", self.rerun.entries, self.rerun.path)
        self._closed = out
        return out
