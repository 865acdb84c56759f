"""`Design`: one musculoskeletal design (an arm), read from its files in this folder.

A design is two files side by side, both package data of `olfc.design`:

- `NAME.xml`, the nominal MJCF: the skeleton (one hinge per body), the muscle routes as spatial
  tendons (origin site → via sites and wrap geoms → insertion site), link masses, joint ranges [deg];
- `NAME.json`, what the MJCF does not say: the reference posture θ_0 [deg], the box of random start
  postures [deg], the simulated body's joint friction, damping and armature, the bodies whose offset
  along their parent's z axis is the link length the manufacturing error perturbs, the hand and torso
  root bodies, and optionally the benchmark's default targets [deg].

The joints are the MJCF's hinges in file order, the muscles its spatial tendons in file order; every
θ vector is ordered like `joint_names`, every l, f vector like `muscle_names`. Units: SI inside,
deg only in the JSON file and the `*_deg` attributes.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from olfc.errors import OlfcError

__all__ = ["Design", "DesignError", "read_design"]


class DesignError(OlfcError):
    """A design file is missing, malformed or inconsistent with its MJCF."""


@dataclass(frozen=True, eq=False)
class Design:
    """One design: names and sizes, the model files and the metadata of `NAME.json`.

    Attributes:
        name: the design's name (the file stem).
        description: one line on what the design is.
        mjcf: path of the nominal MJCF.
        joint_names: hinge joints in MJCF order, (n_joints,).
        muscle_names: spatial tendons in MJCF order, (n_muscles,).
        joint_limits_deg: joint ranges of the MJCF [deg], (n_joints, 2) lower/upper.
        reference_posture_deg: the reference target posture θ_0 [deg], (n_joints,).
        start_range_deg: box of random start postures [deg], (n_joints, 2).
        joint_friction_Nm, joint_damping, joint_armature: the simulated body's Coulomb friction [N·m],
            viscous damping [N·m·s/rad] and rotor inertia [kg·m²] per joint, (n_joints,).
        link_bodies: bodies whose z offset (a link length) gets the manufacturing error.
        hand_body: the body a payload is attached to.
        torso_root: the body rotated by a torso bend.
        benchmark_targets_deg: default benchmark targets [deg], (k, n_joints); None: θ_0 and two
            postures drawn from the start box.
    """

    name: str
    description: str
    mjcf: Path
    joint_names: tuple[str, ...]
    muscle_names: tuple[str, ...]
    joint_limits_deg: np.ndarray
    reference_posture_deg: tuple[float, ...]
    start_range_deg: np.ndarray
    joint_friction_Nm: tuple[float, ...]
    joint_damping: tuple[float, ...]
    joint_armature: tuple[float, ...]
    link_bodies: tuple[str, ...]
    hand_body: str
    torso_root: str
    benchmark_targets_deg: tuple[tuple[float, ...], ...] | None = None

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def n_muscles(self) -> int:
        return len(self.muscle_names)

    @property
    def joint_limits(self) -> np.ndarray:
        """Joint limits [rad], (n_joints, 2)."""
        return np.deg2rad(self.joint_limits_deg)

    def sizes(self) -> str:
        """'NAME (J joints, M muscles)', for messages."""
        return f"{self.name!r} ({self.n_joints} joints, {self.n_muscles} muscles)"

    def __repr__(self) -> str:
        return f"Design(name={self.name!r}, joints={list(self.joint_names)}, muscles={self.n_muscles})"


def read_design(meta_path: Path) -> Design:
    """The `Design` of `NAME.json` and the MJCF it names; `DesignError` naming what is wrong."""
    meta_path = Path(meta_path)
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DesignError(f"design file {meta_path} cannot be read: {exc}") from exc
    if not isinstance(meta, dict):
        raise DesignError(f"design file {meta_path} must hold a JSON object")
    where = f"design file {meta_path}"
    mjcf = meta_path.parent / str(meta.get("mjcf", f"{meta_path.stem}.xml"))
    joints, muscles, limits = _read_mjcf(mjcf)
    nj = len(joints)

    def per_joint(key: str, shape: tuple[int, ...], default=None) -> np.ndarray:
        if key not in meta:
            if default is None:
                raise DesignError(f"{where}: field {key!r} is missing")
            return default
        try:
            value = np.asarray(meta[key], dtype=float)
        except (TypeError, ValueError) as exc:
            raise DesignError(f"{where}: field {key!r} must be numbers, got {meta[key]!r}") from exc
        if value.shape != shape or not np.all(np.isfinite(value)):
            raise DesignError(
                f"{where}: field {key!r} needs shape {shape} (one per joint {list(joints)}), got {value.shape}"
            )
        return value

    theta_0 = per_joint("reference_posture_deg", (nj,))
    box = per_joint("start_range_deg", (nj, 2))
    for j, name in enumerate(joints):
        lo, hi = limits[j]
        if not (lo <= theta_0[j] <= hi) or not (lo <= box[j, 0] < box[j, 1] <= hi):
            raise DesignError(
                f"{where}: reference posture or start box of joint {name!r} is outside its range [{lo}, {hi}] deg"
            )
    sim = {k: per_joint(k, (nj,)) for k in ("joint_friction_Nm", "joint_damping", "joint_armature")}
    if any(np.any(v < 0) for v in sim.values()):
        raise DesignError(f"{where}: joint friction, damping and armature must be >= 0")
    targets = meta.get("benchmark_targets_deg")
    if targets is not None:
        arr = per_joint("benchmark_targets_deg", (len(targets), nj))
        targets = tuple(tuple(float(v) for v in row) for row in arr)
    bodies = _strings(meta, "link_bodies", where)
    hand, torso = meta.get("hand_body", "hand"), meta.get("torso_root", "base")
    spec = mujoco.MjSpec.from_file(str(mjcf))
    for body in (*bodies, hand, torso):
        if spec.body(body) is None:
            raise DesignError(f"{where}: body {body!r} is not in {mjcf.name}")
    return Design(
        name=str(meta.get("name", meta_path.stem)),
        description=str(meta.get("description", "")),
        mjcf=mjcf,
        joint_names=joints,
        muscle_names=muscles,
        joint_limits_deg=limits,
        reference_posture_deg=tuple(float(v) for v in theta_0),
        start_range_deg=box,
        joint_friction_Nm=tuple(float(v) for v in sim["joint_friction_Nm"]),
        joint_damping=tuple(float(v) for v in sim["joint_damping"]),
        joint_armature=tuple(float(v) for v in sim["joint_armature"]),
        link_bodies=bodies,
        hand_body=str(hand),
        torso_root=str(torso),
        benchmark_targets_deg=targets,
    )


def _strings(meta: dict, key: str, where: str) -> tuple[str, ...]:
    value = meta.get(key, [])
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise DesignError(f"{where}: field {key!r} must be a list of body names, got {value!r}")
    return tuple(value)


def _read_mjcf(mjcf: Path) -> tuple[tuple[str, ...], tuple[str, ...], np.ndarray]:
    """Joint names, muscle names and joint ranges [deg] as written in the MJCF (hinges only)."""
    if not mjcf.is_file():
        raise DesignError(f"design MJCF {mjcf} does not exist")
    try:
        spec = mujoco.MjSpec.from_file(str(mjcf))
        spec.compile()
    except (ValueError, OSError) as exc:
        raise DesignError(f"design MJCF {mjcf} cannot be loaded: {str(exc).splitlines()[0]}") from exc
    if spec.compiler.degree is False:
        raise DesignError(f'design MJCF {mjcf} must give angles in degrees (<compiler angle="degree"/>)')
    joints = [j for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_HINGE]
    if len(joints) != len(spec.joints) or not joints:
        raise DesignError(f"design MJCF {mjcf} must have hinge joints only (one per body)")
    muscles = tuple(t.name for t in spec.tendons)
    if not muscles or any(not m for m in muscles):
        raise DesignError(f"design MJCF {mjcf} must have named spatial tendons (the muscles)")
    limits = np.array([[float(j.range[0]), float(j.range[1])] for j in joints])
    return tuple(j.name for j in joints), muscles, limits
