"""What `stamp-estimate` reports, live or on recorded images: one row per frame, the summary, the error plot.

Errors are |θ_est − θ_true| [deg] per joint, where ground truth exists (simulation, or a recording's truth.json).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from olfc.design import get_design
from stamp_task.estimation import JointEstimate

__all__ = ["TIMING_KEYS", "frame_row", "frame_timings_ms", "plot_joint_errors", "summarize"]

#: Per-frame timings [ms]: the frame = render (capture) + detect (markers, board pose) + estimate (guess, prior
#: pose, IK, checks); guess and ik are parts of estimate.
TIMING_KEYS = ("frame", "render", "detect", "estimate", "guess", "ik")


def frame_timings_ms(
    est: JointEstimate, frame_s: float, render_s: float | None = None, rendered: bool = True
) -> dict[str, float]:
    """Timings [ms] of one frame that took `frame_s` [s] in all (`TIMING_KEYS`): estimate is the frame's time
    outside rendering and detection. `render_s` [s]: the capture time when the estimator was given the image
    (`est.render_s` otherwise). `rendered=False` (recorded images, nothing rendered) leaves out render."""
    render_s = est.render_s if render_s is None else render_s
    ms = {
        "frame": frame_s,
        "render": render_s,
        "detect": est.detect_s,
        "estimate": frame_s - render_s - est.detect_s,
        "guess": est.guess_s,
        "ik": est.ik_s,
    }
    return {k: v * 1e3 for k, v in ms.items() if rendered or k != "render"}


def frame_row(
    index: int,
    est: JointEstimate,
    theta_true: np.ndarray | None,
    image: str | None = None,
    timings_ms: dict[str, float] | None = None,
    board_region: bool | None = None,
) -> dict:
    """The metrics row of one estimated frame (angles in deg; errors only with `theta_true` [rad]); with them, the
    frame's `timings_ms` (as `KEY_ms`) and `board_region`: whether the board was found in its search region."""
    err = None if est.theta is None or theta_true is None else np.rad2deg(np.abs(est.theta - theta_true))
    row = {"index": index} if image is None else {"index": index, "image": image}
    row.update(
        {
            "commanded": True,
            "observed": est.frame.board.observed,
            "valid": est.valid,
            "reason": est.reason,
            "theta_true_deg": None if theta_true is None else np.rad2deg(theta_true).tolist(),
            "theta_est_deg": None if est.theta is None else np.rad2deg(est.theta).tolist(),
            "theta_init_deg": np.rad2deg(est.theta_init).tolist(),
            "error_deg": None if err is None else err.tolist(),
            "init_error_deg": None if theta_true is None else np.rad2deg(np.abs(est.theta_init - theta_true)).tolist(),
        }
    )
    if board_region is not None:
        row["board_region"] = board_region
    row.update({f"{key}_ms": value for key, value in (timings_ms or {}).items()})
    return row


def _stat(a: np.ndarray, f) -> float | None:
    return float(f(a)) if a.size else None


def summarize(rows: list[dict], timings_ms: dict[str, list[float]]) -> dict:
    """Fractions observed / valid, error statistics [deg] over valid frames (overall and per joint), the
    muscle-length guess's median error, median and p95 timings (`timings_ms`: name → per-frame values [ms]), the
    fraction of frames whose board was found in its search region (`board_region_fraction`, when the rows say)
    and the rows."""
    done = [r for r in rows if r.get("commanded")]
    valid = [r for r in done if r["valid"]]
    errs = np.array([r["error_deg"] for r in valid if r["error_deg"] is not None]).reshape(-1, get_design().n_joints)
    init_errs = np.array([r["init_error_deg"] for r in done if r["init_error_deg"] is not None]).reshape(
        -1, get_design().n_joints
    )
    observed_errs = np.array([r["error_deg"] for r in done if r["error_deg"] is not None]).reshape(
        -1, get_design().n_joints
    )
    out = {
        "commanded": len(done),
        "observed_fraction": sum(r["observed"] for r in done) / max(1, len(done)),
        "valid_fraction": len(valid) / max(1, len(done)),
        "joint_error_deg_median": _stat(errs, np.median),
        "joint_error_deg_p95": _stat(errs, lambda a: np.percentile(a, 95)),
        "joint_error_deg_median_per_joint": dict(
            zip(get_design().joint_names, np.median(errs, axis=0).tolist(), strict=True)
        )
        if errs.size
        else None,
        "joint_error_deg_p95_per_joint": dict(
            zip(get_design().joint_names, np.percentile(errs, 95, axis=0).tolist(), strict=True)
        )
        if errs.size
        else None,
        "max_valid_error_deg": _stat(errs, np.max),
        "max_observed_error_deg": _stat(observed_errs, np.max),
        "invalid_over_10deg": int(np.sum(observed_errs.max(axis=1) > 10.0)) if observed_errs.size else 0,
        "init_error_deg_median": _stat(init_errs, np.median),
    }
    for name, values in timings_ms.items():
        out[f"{name}_ms_median"] = _stat(np.array(values), np.median)
        out[f"{name}_ms_p95"] = _stat(np.array(values), lambda a: np.percentile(a, 95))
    in_region = [r["board_region"] for r in done if "board_region" in r]
    if in_region:
        out["board_region_fraction"] = sum(in_region) / len(in_region)
    out["frames"] = rows
    return out


def plot_joint_errors(rows: list[dict], path: Path) -> None:
    """Histogram and per-joint box plot of the valid frames' errors [deg] (empty axes without ground truth)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    done = [r for r in rows if r.get("commanded")]
    valid = [r for r in done if r["valid"]]
    errs = np.array([r["error_deg"] for r in valid if r["error_deg"] is not None]).reshape(-1, get_design().n_joints)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    if errs.size:
        axes[0].hist(errs.ravel(), bins=30, color="tab:blue")
        axes[1].boxplot([errs[:, j] for j in range(errs.shape[1])])
        axes[1].set_xticks(range(1, errs.shape[1] + 1), list(get_design().joint_names))
    axes[0].set(xlabel="joint error [deg]", ylabel="count", title=f"valid frames: {len(valid)}/{len(done)}")
    axes[1].set(ylabel="|θ_est − θ_true| [deg]", title="per-joint error (valid frames)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
