"""What one `stamp-task` run works with: the scene, the simulated arm and the plant its controllers command, the
head camera and marker tracker, the targets from the desk marker, the learned controller, the θ source and the
routine's settings. Units: SI (m, rad, N) inside; the `TaskConfig` options in mm and deg are converted here."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from olfc.errors import OlfcError

if TYPE_CHECKING:
    from olfc.geometric import GeometricModel
    from olfc.sim import SimulatedArm
    from olfc.variants import LearnedController
    from stamp_task.metering import MeteredBody
    from stamp_task.observing import TaskObservation
    from stamp_task.routine import RoutineConfig
    from stamp_task.scene import SceneConfig
    from stamp_task.targets import StampIK, StampTargets
    from stamp_task.vision import MarkerTracker, SceneCamera

__all__ = ["TaskSetup", "routine_config", "scene_config", "set_up_task", "with_co_contraction"]


@dataclass
class TaskSetup:
    """The parts of one stamp-task run. Frames: `targets` (x_place, x_ref [m]) from vision in the body frame;
    `x_place_true` [m] (3,) the same point from the true desk-marker pose, body frame. `plant` is what the
    controllers command (`arm`, or `arm` with dithered settling); `body` meters it (body time, command count).
    `watch` is the run's `TaskObservation` or None; `source` gives θ_cur (vision or the joint sensors)."""

    scene: SceneConfig
    arm: SimulatedArm
    geo: GeometricModel
    plant: object
    body: MeteredBody
    camera: SceneCamera
    tracker: MarkerTracker
    ik: StampIK
    rng: np.random.Generator  # the learning phase's targets
    targets: StampTargets
    x_place_true: np.ndarray
    learned: LearnedController
    watch: TaskObservation | None
    source: object
    routine: RoutineConfig


def scene_config(config):
    """The stamp scene of `config` (a `TaskConfig`): render size [px], desk marker and paper shifted along x by
    `marker_offset_mm`, the stamp mount's stiffness [N·m/rad] (0: rigid)."""
    from stamp_task.scene import SceneConfig

    scene = SceneConfig(width=config.width, height=config.height, stamp_gimbal_stiffness=config.stamp_gimbal or None)
    return scene.desk_shifted(config.marker_offset_mm * 1e-3)


def routine_config(config):
    """The routine's settings of `config` (a `TaskConfig`): step limits, press mode and force, then the
    `--routine.<field>` overrides."""
    from stamp_task.routine import RoutineConfig
    from stamp_task.routine_options import apply_routine_overrides

    base_cfg = RoutineConfig()
    routine_cfg = dataclasses.replace(
        base_cfg,
        approach=dataclasses.replace(base_cfg.approach, max_steps=config.approach_steps),
        descent=dataclasses.replace(base_cfg.descent, max_steps=config.descend_max_steps),
        press=dataclasses.replace(base_cfg.press, mode=config.press, force_N=config.press_force_n),
    )
    return apply_routine_overrides(routine_cfg, config.routine)


def with_co_contraction(controller, tension_N: float):
    """Configure a band-edge controller to keep every muscle at `tension_N` [N] or more in its plans (its least
    planned tension; the tension of its fallback plan 1.5 times that). The co-contraction stiffens the joints, so a
    plain command's stick-slip lands closer to its target: on body 0 the descent's steps landed 2–5 mm from their
    levels with 100 N against 5–25 mm with the controller's own 3 N (docs/stamp_task.md). Other controllers and
    0 N: unchanged. Returns the controller."""
    from olfc.control.band_edge import BandEdgeController

    if isinstance(controller, BandEdgeController) and tension_N > 0:
        c = controller.config
        nominal = max(c.tension_nominal_N, 1.5 * tension_N)
        controller.config = dataclasses.replace(c, tension_min_N=tension_N, tension_nominal_N=nominal)
    return controller


