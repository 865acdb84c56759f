"""The simulation's side of the stamp routine: its camera and its ground-truth observer (metrics only).

`SimulatedHeadCamera` is the routine's `ImageSource` in simulation: it renders the head camera, optionally with
the hand-board geoms moved to a hidden group (an occluded frame). `SimulationObserver` is the routine's
`RoutineObserver`: it reads the simulator's truth (true face centre and stamp tilt for the step record) and runs the
imprint recorders on the arm's tick hook: stray contacts from the approach until the press, imprint samples after
every press command, lift contacts during the lift (`stamp_task.imprint`). The routine never sees the simulator.
"""

from __future__ import annotations

import mujoco
import numpy as np

from calibration.transforms import invert
from stamp_task.imprint import ImprintRecorder, ImprintResult
from stamp_task.truth import true_T_world_body
from stamp_task.vision import SceneCamera

__all__ = ["SimulatedHeadCamera", "SimulationObserver"]


class SimulatedHeadCamera:
    """Renders `camera` of the simulated scene (`model`, `data`); `capture(occlude=True)` hides the hand board."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, camera: SceneCamera) -> None:
        self.model, self.data, self.camera = model, data, camera
        names = [model.geom(i).name for i in range(model.ngeom)]
        self._board = np.array([i for i, n in enumerate(names) if n.startswith(("hand_marker_", "hand_board_"))], int)
        self._groups = model.geom_group[self._board].copy()

    def capture(self, occlude: bool = False) -> np.ndarray:
        if occlude:
            self.model.geom_group[self._board] = 5
        try:
            return self.camera.render(self.data)
        finally:
            self.model.geom_group[self._board] = self._groups


class SimulationObserver:
    """Ground truth of one routine run on the simulated `arm` (a SimulatedArm or a wrapper forwarding `model`,
    `data` and `tick_observers`), against the true placement point `x_place_true` [m] (body frame)."""

    def __init__(self, arm, x_place_true: np.ndarray) -> None:
        self.arm, self.x_place_true = arm, np.asarray(x_place_true, float)
        self.model, self.data = arm.model, arm.data
        self.T_body_world = invert(true_T_world_body(self.model, self.data))
        self.recorder = ImprintRecorder(self.model, self.data, self.T_body_world)
        self._face_site = self.model.site("stamp_face").id
        self._hand = self.model.body("hand").id

    def phase(self, name: str) -> None:
        if name == "approach":
            self.recorder.watch(self.arm, self.x_place_true, lambda: bool(getattr(self.arm, "active", False)))
        elif name == "press":
            self.recorder.unwatch()  # contacts from here on are the imprint, not stray marks
        elif name == "lift":
            self.recorder.watch_lift(self.arm)
        elif name == "done":
            self.recorder.unwatch()

    def pressed(self) -> None:
        self.recorder.sample()

    def true_face(self) -> tuple[np.ndarray, float]:
        R, t = self.T_body_world[:3, :3], self.T_body_world[:3, 3]
        face = R @ self.data.site_xpos[self._face_site] + t
        axis = R @ self.data.xmat[self._hand].reshape(3, 3)[:, 0]  # the stamp axis is the hand's +x
        return face, float(np.rad2deg(np.arccos(np.clip(axis[2], -1.0, 1.0))))

    def imprint(self) -> ImprintResult:
        return self.recorder.result(self.x_place_true)
