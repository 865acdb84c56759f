"""stamp-ik-compare: pink against the hand-written DLS IK on the same seeded targets.

Two problems on the design kinematics, each solved by both solvers from the same starts:
- stamp: the 5-constraint stamp IK (`StampIK`). Targets: face-centre points uniform over the A5 paper, from
  `depth` below its surface to `height` above it, with the axis tilted uniformly within ±`tilt_deg` about body
  x and y (the routine's rocking range). Starts: `warm` (the approach's last waypoint, what the routine
  solves from), `random` (uniform within the joint limits) and `rest` (all joints zero, the hanging arm).
  Solvers: `pink` (as shipped: restarts from seeded random postures), `pink_single` (θ0 only), `dls` (with its
  three fixed restart postures), `dls_single` (θ0 only). A failure misses 0.1 mm or 0.1°.
- pose: the weighted 6D hand pose IK (`ArmKinematics.ik`, as the vision estimator uses it). Targets: the hand
  pose at θ uniform within the joint limits, exact and with vision-like noise (`noise_mm`, `noise_deg`);
  start θ + N(0, `start_std_deg`). A failure is `success` false (converged within 15 mm and 3°).
Both count as `limits_violated` every θ outside the joint limits. Times are wall time per solve [ms].
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from calibration.transforms import make_transform, rotation_from_vector
from olfc.errors import OlfcError
from olfc.experiments.harness import Run, join_negative_values
from olfc.log import add_verbosity_options, apply_verbosity
from stamp_task.ik_baseline import dls_pose_ik, dls_stamp_ik
from stamp_task.kinematics import ArmKinematics, IKConfig
from stamp_task.routine.approach import WAYPOINTS_DEG
from stamp_task.scene import SceneConfig
from stamp_task.targets import StampIK, StampIKResult, stamp_targets

__all__ = ["CompareConfig", "compare_main", "run_compare"]

log = logging.getLogger(__name__)

STAMP_SOLVERS = ("pink", "pink_single", "dls", "dls_single")
POSE_SOLVERS = ("pink", "dls")
STAMP_STARTS = ("warm", "random", "rest")


@dataclass(frozen=True)
class CompareConfig:
    """n_targets per problem and start; seed of every draw; target ranges [mm, deg]; pose noise and start spread."""

    n_targets: int = 200
    seed: int = 0
    depth_mm: float = 5.0
    height_mm: float = 60.0
    tilt_deg: float = 5.0
    noise_mm: float = 2.0
    noise_deg: float = 1.0
    start_std_deg: float = 10.0

    def __post_init__(self) -> None:
        if self.n_targets < 1 or self.seed < 0:
            raise OlfcError(f"--n-targets must be >= 1 and --seed >= 0, got {self.n_targets}, {self.seed}")
        values = (self.depth_mm, self.height_mm, self.tilt_deg, self.noise_mm, self.noise_deg, self.start_std_deg)
        if not all(np.isfinite(v) and v >= 0 for v in values):
            raise OlfcError(f"target ranges, noise and start spread must be finite and >= 0, got {values}")


def _summary(pos_m, rot_rad, residual, times_s, failed, not_converged, outside, iterations) -> dict:
    """Accuracy [mm, deg], residual, time per solve [ms] and failure counts of one (problem, start, solver) cell."""
    pos_mm, rot_deg, ms = np.asarray(pos_m) * 1e3, np.rad2deg(rot_rad), np.asarray(times_s) * 1e3
    return {
        "n": len(ms),
        "position_mm": {"median": np.median(pos_mm), "p95": np.percentile(pos_mm, 95), "max": np.max(pos_mm)},
        "orientation_deg": {"median": np.median(rot_deg), "p95": np.percentile(rot_deg, 95), "max": np.max(rot_deg)},
        "residual": {"median": np.median(residual), "max": np.max(residual)},
        "time_ms": {"median": np.median(ms), "p95": np.percentile(ms, 95)},
        "iterations_median": float(np.median(iterations)),
        "failures": int(np.sum(failed)),
        "not_converged": int(np.sum(not_converged)),
        "limits_violated": int(np.sum(outside)),
    }


def _outside(kin: ArmKinematics, q: np.ndarray) -> bool:
    return bool(np.any(q < kin.lower - 1e-9) or np.any(q > kin.upper + 1e-9))


def _stamp_problem(cfg: CompareConfig, rng: np.random.Generator):
    """(targets [m] (n, 3), tilts [rad] (n, 2)) over the paper, `depth_mm` below to `height_mm` above its surface."""
    scene = SceneConfig()
    marker = make_transform(np.eye(3), [*scene.desk_marker_xy, scene.desk_top_z])
    surface_z = stamp_targets(marker).x_place[2]
    (cx, cy), (sx, sy) = scene.paper_center, scene.paper_size
    n = cfg.n_targets
    x = np.column_stack(
        [
            rng.uniform(cx - sx / 2, cx + sx / 2, n),
            rng.uniform(cy - sy / 2, cy + sy / 2, n),
            surface_z + rng.uniform(-cfg.depth_mm, cfg.height_mm, n) * 1e-3,
        ]
    )
    return x, np.deg2rad(rng.uniform(-cfg.tilt_deg, cfg.tilt_deg, (n, 2)))


def _stamp_starts(kind: str, kin: ArmKinematics, n: int, rng: np.random.Generator) -> np.ndarray:
    if kind == "warm":
        return np.tile(np.deg2rad(WAYPOINTS_DEG[-1]), (n, 1))
    if kind == "random":
        return rng.uniform(kin.lower, kin.upper, (n, len(kin.lower)))
    return np.zeros((n, len(kin.lower)))


def _run_stamp(cfg: CompareConfig, kin: ArmKinematics, progress: bool) -> dict:
    rng = np.random.default_rng(cfg.seed)
    x, tilts = _stamp_problem(cfg, rng)
    face = SceneConfig().stamp_face_center_hand
    iks = {"pink": StampIK(face, kin), "pink_single": StampIK(face, kin, restarts=0)}
    solve = {
        "pink": lambda xt, q0, t: iks["pink"].solve(xt, q0, t, check=False),
        "pink_single": lambda xt, q0, t: iks["pink_single"].solve(xt, q0, t, check=False),
        "dls": lambda xt, q0, t: dls_stamp_ik(iks["pink"], xt, q0, t),
        "dls_single": lambda xt, q0, t: dls_stamp_ik(iks["pink"], xt, q0, t, restarts=False),
    }
    ik = iks["pink"]
    out: dict = {}
    for kind in STAMP_STARTS:
        starts = _stamp_starts(kind, kin, cfg.n_targets, rng)
        out[kind] = {}
        for name in STAMP_SOLVERS:
            solve[name](x[0], starts[0], tuple(tilts[0]))  # warm-up (caches, imports) outside the timing
            rows: list[tuple[StampIKResult, float]] = []
            for xt, q0, t in zip(x, starts, tilts, strict=True):
                t0 = time.perf_counter()
                r = solve[name](xt, q0, tuple(t))
                rows.append((r, time.perf_counter() - t0))
            pos = np.array([r.position_error for r, _ in rows])
            tilt = np.array([r.tilt for r, _ in rows])
            failed = (pos > ik.position_tol) | (tilt > ik.tilt_tol)
            out[kind][name] = _summary(
                pos,
                tilt,
                np.hypot(pos, tilt),  # ‖(p − x [m], axis residual ≈ tilt [rad])‖ of the 5 constraints
                [dt for _, dt in rows],
                failed,
                [r.iterations >= ik.max_iterations for r, _ in rows],
                [_outside(kin, r.theta) for r, _ in rows],
                [r.iterations for r, _ in rows],
            )
            if progress:
                log.info("stamp %-6s %-11s failures %3d", kind, name, out[kind][name]["failures"])
    return out


def _run_pose(cfg: CompareConfig, kin: ArmKinematics, progress: bool) -> dict:
    rng = np.random.default_rng(cfg.seed + 1)
    n, ik_cfg = cfg.n_targets, IKConfig()
    q_true = rng.uniform(kin.lower, kin.upper, (n, len(kin.lower)))
    starts = q_true + rng.normal(0.0, np.deg2rad(cfg.start_std_deg), q_true.shape)
    noise_t = rng.normal(0.0, cfg.noise_mm * 1e-3, (n, 3))
    noise_r = rng.normal(0.0, np.deg2rad(cfg.noise_deg), (n, 3))
    exact = [kin.fk(q) for q in q_true]
    noisy = [
        make_transform(T[:3, :3] @ rotation_from_vector(w), T[:3, 3] + d)
        for T, w, d in zip(exact, noise_r, noise_t, strict=True)
    ]
    solve = {"pink": kin.ik, "dls": lambda T, q0, c: dls_pose_ik(kin, T, q0, c)}
    out: dict = {}
    for kind, targets in (("exact", exact), ("noisy", noisy)):
        out[kind] = {}
        for name in POSE_SOLVERS:
            solve[name](targets[0], starts[0], ik_cfg)  # warm-up outside the timing
            rows = []
            for T, q0, qt in zip(targets, starts, q_true, strict=True):
                t0 = time.perf_counter()
                r = solve[name](T, q0, ik_cfg)
                rows.append((r, time.perf_counter() - t0, qt))
            out[kind][name] = _summary(
                [r.position_error for r, _, _ in rows],
                [r.rotation_error for r, _, _ in rows],
                [r.error for r, _, _ in rows],  # ‖W e‖, the weighted 6D residual
                [dt for _, dt, _ in rows],
                [not r.success for r, _, _ in rows],
                [r.iterations >= ik_cfg.max_iterations for r, _, _ in rows],
                [_outside(kin, r.q) for r, _, _ in rows],
                [r.iterations for r, _, _ in rows],
            )
            joint = np.rad2deg([np.abs(r.q - qt).max() for r, _, qt in rows])
            out[kind][name]["joint_error_deg"] = {"median": np.median(joint), "p95": np.percentile(joint, 95)}
            if progress:
                log.info("pose  %-6s %-11s failures %3d", kind, name, out[kind][name]["failures"])
    return out


def table(results: dict) -> str:
    """Markdown table of every (problem, start, solver) cell of `run_compare`'s results."""
    lines = [
        "| problem | start | solver | failures | not converged | limits violated | position [mm] median / max "
        "| orientation [deg] median / max | time [ms] median / p95 | iterations median |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for problem in ("stamp", "pose"):
        for start, cells in results[problem].items():
            for name, c in cells.items():
                lines.append(
                    f"| {problem} | {start} | {name} | {c['failures']}/{c['n']} | {c['not_converged']} "
                    f"| {c['limits_violated']} | {c['position_mm']['median']:.2g} / {c['position_mm']['max']:.3g} "
                    f"| {c['orientation_deg']['median']:.2g} / {c['orientation_deg']['max']:.3g} "
                    f"| {c['time_ms']['median']:.2f} / {c['time_ms']['p95']:.2f} | {c['iterations_median']:.0f} |"
                )
    return "\n".join(lines)


def run_compare(config: CompareConfig, out_dir: Path, progress: bool = True) -> dict:
    """Run both problems, write metrics.json and table.md into `out_dir`; returns the metrics."""
    run = Run("stamp-ik-compare", config, out_dir)
    kin = ArmKinematics()
    results = {"stamp": _run_stamp(config, kin, progress), "pose": _run_pose(config, kin, progress)}
    metrics = run.write(results)
    (Path(out_dir) / "table.md").write_text(table(results) + "\n")
    return metrics


def compare_main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="stamp-ik-compare", description=__doc__.splitlines()[0])
    d = CompareConfig()
    p.add_argument("--out", type=Path, default=Path("runs/ik_compare"), help="output directory (default %(default)s)")
    p.add_argument("--n-targets", type=int, default=d.n_targets, help="targets per problem and start (default 200)")
    p.add_argument("--seed", type=int, default=d.seed, help="seed of the targets and starts (default 0)")
    p.add_argument("--tilt-deg", type=float, default=d.tilt_deg, help="stamp axis tilt range ± [deg] (default 5)")
    p.add_argument("--noise-mm", type=float, default=d.noise_mm, help="pose target noise std [mm] (default 2)")
    p.add_argument("--noise-deg", type=float, default=d.noise_deg, help="pose target noise std [deg] (default 1)")
    p.add_argument("--no-progress", action="store_true", help="print no per-cell lines")
    add_verbosity_options(p)
    args = p.parse_args(join_negative_values(sys.argv[1:] if argv is None else list(argv)))
    apply_verbosity(args)
    try:
        config = CompareConfig(
            n_targets=args.n_targets,
            seed=args.seed,
            tilt_deg=args.tilt_deg,
            noise_mm=args.noise_mm,
            noise_deg=args.noise_deg,
        )
    except OlfcError as exc:
        log.error("stamp-ik-compare: error: %s", exc)
        return 2
    metrics = run_compare(config, args.out, progress=not args.no_progress)
    print(table(metrics))
    print(f"wrote {args.out / 'metrics.json'} ({metrics['runtime_s']:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(compare_main())
