"""OLFC: online learning feedback control of musculoskeletal arms (see README.md).

The package's modules are imported by their names (`olfc.sim`, `olfc.protocol`, ...); the top level
offers the registry of designs: `olfc.designs()` lists the shipped designs (the default first) and
`olfc.get_design(NAME)` loads one (`olfc.design.Design`).
"""

from __future__ import annotations

__all__ = ["designs", "get_design"]


def designs() -> list[str]:
    """Names of the shipped designs, the default (the paper's 5-joint left arm) first."""
    from olfc.design import designs as _designs

    return _designs()


def get_design(name=None):
    """The `olfc.design.Design` named `name` (None: the default), or read from a `NAME.json` path."""
    from olfc.design import get_design as _get_design

    return _get_design(name)