def _locate_targets(cal, arm, camera, tracker, out_dir: Path):
    """The desk marker, seen once with the arm resting (the hand hides it later): the targets from its estimated
    pose, x_place [m] from its true pose (body frame); writes the annotated rest frame into `out_dir`."""
    import cv2

    from calibration.transforms import invert
    from stamp_task.scene import DESK_MARKER_SITE
    from stamp_task.targets import TargetConfig, stamp_targets
    from stamp_task.truth import true_site_pose, true_T_world_body

    rest_image = camera.render(arm.data)
    rest_frame = tracker.observe(rest_image)
    tracker.T_camera_board_prev = None
    desk = cal.markers.desk_marker_id
    if desk not in rest_frame.markers:
        raise OlfcError(
            f"the desk marker (id {desk}) is not visible with the arm resting: "
            f"{rest_frame.rejected_markers.get(desk, 'not detected')}"
        )
    T_body_marker = cal.T_body_camera @ rest_frame.markers[desk].T_camera_marker
    targets = stamp_targets(T_body_marker, TargetConfig())
    T_body_world = invert(true_T_world_body(arm.model, arm.data))
    marker_true = (T_body_world @ true_site_pose(arm.model, arm.data, DESK_MARKER_SITE))[:3, 3]
    x_place_true = stamp_targets(np.block([[np.eye(3), marker_true[:, None]], [np.zeros((1, 3)), 1.0]])).x_place
    cv2.imwrite(
        str(out_dir / "frame_rest_desk_marker.png"),
        cv2.cvtColor(tracker.draw(rest_image, rest_frame), cv2.COLOR_RGB2BGR),
    )
    return targets, x_place_true


def set_up_task(config, cal, out_dir: Path, cache_dir: Path | None, observation=None) -> TaskSetup:
    """The parts of a run of `config` (a `TaskConfig`) with the calibration `cal`; the learned controller's
    networks cached in `cache_dir`; `observation` (an `olfc.observing.Observation` or None) attached to the arm
    and the controller."""
    from olfc.control.dither import DitherConfig, DitheredBody
    from olfc.geometric import GeometricModel
    from olfc.sim import SimArmConfig, SimulatedArm
    from olfc.variants import make_learned
    from stamp_task.estimation import JointEstimator
    from stamp_task.metering import MeteredBody
    from stamp_task.routine import JointSensorSource, VisionSource
    from stamp_task.scene import CAMERA_NAME, StampScene
    from stamp_task.sim_side import SimulatedHeadCamera
    from stamp_task.targets import StampIK
    from stamp_task.vision import MarkerTracker, SceneCamera

    scene_cfg = scene_config(config)
    arm = SimulatedArm(
        SimArmConfig(body_seed=config.body_seed, joint_sensors=config.joint_sensors, slack_takeup=config.slack_takeup),
        seed=config.seed,
        extend=StampScene(scene_cfg).extend,
    )
    geo = GeometricModel().with_zero_offset(arm.zero_posture_lengths())
    plant = arm  # what the controllers command: the arm, or the arm with dithered settling
    if config.dither_deg > 0:
        plant = DitheredBody(arm, geo, DitherConfig(amplitude=np.deg2rad(config.dither_deg)))
    body = MeteredBody(plant)  # the body clock and the command count of each phase
    camera = SceneCamera(arm.model, CAMERA_NAME, config.width, config.height)
    tracker = MarkerTracker(cal)
    estimator = JointEstimator(tracker, geo, arm.joint_limits)
    ik = StampIK(scene_cfg.stamp_face_center_hand)
    rng = np.random.default_rng(config.seed)
    targets, x_place_true = _locate_targets(cal, arm, camera, tracker, out_dir)

    learned = make_learned(config.variant, geo, cache_dir=cache_dir, seed=config.seed)
    learned.learner.frozen = True
    with_co_contraction(learned.controller, config.co_contraction_n)
    watch = None
    if observation is not None:
        from stamp_task.observing import TaskObservation

        watch = TaskObservation(observation, tracker, x_place_true)
        observation.attach(arm, "stamp task")
        learned.controller = watch.observation.controller(learned.controller)
    if config.joint_sensors:
        source = JointSensorSource(ik)
    else:
        source = VisionSource(
            SimulatedHeadCamera(arm.model, arm.data, camera),
            estimator,
            scene_cfg,
            config.occlude_fraction,
            np.random.default_rng(config.seed + 7),
        )
    return TaskSetup(
        scene=scene_cfg,
        arm=arm,
        geo=geo,
        plant=plant,
        body=body,
        camera=camera,
        tracker=tracker,
        ik=ik,
        rng=rng,
        targets=targets,
        x_place_true=x_place_true,
        learned=learned,
        watch=watch,
        source=source,
        routine=routine_config(config),
    )
