"""Picture of the simulated arm in the stamp scene (the README's picture): a posture reached by a command, one render.

The arm is commanded to a posture through the geometric model (never teleported), then MuJoCo renders it off
screen from a free camera beside the body and the PNG is written.
Usage: python examples/render_arm.py [--out docs/images/arm.png] [--width 640] [--height 480]
"""

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import cv2
import mujoco
import numpy as np

from olfc.geometric import GeometricModel
from olfc.protocol import THETA_0_DEG, command_posture
from olfc.sim import SimArmConfig, SimulatedArm
from stamp_task.scene import SceneConfig, StampScene


def main(argv: list[str] | None = None) -> Path:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("docs/images/arm.png"), help="PNG to write")
    p.add_argument("--width", type=int, default=640, help="image width [px]")
    p.add_argument("--height", type=int, default=480, help="image height [px]")
    args = p.parse_args(argv)

    arm = SimulatedArm(SimArmConfig(body_seed=0), seed=0, extend=StampScene(SceneConfig()).extend)
    geo = GeometricModel().with_zero_offset(arm.zero_posture_lengths())
    command_posture(arm, geo, np.deg2rad(THETA_0_DEG))  # the paper's target posture θ_0 [rad]

    camera = mujoco.MjvCamera()
    camera.lookat[:] = arm.data.xpos[arm.model.body("hand").id] * 0.5  # between the shoulder region and the hand
    camera.distance, camera.azimuth, camera.elevation = 1.2, 150.0, -25.0  # [m], [deg], [deg]
    with mujoco.Renderer(arm.model, args.height, args.width) as renderer:
        renderer.update_scene(arm.data, camera)
        image = renderer.render()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(args.out), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    print(f"wrote {args.out}")
    return args.out


if __name__ == "__main__":
    main()
