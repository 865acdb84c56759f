"""The calibration a stamp tool runs with (a given file or a fresh one) and its bad-input checks before any work."""

from __future__ import annotations

from pathlib import Path

from olfc.errors import OlfcError
from olfc.outputs import prepare_dir

__all__ = ["load_or_calibrate", "preflight"]


def load_or_calibrate(config, out_dir: Path, calibration_file: Path | None, progress: bool = True):
    """The calibration of `calibration_file`, or a fresh one calibrated into `out_dir/calibration/`; the render
    size of `config` (width, height [px]) must match it. Returns (calibration, its file)."""
    from calibration.files import load_calibration

    if calibration_file is None:
        from stamp_task.sim_calibration import CalibrateConfig, run_calibration

        run_calibration(
            CalibrateConfig(seed=config.seed, body_seed=config.body_seed, width=config.width, height=config.height),
            out_dir / "calibration",
            progress,
        )
        calibration_file = out_dir / "calibration" / "calibration.json"
    cal = load_calibration(calibration_file)
    if (cal.camera.width, cal.camera.height) != (config.width, config.height):
        raise OlfcError(
            f"calibration is for {cal.camera.width}x{cal.camera.height} px, "
            f"the render is {config.width}x{config.height} px"
        )
    return cal, calibration_file


def preflight(config, out_dir: Path, calibration_file: Path | None, cache_dir: Path | None = None) -> None:
    """Bad input found before any work: unusable output/cache folders, an invalid calibration file or one
    for another render size."""
    prepare_dir(out_dir, "--out")
    if cache_dir is not None:
        prepare_dir(cache_dir, "--cache-dir")
    if calibration_file is not None:
        load_or_calibrate(config, out_dir, calibration_file)
