"""The two figures of a `stamp-task` run: the approach error per feedback step and the imprint map (mm)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["plot_error_per_step", "plot_imprint_map"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_error_per_step(before: dict, after: dict | None, path: Path) -> None:
    """The ground-truth approach error [mm] per feedback step of the `before` and `after` run summaries
    (`position_error_mm`; after: None without learning), on a log axis, into `path`."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for name, run in (("before learning", before), ("after learning", after)):
        if run is not None:
            y = [np.nan if v is None else v for v in run["position_error_mm"]]
            ax.plot(range(len(y)), y, "o-", label=name)
    ax.set(
        xlabel="feedback step",
        ylabel="‖x_ref − x_cur‖ [mm] (ground truth)",
        yscale="log",
        title="stamp approach: error per step",
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_imprint_map(imprint, x_place_true: np.ndarray, x_place: np.ndarray, stamp_radius: float, path: Path) -> None:
    """The `imprint`'s touched face spheres coloured by their peak force [N], its centre and farthest stray mark,
    the true and the vision x_place [m] (body frame; plotted in mm) and the stamp's outline (`stamp_radius` [m])
    around the true one, into `path`."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 5))
    xy = imprint.face_xy * 1e3
    ok = imprint.touched
    ax.scatter(xy[ok, 0], xy[ok, 1], c=imprint.max_sphere_force[ok], cmap="viridis", s=40, label="touched")
    ax.plot(*(x_place_true[:2] * 1e3), "r+", ms=14, mew=2, label="x_place (true)")
    ax.plot(*(x_place[:2] * 1e3), "bx", ms=10, mew=2, label="x_place (vision)")
    if imprint.center is not None:
        ax.plot(*(imprint.center[:2] * 1e3), "k*", ms=12, label="imprint centre")
    if imprint.stray is not None and imprint.stray.farthest_xy is not None:
        ax.plot(*(imprint.stray.farthest_xy * 1e3), "mv", ms=10, label="farthest stray mark (before the press)")
    r = stamp_radius * 1e3
    ax.add_patch(plt.Circle(tuple(x_place_true[:2] * 1e3), r, fill=False, ls="--", color="r"))
    ax.set(
        xlabel="x [mm]",
        ylabel="y [mm]",
        aspect="equal",
        title=f"imprint: coverage {imprint.coverage * 100:.0f} %, peak {imprint.peak_force:.1f} N",
    )
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
