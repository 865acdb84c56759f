"""The imprint, measured in simulation from the stamp face's contacts with the paper (ground truth, metrics only).

The stamp face is a grid of small spheres (`stamp_face_*` geoms); a sphere "touched" the paper when it had
a contact with the `paper` geom with a positive normal force in any sample. Samples are taken at rest
after each press command. Positions are in the body (torso) frame [m], forces in N.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from olfc.errors import OlfcError

__all__ = ["ImprintRecorder", "ImprintResult", "ImprintSample"]


@dataclass(frozen=True)
class ImprintSample:
    """One contact snapshot: total normal force [N], per-sphere normal force [N] (n_spheres,), sphere
    contact positions [m] (n_spheres, 3) in the body frame (NaN where no contact)."""

    total_force: float
    sphere_force: np.ndarray
    sphere_position: np.ndarray


@dataclass(frozen=True)
class ImprintResult:
    """Imprint summary. Centre: mean xy of the touched spheres' contact points [m] (3,) (z: paper);
    `center_error` [m] horizontal distance from x_place; forces [N] over samples with contact; coverage:
    touched spheres / all face spheres; `touched` mask (n_spheres,); `face_xy` [m] contact xy per sphere."""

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

    def sample(self) -> ImprintSample:
        """Record the current contacts (call with the body at rest)."""
        n = self.sphere_ids.size
        force = np.zeros(n)
        pos = np.full((n, 3), np.nan)
        f6 = np.zeros(6)
        R, t = self.T_body_world[:3, :3], self.T_body_world[:3, 3]
        for c in range(self.data.ncon):
            con = self.data.contact[c]
            g1, g2 = int(con.geom1), int(con.geom2)
            if self.paper_id not in (g1, g2):
                continue
            other = g2 if g1 == self.paper_id else g1
            k = self._index.get(other)
            if k is None:
                continue
            mujoco.mj_contactForce(self.model, self.data, c, f6)
            if f6[0] <= 0:
                continue
            force[k] += f6[0]
            pos[k] = R @ con.pos + t
        s = ImprintSample(float(force.sum()), force, pos)
        self.samples.append(s)
        return s

    def result(self, x_place: np.ndarray) -> ImprintResult:
        """Summary against the true placement point `x_place` [m] (3,), body frame."""
        n = self.sphere_ids.size
        if not self.samples:
            empty_xy = np.full((n, 2), np.nan)
            return ImprintResult(None, None, None, 0.0, 0.0, 0.0, np.zeros(n, bool), np.zeros(n), empty_xy, 0, 0)
        F = np.array([s.sphere_force for s in self.samples])
        P = np.array([s.sphere_position for s in self.samples])
        touched = (F > 0).any(axis=0)
        totals = F.sum(axis=1)
        in_contact = totals > 0
        xy = np.full((n, 2), np.nan)
        for k in np.flatnonzero(touched):  # mean contact point of each touched sphere over its contact samples
            xy[k] = P[F[:, k] > 0, k, :2].mean(axis=0)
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
        )
