"""The imprint, measured in simulation from the stamp face's contacts with the paper (ground truth, metrics only).

The stamp face is a grid of small spheres (`stamp_face_*` geoms); a sphere "touched" the paper when it had
a contact with the `paper` geom with a positive normal force in any sample. Samples are taken at rest
after each press command. Positions are in the body (torso) frame [m], forces in N.

Stray marks: a real stamp inks the paper wherever its face touches it, not only in the press. With
`watch()` the recorder also checks every simulation tick before the press (a tick observer of the simulated
arm) and keeps the face–paper contacts it finds there: `StrayMarks` (contact time, farthest point from
x_place, peak force, and how much of it happened during a dithered command).

The lift: with `watch_lift()` the recorder also keeps the face–paper contacts on the way up; a face dragged over the
paper there smears the print, so they count in the smear (`lift_contact_s`, `lift_drag`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from olfc.errors import OlfcError

__all__ = [
    "GOAL_CENTER_M",
    "GOAL_MAX_SMEAR_M",
    "GOAL_MIN_COVERAGE",
    "GOAL_MIN_PEAK_FORCE_N",
    "STRAY_RADIUS_M",
    "ImprintRecorder",
    "ImprintResult",
    "ImprintSample",
    "StrayMarks",
]

#: The stamp task's goal: imprint centre within 2 mm of x_place with a firm press. "Firm" is read here as at
#: least half of the face touching (an edge print of a tilted stamp is not an imprint) with a peak of ≥ 10 N,
#: and the print as placed only if the face slid at most 2 mm on the paper during the press (smear).
GOAL_CENTER_M = 0.002
GOAL_MIN_COVERAGE = 0.5
GOAL_MIN_PEAK_FORCE_N = 10.0
GOAL_MAX_SMEAR_M = 0.002
#: [m] a face–paper contact before the press with the face centre farther than this (horizontally) from x_place
#: is a stray mark: a print where none should be (a touchdown within it lands on the print's own place)
STRAY_RADIUS_M = 0.003
#: [m] lift contacts of one sphere closer than this to the last one kept are not stored (a face held on the paper
#: for a minute would otherwise store every tick: the smear's pairwise distances then took minutes)
LIFT_POINT_STEP = 1e-5


@dataclass(frozen=True)
class ImprintSample:
    """One contact snapshot: total normal force [N], per-sphere normal force [N] (n_spheres,), sphere
    contact positions [m] (n_spheres, 3) in the body frame (NaN where no contact)."""

    total_force: float
    sphere_force: np.ndarray
    sphere_position: np.ndarray


@dataclass(frozen=True)
class StrayMarks:
    """Face–paper contacts before the press (ground truth): contact time [s] in all and during dithered commands,
    farthest contact point from x_place (horizontal) [m] (None without contact) and its xy [m] (body frame),
    peak total normal force [N]; `far_contact_s` [s]: the contact time with the face centre farther than
    `STRAY_RADIUS_M` (horizontally) from x_place, `far_max_distance` [m] the farthest such face centre (None: none)."""

    contact_s: float
    dither_contact_s: float
    max_distance: float | None
    peak_force: float
    farthest_xy: np.ndarray | None = None
    far_contact_s: float = 0.0
    far_max_distance: float | None = None

    def to_metrics(self) -> dict:
        return {
            "stray_contact_s": self.far_contact_s,
            "stray_radius_mm": STRAY_RADIUS_M * 1e3,
            "stray_face_max_distance_mm": None if self.far_max_distance is None else self.far_max_distance * 1e3,
            "contact_s": self.contact_s,
            "dither_contact_s": self.dither_contact_s,
            "max_distance_mm": None if self.max_distance is None else self.max_distance * 1e3,
            "farthest_xy_mm": None if self.farthest_xy is None else (self.farthest_xy * 1e3).tolist(),
            "peak_force_N": self.peak_force,
        }


@dataclass(frozen=True)
class ImprintResult:
    """Imprint summary. Centre: mean xy of the touched spheres' contact points [m] (3,) (z: paper);
    `center_error` [m] horizontal distance from x_place; forces [N] over samples with contact; coverage:
    touched spheres / all face spheres; `touched` mask (n_spheres,); `face_xy` [m] contact xy per sphere;
    `stray`: the contacts before the press (None if they were not watched); `smear` [m]: the largest distance
    between two contact points of one sphere over the samples and the lift (how far the face slid on the paper, or
    printed twice, during the press and on its way up; None without contact); `lift_contact_s` [s] of contact during
    the lift and `lift_drag` [m], the farthest a sphere's lift contact lay from its press print (None: no lift
    contact or the lift was not watched)."""

    center: np.ndarray | None
    center_error: float | None
    force_weighted_center_error: float | None
    peak_force: float
    mean_force: float
    coverage: float
    touched: np.ndarray
    max_sphere_force: np.ndarray
    face_xy: np.ndarray
    samples: int
    samples_in_contact: int
    stray: StrayMarks | None = None
    smear: float | None = None
    lift_contact_s: float = 0.0
    lift_drag: float | None = None

    @property
    def goal_met(self) -> bool:
        """Centre within `GOAL_CENTER_M`, coverage ≥ `GOAL_MIN_COVERAGE`, peak force ≥ `GOAL_MIN_PEAK_FORCE_N` and
        a smear of at most `GOAL_MAX_SMEAR_M` (a print smeared over the paper is not placed, whatever its mean)."""
        return (
            self.center_error is not None
            and self.center_error <= GOAL_CENTER_M
            and self.coverage >= GOAL_MIN_COVERAGE
            and self.peak_force >= GOAL_MIN_PEAK_FORCE_N
            and self.smear is not None
            and self.smear <= GOAL_MAX_SMEAR_M
        )

    def to_metrics(self) -> dict:
        """JSON-ready dict in mm / N."""

        def mm(v):
            return None if v is None else float(v) * 1e3

        return {
            "center_mm": None if self.center is None else (self.center * 1e3).tolist(),
            "center_error_mm": mm(self.center_error),
            "force_weighted_center_error_mm": mm(self.force_weighted_center_error),
            "peak_force_N": self.peak_force,
            "mean_force_N": self.mean_force,
            "coverage": self.coverage,
            "touched_spheres": int(self.touched.sum()),
            "face_spheres": int(self.touched.size),
            "samples": self.samples,
            "samples_in_contact": self.samples_in_contact,
            "smear_mm": mm(self.smear),
            "lift_contact_s": self.lift_contact_s,
            "lift_drag_mm": mm(self.lift_drag),
            "stray_marks": None if self.stray is None else self.stray.to_metrics(),
            "goal_met": self.goal_met,
            "goal": {
                "center_error_mm": GOAL_CENTER_M * 1e3,
                "min_coverage": GOAL_MIN_COVERAGE,
                "min_peak_force_N": GOAL_MIN_PEAK_FORCE_N,
                "max_smear_mm": GOAL_MAX_SMEAR_M * 1e3,
            },
        }


@dataclass
class ImprintRecorder:
    """Collects contact samples of the stamp-face spheres with the paper.

    Args:
        model, data: the MuJoCo model/data of the simulated arm with the stamp scene.
        T_body_world: (4, 4) world → body transform (the torso frame).
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    T_body_world: np.ndarray
    samples: list[ImprintSample] = field(default_factory=list)

    def __post_init__(self) -> None:
        names = [self.model.geom(i).name for i in range(self.model.ngeom)]
        self.sphere_ids = np.array([i for i, n in enumerate(names) if n.startswith("stamp_face_")])
        if self.sphere_ids.size == 0:
            raise OlfcError("the model has no stamp_face_* geoms: is the stamp scene built in?")
        self.paper_id = self.model.geom("paper").id
        self._index = {int(g): k for k, g in enumerate(self.sphere_ids)}
        self._paper_top = np.inf  # world z [m] of the paper's top, set by `watch()` (needs forwarded positions)
        self._face_site = self.model.site("stamp_face").id
        self._watching: tuple | None = None  # (arm, is_dithering callable) while watching
        self._last_time = 0.0
        self._stray_s = self._stray_dither_s = 0.0
        self._stray_max_xy: np.ndarray | None = None
        self._stray_max_dist = -1.0
        self._stray_peak = 0.0
        self._far_s = 0.0
        self._far_max: float | None = None
        self.x_place: np.ndarray | None = None
        self._lift: object | None = None  # the arm while the lift is watched
        self._lift_s = 0.0
        #: (sphere index, contact xy [m]) of the lift contacts kept (see `LIFT_POINT_STEP`)
        self.lift_points: list[tuple[int, np.ndarray]] = []
        self._lift_last: dict[int, np.ndarray] = {}  # last kept lift contact point [m] per sphere

    # ------------------------------------------------------------------ stray marks (before the press)
    def watch(self, arm, x_place: np.ndarray, dithering=lambda: False) -> None:
        """Check every tick of `arm` (a SimulatedArm, or a wrapper forwarding `tick_observers`) for face–paper
        contact until `unwatch()`; distances from the true `x_place` [m]; `dithering()` says whether a dithered
        command is running."""
        if self._watching is None and hasattr(arm, "tick_observers"):
            self.x_place = np.asarray(x_place, float)
            self._watching = (arm, dithering)
            self._last_time = float(self.data.time)
            self._paper_top = float(self.data.geom_xpos[self.paper_id][2] + self.model.geom_size[self.paper_id][2])
            arm.tick_observers.append(self._observe_tick)

    def unwatch(self) -> None:
        """Stop watching (stray marks and the lift)."""
        if self._watching is not None:
            arm = self._watching[0]
            if self._observe_tick in arm.tick_observers:
                arm.tick_observers.remove(self._observe_tick)
            self._watching = None
        if self._lift is not None:
            if self._observe_lift_tick in self._lift.tick_observers:
                self._lift.tick_observers.remove(self._observe_lift_tick)
            self._lift = None

    def watch_lift(self, arm) -> None:
        """Check every tick of `arm` for face–paper contact during the lift, until `unwatch()`: a face that drags over
        the paper on its way up smears the print, so those contact points count in `smear` (and `lift_contact_s`)."""
        if self._lift is None and hasattr(arm, "tick_observers"):
            self._lift = arm
            self._last_time = float(self.data.time)
            if not np.isfinite(self._paper_top):
                self._paper_top = float(self.data.geom_xpos[self.paper_id][2] + self.model.geom_size[self.paper_id][2])
            arm.tick_observers.append(self._observe_lift_tick)

    def _observe_lift_tick(self) -> None:
        now = float(self.data.time)
        dt, self._last_time = now - self._last_time, now
        if self.data.site_xpos[self._face_site][2] - self._paper_top > 0.04:
            return
        contacts = list(self._face_contacts())
        if contacts:
            self._lift_s += dt
            for k, _, p in contacts:  # a point is kept once it moved LIFT_POINT_STEP from the last one kept
                last = self._lift_last.get(k)
                if last is None or float(np.hypot(*(p[:2] - last))) > LIFT_POINT_STEP:
                    self._lift_last[k] = p[:2].copy()
                    self.lift_points.append((k, self._lift_last[k]))

    def _observe_tick(self) -> None:
        now = float(self.data.time)
        dt, self._last_time = now - self._last_time, now
        if self.data.site_xpos[self._face_site][2] - self._paper_top > 0.04:  # face far above: no contact possible
            return
        force = self._contact_force_and_points()
        if force is None:
            return
        total, points = force
        self._stray_s += dt
        if self._watching is not None and self._watching[1]():
            self._stray_dither_s += dt
        self._stray_peak = max(self._stray_peak, float(total))
        face = self.T_body_world[:3, :3] @ self.data.site_xpos[self._face_site] + self.T_body_world[:3, 3]
        d_face = float(np.linalg.norm(face[:2] - self.x_place[:2]))
        if d_face > STRAY_RADIUS_M:
            self._far_s += dt
            self._far_max = d_face if self._far_max is None else max(self._far_max, d_face)
        d = np.linalg.norm(points[:, :2] - self.x_place[:2], axis=1)
        k = int(np.argmax(d))
        if d[k] > self._stray_max_dist:
            self._stray_max_dist, self._stray_max_xy = float(d[k]), points[k, :2].copy()

    def _face_contacts(self):
        """Yields (sphere index, normal force [N], contact point [m] (3,) body frame) for every face–paper contact
        with a positive normal force."""
        f6 = np.zeros(6)
        R, t = self.T_body_world[:3, :3], self.T_body_world[:3, 3]
        for c in range(self.data.ncon):
            con = self.data.contact[c]
            g1, g2 = int(con.geom1), int(con.geom2)
            if self.paper_id not in (g1, g2):
                continue
            k = self._index.get(g2 if g1 == self.paper_id else g1)
            if k is None:
                continue
            mujoco.mj_contactForce(self.model, self.data, c, f6)
            if f6[0] > 0:
                yield k, float(f6[0]), R @ con.pos + t

    def _contact_force_and_points(self) -> tuple[float, np.ndarray] | None:
        """(total normal force [N], contact points (k, 3) body frame [m]) of the face on the paper, or None."""
        contacts = list(self._face_contacts())
        if not contacts:
            return None
        return sum(f for _, f, _ in contacts), np.array([p for _, _, p in contacts])

    def contact_force(self) -> float:
        """Total normal force [N] of the face on the paper now (0 without contact)."""
        c = self._contact_force_and_points()
        return 0.0 if c is None else float(c[0])

    def stray_marks(self) -> StrayMarks:
        """The face–paper contacts seen while watching."""
        return StrayMarks(
            self._stray_s,
            self._stray_dither_s,
            None if self._stray_max_xy is None else self._stray_max_dist,
            self._stray_peak,
            None if self._stray_max_xy is None else self._stray_max_xy.copy(),
            self._far_s,
            self._far_max,
        )

    def sample(self) -> ImprintSample:
        """Record the current contacts (call with the body at rest)."""
        n = self.sphere_ids.size
        force = np.zeros(n)
        pos = np.full((n, 3), np.nan)
        for k, f, p in self._face_contacts():
            force[k] += f
            pos[k] = p
        s = ImprintSample(float(force.sum()), force, pos)
        self.samples.append(s)
        return s

    def result(self, x_place: np.ndarray) -> ImprintResult:
        """Summary against the true placement point `x_place` [m] (3,), body frame."""
        n = self.sphere_ids.size
        stray = None if self.x_place is None else self.stray_marks()
        if not self.samples:
            empty_xy = np.full((n, 2), np.nan)
            return ImprintResult(None, None, None, 0.0, 0.0, 0.0, np.zeros(n, bool), np.zeros(n), empty_xy, 0, 0, stray)
        F = np.array([s.sphere_force for s in self.samples])
        P = np.array([s.sphere_position for s in self.samples])
        touched = (F > 0).any(axis=0)
        totals = F.sum(axis=1)
        in_contact = totals > 0
        xy = np.full((n, 2), np.nan)
        smear = 0.0 if touched.any() else None
        lift: dict[int, list[np.ndarray]] = {}
        for k, p in self.lift_points:
            lift.setdefault(k, []).append(p)
        lift_drag = 0.0 if self.lift_points else None
        for k in np.flatnonzero(touched):  # mean contact point of each touched sphere over its contact samples
            pts = P[F[:, k] > 0, k, :2]
            xy[k] = pts.mean(axis=0)
            if k in lift:  # a face dragged on the way up smears the print too
                lp = np.array(lift[k])
                lift_drag = max(lift_drag, float(np.linalg.norm(lp - xy[k], axis=1).max()))
                pts = np.vstack([pts, lp])
            smear = max(smear, float(np.linalg.norm(pts[:, None] - pts[None], axis=2).max()))
        if touched.any():
            c_xy = xy[touched].mean(axis=0)
            center = np.array([c_xy[0], c_xy[1], float(x_place[2])])
            err = float(np.linalg.norm(c_xy - x_place[:2]))
            w = F.sum(axis=0)[touched]
            fw = (xy[touched] * w[:, None]).sum(axis=0) / w.sum()
            fw_err = float(np.linalg.norm(fw - x_place[:2]))
        else:
            center, err, fw_err = None, None, None
        return ImprintResult(
            center,
            err,
            fw_err,
            float(totals.max()),
            float(totals[in_contact].mean()) if in_contact.any() else 0.0,
            float(touched.mean()),
            touched,
            F.max(axis=0),
            xy,
            len(self.samples),
            int(in_contact.sum()),
            stray,
            smear,
            self._lift_s,
            lift_drag,
        )
