"""The stamp routine (paper Fig. 10): waypoints → feedback approach to x_ref → descent → touchdown → press → lift.

One module per phase (`approach`, `descent`, `touchdown`, `press`, `lift`), the shared run state and actions
(`context`), the settings nested by phase (`config`), the sensing (`sensing`), the record (`records`) and the state
machine that runs them (`sequencer`).
"""

from stamp_task.routine.approach import WAYPOINTS_DEG
from stamp_task.routine.config import (
    ApproachConfig,
    DescentConfig,
    GuardConfig,
    LiftConfig,
    OuterLoopConfig,
    PressConfig,
    RoutineConfig,
    TouchdownConfig,
    VisionHoldConfig,
)
from stamp_task.routine.records import RoutineObserver, RoutineResult, StepRecord
from stamp_task.routine.sensing import ImageSource, JointSensorSource, Measurement, VisionSource
from stamp_task.routine.sequencer import Phase, StampRoutine

__all__ = [
    "WAYPOINTS_DEG",
    "ApproachConfig",
    "DescentConfig",
    "GuardConfig",
    "ImageSource",
    "JointSensorSource",
    "LiftConfig",
    "Measurement",
    "OuterLoopConfig",
    "Phase",
    "PressConfig",
    "RoutineConfig",
    "RoutineObserver",
    "RoutineResult",
    "StampRoutine",
    "StepRecord",
    "TouchdownConfig",
    "VisionHoldConfig",
    "VisionSource",
]
