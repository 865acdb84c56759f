"""The designs of the arm: the nominal MJCF files with their metadata, and what reads them.

Both the geometric model (`olfc.geometric`) and the simulator (`olfc.sim`) read a design from here,
neither from the other. Each design is `NAME.xml` + `NAME.json` in this folder (see
`olfc.design.design` and docs/designs.md); `designs()` lists them, the default first, and
`get_design(NAME)` loads one (a path to a `.json` file outside the package works too).
"""

from __future__ import annotations

from functools import lru_cache
from importlib import resources
from pathlib import Path

import mujoco

from olfc.design.design import Design, DesignError, read_design
from olfc.errors import OlfcError

__all__ = [
    "DEFAULT_DESIGN",
    "DESIGN_MJCF",
    "Design",
    "DesignError",
    "designs",
    "get_design",
    "joint_names",
    "load_design",
    "muscle_routes",
]

#: Name of the design every tool uses unless told otherwise: the paper's 5-joint, 10-muscle left arm.
DEFAULT_DESIGN = "left_arm"

_FOLDER = Path(str(resources.files("olfc.design")))

#: Path of the default design's (nominal) MJCF shipped as package data.
DESIGN_MJCF: Path = _FOLDER / f"{DEFAULT_DESIGN}.xml"


def designs() -> list[str]:
    """Names of the shipped designs, the default first, then alphabetical."""
    names = sorted(p.stem for p in _FOLDER.glob("*.json"))
    return sorted(names, key=lambda n: n != DEFAULT_DESIGN)


def get_design(design: str | Path | Design | None = None) -> Design:
    """The design named `design` (None: the default), or read from a `NAME.json` path (or the `NAME.xml` beside
    it); a `Design` is returned as is. `DesignError` names the shipped designs when the name is unknown."""
    if isinstance(design, Design):
        return design
    if design is None:
        design = DEFAULT_DESIGN
    text = str(design)
    if text.endswith(".xml"):  # an MJCF: its metadata is the NAME.json beside it
        if not Path(text).is_file():
            raise DesignError(f"design MJCF {text} does not exist")
        text = str(Path(text).with_suffix(".json"))
        if not Path(text).is_file():
            raise DesignError(f"design MJCF {design} has no metadata file {Path(text).name} beside it")
    if text.endswith(".json"):
        return _read(str(Path(text).resolve()))
    if text not in designs():
        raise DesignError(f"unknown design {text!r}; choose from {designs()} or give a path to a NAME.json file")
    return _read(str(_FOLDER / f"{text}.json"))


@lru_cache(maxsize=16)
def _read(path: str) -> Design:
    return read_design(Path(path))


def _mjcf(design: str | Path | Design | None) -> Path:
    """The MJCF of a design given by name, `Design` or MJCF path."""
    if isinstance(design, Path) or (isinstance(design, str) and design.endswith(".xml")):
        return Path(design)
    return get_design(design).mjcf


def load_design(design: str | Path | Design | None = None) -> mujoco.MjModel:
    """The compiled design MJCF; `OlfcError` naming the file when it is missing or broken."""
    path = _mjcf(design)
    if not path.is_file():
        raise OlfcError(f"design MJCF {path} does not exist")
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except (ValueError, OSError) as exc:
        raise OlfcError(f"design MJCF {path} cannot be loaded: {str(exc).splitlines()[0]}") from exc


def joint_names(design: str | Path | Design | None = None) -> tuple[str, ...]:
    """Names of the design's joints in MJCF order."""
    model = load_design(design)
    return tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt))


def muscle_routes(design: str | Path | Design | None = None) -> dict[str, list[str]]:
    """Site names of each muscle's route in the design MJCF, origin first (wrap geoms dropped), in muscle order."""
    model = load_design(design)
    routes: dict[str, list[str]] = {}
    for t in range(model.ntendon):
        adr, num = model.tendon_adr[t], model.tendon_num[t]
        routes[mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TENDON, t)] = [
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, int(model.wrap_objid[w]))
            for w in range(adr, adr + num)
            if model.wrap_type[w] == mujoco.mjtWrap.mjWRAP_SITE
        ]
    return routes
