"""How a stamp-task / stamp-estimate run ends: shared option checks, the imprint goal, failure reports.

Exit codes (`olfc.outputs`): 0 done, 1 the run failed or aborted (the reason on stderr and in
`metrics.json`), 2 bad input.
"""

from __future__ import annotations

import logging
from pathlib import Path

from olfc.errors import ConfigError, OlfcError
from olfc.outputs import EXIT_FAILED, write_status

log = logging.getLogger(__name__)

__all__ = ["check_common", "failed", "goal_missed"]


def check_common(config) -> None:
    """Seeds are integers >= 0 and the render size is 64..4096 px (`ConfigError`)."""
    for name in ("seed", "body_seed"):
        value = getattr(config, name)
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ConfigError(f"--{name.replace('_', '-')} must be an integer >= 0, got {value!r}")
    for name in ("width", "height"):
        value = getattr(config, name)
        if isinstance(value, bool) or not isinstance(value, int) or not 64 <= value <= 4096:
            raise ConfigError(f"--{name} must be an integer number of pixels in [64, 4096], got {value!r}")


def goal_missed(imprint: dict) -> str:
    """'' if the imprint metrics (`Imprint.to_metrics`, mm / N) meet their goal, else what missed it."""
    goal, out = imprint["goal"], []
    centre = imprint.get("center_error_mm")
    if centre is None:
        out.append("no imprint")
    elif centre > goal["center_error_mm"]:
        out.append(f"imprint centre {centre:.1f} mm from x_place (goal <= {goal['center_error_mm']:.1f} mm)")
    if imprint["coverage"] < goal["min_coverage"]:
        out.append(f"coverage {imprint['coverage'] * 100:.0f} % (goal >= {goal['min_coverage'] * 100:.0f} %)")
    if imprint["peak_force_N"] < goal["min_peak_force_N"]:
        out.append(f"peak force {imprint['peak_force_N']:.1f} N (goal >= {goal['min_peak_force_N']:.1f} N)")
    smear = imprint.get("smear_mm")
    if centre is not None and (smear is None or smear > goal["max_smear_mm"]):
        shown = "unknown" if smear is None else f"{smear:.1f} mm"
        out.append(f"smear {shown} (goal <= {goal['max_smear_mm']:.1f} mm)")
    if not out and not imprint.get("goal_met", True):
        out.append("imprint goal not met")
    return "; ".join(out)


def failed(prog: str, out_dir: Path, exc: Exception) -> int:
    """Report a run that failed after it started: stderr, metrics.json status, exit code 1."""
    log.error("%s: failed: %s", prog, exc)
    try:
        write_status(out_dir, "failed", str(exc))
    except OlfcError as write_exc:
        log.error("%s: %s", prog, write_exc)
    return EXIT_FAILED
