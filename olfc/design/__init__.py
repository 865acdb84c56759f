"""The design of the arm: the nominal MJCF (skeleton, via sites, tendons) and what reads it.

Both the geometric model (`olfc.geometric`) and the simulator (`olfc.sim`) read the design from here,
neither from the other. The file ships as package data next to this module.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import mujoco

from olfc.body import MUSCLE_NAMES
from olfc.errors import OlfcError

__all__ = ["DESIGN_MJCF", "joint_names", "load_design", "muscle_routes"]

#: Path of the design (nominal) MJCF shipped as package data.
DESIGN_MJCF: Path = Path(str(resources.files("olfc.design") / "left_arm.xml"))


def load_design(design: Path = DESIGN_MJCF) -> mujoco.MjModel:
    """The compiled design MJCF; `OlfcError` naming the file when it is missing or broken."""
    design = Path(design)
    if not design.is_file():
        raise OlfcError(f"design MJCF {design} does not exist")
    try:
        return mujoco.MjModel.from_xml_path(str(design))
    except (ValueError, OSError) as exc:
        raise OlfcError(f"design MJCF {design} cannot be loaded: {str(exc).splitlines()[0]}") from exc


def joint_names(design: Path = DESIGN_MJCF) -> tuple[str, ...]:
    """Names of the design's joints in MJCF order."""
    model = load_design(design)
    return tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt))


def muscle_routes(design: Path = DESIGN_MJCF) -> dict[str, list[str]]:
    """Site names of each muscle's route in the design MJCF, origin first (wrap geoms dropped)."""
    model = load_design(design)
    routes: dict[str, list[str]] = {}
    for name in MUSCLE_NAMES:
        t = model.tendon(name).id
        adr, num = model.tendon_adr[t], model.tendon_num[t]
        routes[name] = [
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, int(model.wrap_objid[w]))
            for w in range(adr, adr + num)
            if model.wrap_type[w] == mujoco.mjtWrap.mjWRAP_SITE
        ]
    return routes
