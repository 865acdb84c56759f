"""Watching a simulated run from outside: a video of a free camera, a Rerun log to scrub through, the live viewer.

Everything here is simulation side: recorders attach to `SimulatedArm.tick_observers` and read the simulator
after every control tick; controllers only ever see `ObservedController`, a transparent wrapper that tells the
run's `RunStatus` which episode, trial and θ_ref the run is at. The video needs the `video` extra (imageio with
imageio-ffmpeg), the Rerun log the `viz` extra (rerun-sdk); `olfc.observing.extras` says how to install them.
See docs/observing_runs.md.
"""

from olfc.observing.extras import MissingExtraError, require_rerun, require_video
from olfc.observing.framing import frame_arm
from olfc.observing.session import Observation, ObserveOptions, add_observe_options, observe_options
from olfc.observing.status import ObservedController, RunStatus

__all__ = [
    "MissingExtraError",
    "Observation",
    "ObserveOptions",
    "ObservedController",
    "RunStatus",
    "add_observe_options",
    "frame_arm",
    "observe_options",
    "require_rerun",
    "require_video",
]
