"""Calibrate the simulated head camera, then estimate joint angles from images alone (no joint sensors).

`run_calibration` renders ChArUco views and arm postures, hands them to the `calibration` procedures and
writes calibration.json; `run_estimation` loads it, commands random postures and estimates θ from the
hand-board markers and the muscle lengths. Usage: python examples/calibrate_and_estimate.py --out DIR
"""

import argparse
from pathlib import Path

from stamp_task.estimate_cli import EstimateConfig, run_estimation
from stamp_task.sim_calibration import CalibrateConfig, run_calibration


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("runs/example_calibration"), help="output directory")
    p.add_argument("--width", type=int, default=1280, help="render width [px]")
    p.add_argument("--height", type=int, default=960, help="render height [px]")
    p.add_argument("--views", type=int, default=15, help="ChArUco views for the intrinsics (>= 10)")
    p.add_argument("--postures", type=int, default=30, help="hand-board postures of the calibration")
    p.add_argument("--estimate-postures", type=int, default=10, help="random postures to estimate")
    args = p.parse_args(argv)

    size = {"width": args.width, "height": args.height}
    cal = run_calibration(CalibrateConfig(views=args.views, postures=args.postures, **size), args.out / "calibration")
    print(f"camera pose error {cal['extrinsics']['position_error_mm']:.2f} mm")
    est = run_estimation(
        EstimateConfig(postures=args.estimate_postures, saved_frames=0, **size),
        args.out / "estimate",
        args.out / "calibration" / "calibration.json",
    )
    print(f"valid frames {est['valid_fraction']:.0%}, median joint error {est['joint_error_deg_median']:.2f} deg")
    return est


if __name__ == "__main__":
    main()
