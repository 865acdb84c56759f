"""`stamp-task` and `stamp-sweep` build a run's `TaskConfig` from the same options the same way."""

import dataclasses

import stamp_task.cli as cli
from olfc.errors import OlfcError
from olfc.variants import TYPE_B_VARIANTS
from stamp_task import sweep
from stamp_task.task_config import TaskConfig

#: Options both tools take, each away from its default.
SHARED = [
    "--no-learning",
    f"--variant={TYPE_B_VARIANTS[0]}",
    "--dither-deg=2",
    "--width=640",
    "--height=480",
    "--episodes=3",
    "--trials=2",
    "--occlude-fraction=0.25",
    "--joint-sensors",
    "--stamp-gimbal=0",
    "--press=rotation",
    "--press-force=30",
    "--co-contraction-N=50",
    "--routine.command-s=3",
]


def test_stamp_task_and_stamp_sweep_build_the_same_config_of_the_same_options(tmp_path, monkeypatch):
    seen = []

    def capture(cfg, *args, **kwargs):
        seen.append(cfg)
        raise OlfcError("stub run")

    monkeypatch.setattr(cli, "run_task", capture)
    one = ["--seed=4", "--body-seed=2", "--marker-offset-mm=5"]
    assert cli.task_main(["--out", str(tmp_path / "task"), "--no-progress", *one, *SHARED]) == 1
    (from_task,) = seen
    grid = ["--seed=4", "--body-seeds=2", "--marker-offsets-mm=5"]
    _, runs = sweep._specs(sweep._parser().parse_args(["--out", str(tmp_path / "sweep"), *grid, *SHARED]))
    (run,) = runs
    assert run.config.task == from_task
    defaults = dataclasses.asdict(TaskConfig())
    changed = {k for k, v in dataclasses.asdict(from_task).items() if v != defaults[k]}
    assert changed == {
        "seed",
        "body_seed",
        "marker_offset_mm",
        "learning",
        "variant",
        "dither_deg",
        "width",
        "height",
        "episodes",
        "trials",
        "occlude_fraction",
        "joint_sensors",
        "stamp_gimbal",
        "press",
        "press_force_n",
        "co_contraction_n",
        "routine",
    }
    assert from_task.routine == (("command_s", 3.0),)
