"""Stamp task: targets from a marker pose, 5-constraint IK, unreachable targets, hold on missing frames, end to end."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from olfc.errors import OlfcError
from olfc.geometric import GeometricModel
from olfc.sim import SimArmConfig, SimulatedArm
from stamp_task.imprint import ImprintRecorder
from stamp_task.routine import (
    WAYPOINTS_DEG,
    JointSensorSource,
    Measurement,
    RoutineConfig,
    StampRoutine,
    approach,
    lift,
    press,
)
from stamp_task.routine import config as rc
from stamp_task.scene import SceneConfig, StampScene
from stamp_task.targets import StampIK, UnreachableTargetError, stamp_targets

PAPER_Z = SceneConfig().desk_top_z + 0.0005  # top of the 0.5 mm paper [m]


def _marker(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = [x, y, z]
    return T


def test_targets_from_marker_pose():
    t = stamp_targets(_marker(0.31, 0.0, -0.3585))
    np.testing.assert_allclose(t.x_place, [0.26, 0.0, -0.3595], atol=1e-12)  # 50 mm toward the robot, on the paper
    np.testing.assert_allclose(t.x_ref - t.x_place, [0.0, 0.0, 0.05], atol=1e-12)
    # off-axis marker: "toward the robot" is the horizontal direction to the body origin
    t2 = stamp_targets(_marker(0.30, -0.10, -0.3585))
    d = t2.marker_position[:2] - t2.x_place[:2]
    assert np.linalg.norm(d) == pytest.approx(0.05)
    p = t2.marker_position[:2]
    assert d[0] * p[1] - d[1] * p[0] == pytest.approx(0.0, abs=1e-12)  # d parallel to the marker direction
    assert np.linalg.norm(t2.x_place[:2]) < np.linalg.norm(t2.marker_position[:2])


def test_ik_meets_five_constraints_within_limits():
    ik = StampIK(SceneConfig().stamp_face_center_hand)
    t = stamp_targets(_marker(0.31, 0.0, -0.3585))
    for x in (t.x_place, t.x_ref):
        r = ik.solve(x, np.zeros(5))
        p, a = ik.face_pose(r.theta)
        assert np.linalg.norm(p - x) < 1e-4  # 3 position constraints
        assert np.rad2deg(np.arccos(np.clip(a[2], -1, 1))) < 0.1  # axis vertical (2 constraints), face down
        assert np.all(r.theta >= ik.kin.lower) and np.all(r.theta <= ik.kin.upper)


def test_waypoints_over_the_paper_keep_the_face_clear_of_it():
    """A feed-forward waypoint lands lower on a real body than on the design model: over the paper (within 150 mm of
    its centre) every waypoint keeps the design-model face `WAYPOINT_CLEARANCE_M` above it."""
    c = SceneConfig()
    ik = StampIK(c.stamp_face_center_hand)
    over = 0
    for deg in WAYPOINTS_DEG:
        p = ik.face_pose(np.deg2rad(deg))[0]
        if np.linalg.norm(p[:2] - np.asarray(c.paper_center)) < 0.15:
            over += 1
            assert p[2] - PAPER_Z >= approach.WAYPOINT_CLEARANCE_M, deg
    assert over >= 1  # the last waypoint is over the paper


def test_unreachable_target_is_a_clear_error():
    ik = StampIK(SceneConfig().stamp_face_center_hand)
    with pytest.raises(UnreachableTargetError, match="unreachable") as info:
        ik.solve(np.array([0.60, 0.0, -0.36]), np.zeros(5))
    assert isinstance(info.value, OlfcError)
    assert "600.0" in str(info.value)


@pytest.fixture(scope="module")
def scene_arm():
    scene_cfg = SceneConfig(width=640, height=480)
    arm = SimulatedArm(SimArmConfig(body_seed=0), seed=0, extend=StampScene(scene_cfg).extend)
    geo = GeometricModel().with_zero_offset(arm.zero_posture_lengths())
    return arm, geo, scene_cfg


class _CountingArm:
    """Forwards to the arm and counts commands."""

    def __init__(self, arm):
        self._arm, self.commands = arm, 0

    def command(self, length_ref, duration=3.0, settle=True):
        self.commands += 1
        return self._arm.command(length_ref, duration, settle)

    def __getattr__(self, name):
        return getattr(self._arm, name)


class _ScriptedSource:
    """Joint-sensor source whose frames are 'not observed' where `hidden(i)` is True; logs commands per frame."""

    def __init__(self, ik, counter, hidden):
        self.inner, self.counter, self.hidden, self.log = JointSensorSource(ik), counter, hidden, []

    def measure(self, state):
        i = len(self.log)
        self.log.append((self.hidden(i), self.counter.commands))
        if self.hidden(i):
            return Measurement(None, "not observed: hand board hidden", None, occluded=True)
        return self.inner.measure(state)


class _StepController:
    """A stand-in feedback controller: geometric step toward θ_ref (records the θ_ref of every call)."""

    def __init__(self, geo):
        self.geo, self.calls, self.targets = geo, 0, []

    def reset(self):
        pass

    def delta_length(self, state, theta_ref):
        self.calls += 1
        self.targets.append(np.asarray(theta_ref, float).copy())
        return 0.5 * (self.geo.lengths(theta_ref) - self.geo.lengths(state.theta))


def _band_edge(geo):
    """The task's controller: band-edge feedback (nothing learned yet) with the task's co-contraction."""
    from olfc.control.band_edge import BandEdgeController
    from olfc.statics import LearnedStatics
    from stamp_task.task_config import TaskConfig
    from stamp_task.task_setup import with_co_contraction

    return with_co_contraction(BandEdgeController(LearnedStatics(geo)), TaskConfig().co_contraction_n)


def _config(**sections) -> RoutineConfig:
    """RoutineConfig with `section={field: value}` overrides (relief off unless asked: every command is then one the
    routine chose)."""
    base = RoutineConfig()
    sections.setdefault("guard", {"relief_tension_N": 1e9})
    return dataclasses.replace(
        base, **{name: dataclasses.replace(getattr(base, name), **values) for name, values in sections.items()}
    )


def _routine(arm, geo, scene_cfg, source, controller, cfg, observer=None):
    ik = StampIK(scene_cfg.stamp_face_center_hand)
    t = stamp_targets(_marker(0.31, 0.0, PAPER_Z + 0.001))  # the desk marker's plate is 1 mm thick
    return StampRoutine(arm, geo, controller, source, ik, t, cfg, observer=observer)


def test_hold_on_missing_observation_issues_no_command(scene_arm):
    arm, geo, scene_cfg = scene_arm
    arm.reset()
    counter = _CountingArm(arm)
    ik = StampIK(scene_cfg.stamp_face_center_hand)
    source = _ScriptedSource(ik, counter, hidden=lambda i: True)
    ctrl = _StepController(geo)
    cfg = _config(approach={"max_steps": 3}, vision={"max_holds": 4, "recover_hidden": 100}, guard={})
    result = _routine(counter, geo, scene_cfg, source, ctrl, cfg).run(waypoints=False)
    assert result.aborted and "no valid estimate" in result.abort_reason
    assert ctrl.calls == 0  # no feedback command was computed
    assert all(not s.commanded and s.reason.startswith("hold") for s in result.steps)
    # the abort relaxes only by lengthening (no tension above the relief level was present): no motion command
    assert counter.commands == 0 and result.body_use.commands == 0


def test_hold_then_continue_with_alternating_frames(scene_arm):
    arm, geo, scene_cfg = scene_arm
    arm.reset()
    counter = _CountingArm(arm)
    ik = StampIK(scene_cfg.stamp_face_center_hand)
    source = _ScriptedSource(ik, counter, hidden=lambda i: i % 2 == 1)
    ctrl = _StepController(geo)
    cfg = _config(approach={"max_steps": 4}, descent={"max_steps": 3}, press={"rock_cycles": 0})
    result = _routine(counter, geo, scene_cfg, source, ctrl, cfg).run()
    assert not result.aborted
    held = [s for s in result.steps if s.phase == "approach" and not s.commanded and s.reason.startswith("hold")]
    assert held, "some approach steps must have been held"
    # between a hidden frame and the next measurement no command was sent (up to the touchdown: the lift-off after
    # the press servoes tensions between its frames)
    n_feedback = sum(1 for s in result.steps if s.phase in ("approach", "descend", "touchdown"))
    assert n_feedback < len(source.log)
    for i in range(n_feedback - 1):
        hidden, n_cmd = source.log[i]
        if hidden:
            assert source.log[i + 1][1] == n_cmd


class _RejectingSource:
    """Joint-sensor source whose frames at the pose after command number `bad` are seen but rejected (as a
    view that fails the estimator's checks would be); logs (valid, l_ref) per frame."""

    def __init__(self, ik, counter, bad):
        self.inner, self.counter, self.bad, self.log = JointSensorSource(ik), counter, bad, []

    def measure(self, state):
        m = self.inner.measure(state)
        rejected = self.counter.commands == self.bad
        self.log.append((not rejected, state.length_ref.copy()))
        if rejected:
            return Measurement(None, "IK residual 20.0 mm / 3.00 deg", m.x_face)
        return m


def test_a_view_rejected_at_rest_moves_back_to_the_last_valid_pose(scene_arm):
    arm, geo, scene_cfg = scene_arm
    arm.reset()
    counter = _CountingArm(arm)
    ik = StampIK(scene_cfg.stamp_face_center_hand)
    source = _RejectingSource(ik, counter, bad=2)  # the pose after the 2nd feedback command is rejected
    cfg = _config(
        approach={"max_steps": 4},
        descent={"max_steps": 1},
        press={"rock_cycles": 0},
        vision={"recover_rejected": 2, "max_holds": 5},
    )
    result = _routine(counter, geo, scene_cfg, source, _StepController(geo), cfg).run(waypoints=False)
    assert not result.aborted
    assert result.recoveries == 1
    valid = [i for i, (ok, _) in enumerate(source.log) if ok]
    first_bad = next(i for i, (ok, _) in enumerate(source.log) if not ok)
    assert not source.log[first_bad + 1][0]  # the same view is rejected again at rest: a hold, no command
    np.testing.assert_array_equal(source.log[first_bad][1], source.log[first_bad + 1][1])
    # then the arm returns to the lengths of the last valid frame, where the estimate is valid again
    last_valid = max(i for i in valid if i < first_bad)
    np.testing.assert_allclose(source.log[first_bad + 2][1], source.log[last_valid][1], atol=1e-9)
    assert source.log[first_bad + 2][0]


def test_the_phases_run_in_order_and_every_free_space_command_is_a_controller_step(scene_arm):
    """Waypoints, approach, descent, touchdown, press, lift, in that order; from x_ref down to the touchdown every
    command is a step of the controller (relief off), toward the IK of a target on the vertical through x_place; the
    body time and the command count of the run are the body clock's and the body's."""
    from stamp_task.sim_side import SimulationObserver

    arm, geo, scene_cfg = scene_arm
    arm.reset()
    counter = _CountingArm(arm)
    ik = StampIK(scene_cfg.stamp_face_center_hand)
    source = _ScriptedSource(ik, counter, hidden=lambda i: False)
    ctrl = _StepController(geo)
    cfg = _config(approach={"max_steps": 3}, press={"rock_cycles": 0})
    t = stamp_targets(_marker(0.31, 0.0, PAPER_Z + 0.001))
    observer = SimulationObserver(arm, t.x_place)
    routine = _routine(counter, geo, scene_cfg, source, ctrl, cfg, observer)
    t0 = arm.state().time
    result = routine.run()
    assert not result.aborted
    order = [p for p in result.phases if p != "lift_off"]
    assert order[:3] == ["waypoints", "approach", "descent"] and order[-3:] == ["touchdown", "press", "lift"]
    free = [s for s in result.steps if s.phase in ("approach", "descend", "touchdown") and s.commanded]
    lift_steps = [s for s in result.steps if s.phase == "lift" and s.reason.startswith("up to")]
    assert ctrl.calls == len(free) + len(lift_steps) > 0
    for theta in ctrl.targets[len([s for s in free if s.phase == "approach"]) :]:
        face, _axis = ik.face_pose(theta)
        assert np.linalg.norm((face - t.x_place)[:2]) < cfg.outer.max_shift_m + 1e-6  # x_place, moved by the loop
    assert result.body_use.commands == counter.commands
    assert result.body_use.body_time_s == pytest.approx(arm.state().time - t0)
    assert observer.imprint().samples == 2  # one per press command (force alone, twice: no rocking)


def test_a_missed_touchdown_is_lifted_counted_and_placed_again(scene_arm):
    """A touchdown whose measured face is more than `touchdown.tolerance_m` from x_place is not pressed: it is
    lifted off the paper (tensions), counted, and placed again from the hover; then the routine presses."""
    arm, geo, scene_cfg = scene_arm
    arm.reset()
    ik = StampIK(scene_cfg.stamp_face_center_hand)
    inner = JointSensorSource(ik)
    cfg = _config(approach={"max_steps": 3}, press={"rock_cycles": 0}, touchdown={"max_misses": 1})
    routine = _routine(arm, geo, scene_cfg, inner, _band_edge(geo), cfg)
    bad = []

    class _OffOnThePaper:
        def reset(self):
            pass

        def measure(self, state):
            m = inner.measure(state)
            height = None if m.x_face is None else m.x_face[2] - routine.targets.x_place[2]
            # Read as on the paper 6 mm from x_place: the first two frames this low (the descent ends at the first,
            # the touchdown judges the contact at the next when the first came during the descent).
            if len(bad) < 2 and height is not None and height <= 0.003:
                bad.append(True)
                return dataclasses.replace(m, x_face=routine.targets.x_place + np.array([0.006, 0.0, 0.0]))
            return m

    routine.source = _OffOnThePaper()
    result = routine.run()
    assert not result.aborted and bad, result.contact_reason
    assert result.touchdown_misses == 1
    i = result.phases.index("lift_off")
    assert result.phases[i - 1] == "touchdown" and result.phases[i + 1] == "descent"
    assert result.phases[-2:] == ["press", "lift"]
    assert any("missed" in s.reason for s in result.steps if s.phase == "touchdown")


def _onto_the_paper(arm, geo, scene_cfg, cfg):
    """A routine on body 0 with the arm commanded (design model, plain) from the waypoints down in 3 mm steps until the
    face touches the paper; returns (routine, run context, observer)."""
    from stamp_task.routine import approach
    from stamp_task.sim_side import SimulationObserver

    arm.reset()
    ik = StampIK(scene_cfg.stamp_face_center_hand)
    t = stamp_targets(_marker(0.31, 0.0, PAPER_Z + 0.001))
    observer = SimulationObserver(arm, t.x_place)
    routine = _routine(arm, geo, scene_cfg, JointSensorSource(ik), _StepController(geo), cfg, observer)
    run = routine.new_run()
    approach.reach_waypoints(run)
    theta = ik.solve(t.x_place + np.array([0.0, 0.0, 0.02]), np.deg2rad(WAYPOINTS_DEG[-1])).theta
    for dz in np.arange(0.02, -0.04, -0.003):
        theta = ik.solve(t.x_place + np.array([0.0, 0.0, dz]), theta).theta
        run.execute(geo.motor_lengths(theta) - run.state.length_ref, free_space=False)
        if observer.recorder.contact_force() > 0:
            break
    run.measure()
    return routine, run, observer


@pytest.mark.parametrize("mode", ["force", "rotation"])
def test_both_presses_push_on_the_paper(scene_arm, mode):
    """In contact, the force press adds `force_N` of push and rocks with a moment while the face stays where it
    touched (≤ 1 mm); the paper's rotation press pushes too but its model error moves the arm over the paper
    (measured here)."""
    arm, geo, scene_cfg = scene_arm
    _, run, observer = _onto_the_paper(arm, geo, scene_cfg, _config(press={"mode": mode}))
    touch = observer.recorder.sample()
    assert touch.total_force > 0  # on the paper
    p0 = observer.true_face()[0]
    path = []
    arm.tick_observers.append(lambda: path.append(observer.true_face()[0]))
    try:
        press.press(run, observer)
    finally:
        arm.tick_observers.pop()
    slide = max(float(np.linalg.norm((p - p0)[:2])) for p in path)
    pressed = observer.recorder.samples[1:]
    assert len(pressed) == 6 and max(s.total_force for s in pressed) >= 10.0
    if mode == "force":
        assert slide <= 0.001, slide
        assert all(s.total_force > 0 for s in pressed)
    else:
        assert slide > 0.001, slide


def test_the_press_is_released_and_lifted_off_by_tensions(scene_arm):
    """After the force press, the release (the press force ramped to zero by the tension servo) and the lift-off
    (an upward face force until vision sees the face clear) take the face off the paper; while it still touches,
    the face stays where it printed (≤ 1 mm)."""
    arm, geo, scene_cfg = scene_arm
    _, run, observer = _onto_the_paper(arm, geo, scene_cfg, _config())
    press.press(run, observer)
    p0 = observer.true_face()[0]
    path = []  # true face [m] while the face touches the paper
    arm.tick_observers.append(
        lambda: path.append(observer.true_face()[0]) if observer.recorder.contact_force() > 0 else None
    )
    try:
        lift.release(run)
        assert observer.recorder.contact_force() > 0  # zero press force: still resting on the paper
        lift.lift_off(run, base=run.tension_contact)
    finally:
        arm.tick_observers.pop()
    assert observer.recorder.contact_force() == 0  # off the paper
    assert observer.true_face()[0][2] > run.targets.x_place[2]
    assert max(float(np.linalg.norm((p - p0)[:2])) for p in path) <= 0.001
    assert next(s.reason for s in run.result.steps if s.phase == "lift") == "release the press"


def test_config_sections_check_their_values():
    with pytest.raises(OlfcError, match=r"press\.mode"):
        rc.PressConfig(mode="hammer")
    with pytest.raises(OlfcError, match="hover_height_m"):
        rc.DescentConfig(hover_height_m=0.0)
    with pytest.raises(OlfcError, match="step_m"):
        rc.TouchdownConfig(step_m=0.0)
    with pytest.raises(OlfcError, match=">= 0"):
        rc.LiftConfig(lift_force_N=-1.0)
    with pytest.raises(OlfcError, match="command_s"):
        RoutineConfig(command_s=0.0)


def test_short_end_to_end(tmp_path):
    from stamp_task.cli import task_main
    from stamp_task.task_config import TaskConfig
    from stamp_task.task_run import run_task

    # 1280 x 960: at 640 x 480 the board is too small at the last waypoint's rest for a valid estimate
    cfg = TaskConfig(episodes=1, trials=2, approach_steps=3, descend_max_steps=4, occlude_fraction=0.2, saved_frames=2)
    m = run_task(cfg, tmp_path / "run", progress=False)
    saved = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert set(saved["provenance"]["packages"]) == {"numpy", "mujoco", "pin", "opencv", "torch", "pink", "daqp"}
    for key in ("before", "after"):
        run = saved[key]
        curve = run["position_error_mm"]
        assert 1 <= len(curve) <= cfg.approach_steps + 1
        assert all(v is None or v >= 0 for v in curve)
        assert run["body_time_s"] > 0 and run["commands"] > 0 and run["stray_contact_s"] >= 0
        assert run["phases"][0] == "waypoints"
    assert saved["learning"]["body_time_s"] > 0 and saved["learning"]["body_commands"] > 0
    assert saved["config"]["variant"] == "band_edge" and saved["config"]["dither_deg"] == 0.0  # plain commands
    assert saved["dither"] is None
    assert saved["routine_config"]["press"]["mode"] == "force"
    steps = saved["after"]["steps"]
    pressed = max(i for i, s in enumerate(steps) if s["phase"] == "press")  # a missed touchdown lifts before it
    lift_steps = [s["reason"] for s in steps[pressed + 1 :] if s["phase"] == "lift"]
    assert lift_steps[0] == "release the press" and lift_steps[-1] == "up to 50 mm", lift_steps
    assert saved["config"]["stamp_gimbal"] == 0.3  # the self-aligning mount is the default
    assert saved["frames"]["occluded"] > 0
    assert (tmp_path / "run" / "error_per_step.png").exists() and (tmp_path / "run" / "imprint_map.png").exists()
    assert m["runtime_s"] > 0
    # bad input: one-line error, exit 2
    assert task_main(["--out", str(tmp_path / "bad"), "--occlude-fraction", "1.5"]) == 2
    assert task_main(["--out", str(tmp_path / "bad"), "--dither-deg", "-1"]) == 2
    assert task_main(["--out", str(tmp_path / "bad"), "--stamp-gimbal", "-1"]) == 2
    assert task_main(["--out", str(tmp_path / "bad"), "--press-force", "100"]) == 2


def test_imprint_recorder_sees_no_contact_in_the_air(scene_arm):
    arm, _, _ = scene_arm
    arm.reset()
    rec = ImprintRecorder(arm.model, arm.data, np.eye(4))
    rec.sample()
    r = rec.result(np.array([0.26, 0.0, PAPER_Z]))
    assert r.coverage == 0.0 and r.peak_force == 0.0 and r.center_error is None
    assert r.touched.size == 69


def test_imprint_goal_needs_the_centre_and_a_firm_full_face_press():
    import dataclasses

    from stamp_task.imprint import ImprintResult

    n = 69
    base = ImprintResult(
        np.zeros(3), 0.0015, 0.0015, 20.0, 15.0, 0.6, np.ones(n, bool), np.ones(n), np.zeros((n, 2)), 6, 6, None, 0.001
    )
    assert base.goal_met and base.to_metrics()["goal_met"] is True
    assert not dataclasses.replace(base, coverage=0.03).goal_met  # an edge print
    assert not dataclasses.replace(base, peak_force=5.0).goal_met  # not firm
    assert not dataclasses.replace(base, center_error=0.0025).goal_met
    assert not dataclasses.replace(base, center=None, center_error=None).goal_met
    assert not dataclasses.replace(base, smear=0.015).goal_met  # slid over the paper: its mean may still be close
    assert base.to_metrics()["goal"] == {
        "center_error_mm": 2.0,
        "min_coverage": 0.5,
        "min_peak_force_N": 10.0,
        "max_smear_mm": 2.0,
    }


def test_imprint_smear_is_how_far_one_sphere_moved_between_samples(scene_arm):
    """Two samples in which sphere 0 touched 5 mm apart (and sphere 1 once): smear 5 mm; the centre is the mean of
    the spheres' mean contact points."""
    from calibration.transforms import invert
    from stamp_task.imprint import ImprintSample
    from stamp_task.truth import true_T_world_body as _T_world_body

    arm, _, _ = scene_arm
    rec = ImprintRecorder(arm.model, arm.data, invert(_T_world_body(arm.model, arm.data)))
    n = rec.sphere_ids.size
    x_place = np.array([0.26, 0.0, PAPER_Z])
    for dx, both in ((0.0, True), (0.005, False)):
        force, pos = np.zeros(n), np.full((n, 3), np.nan)
        force[0], pos[0] = 10.0, x_place + np.array([dx, 0.0, 0.0])
        if both:
            force[1], pos[1] = 10.0, x_place + np.array([0.0, 0.003, 0.0])
        rec.samples.append(ImprintSample(float(force.sum()), force, pos))
    r = rec.result(x_place)
    assert r.smear == pytest.approx(0.005) and r.to_metrics()["smear_mm"] == pytest.approx(5.0)
    np.testing.assert_allclose(r.center[:2], x_place[:2] + np.array([0.00125, 0.0015]))
    assert ImprintRecorder(arm.model, arm.data, rec.T_body_world).result(x_place).smear is None  # no samples
    assert r.lift_drag is None and r.to_metrics()["lift_drag_mm"] is None  # the lift was not watched
    # a lift that drags sphere 1 by 8 mm from its print smears the print: smear and lift_drag count it
    rec.lift_points.append((1, x_place[:2] + np.array([0.008, 0.003])))
    r = rec.result(x_place)
    assert r.lift_drag == pytest.approx(0.008) and r.smear == pytest.approx(0.008)
    np.testing.assert_allclose(r.center[:2], x_place[:2] + np.array([0.00125, 0.0015]))  # the centre: press only


def test_stray_marks_are_the_face_paper_contacts_while_watched(scene_arm):
    from calibration.transforms import invert
    from olfc.control.dither import DitherConfig, DitheredBody
    from stamp_task.truth import true_T_world_body as _T_world_body

    arm, geo, scene_cfg = scene_arm
    arm.reset()
    body = DitheredBody(arm, geo, DitherConfig(cycles=6), theta_hint=np.deg2rad(WAYPOINTS_DEG[-1]))
    ik = StampIK(scene_cfg.stamp_face_center_hand)
    x_place = np.array([0.26, 0.0, PAPER_Z])
    rec = ImprintRecorder(arm.model, arm.data, invert(_T_world_body(arm.model, arm.data)))
    assert rec.result(x_place).stray is None  # not watched: unknown, not zero
    rec.watch(body, x_place, dithering=lambda: True)  # through the wrapper: it forwards tick_observers
    for deg in WAYPOINTS_DEG:
        body.command(geo.motor_lengths(np.deg2rad(deg)))
    theta = ik.solve(x_place + np.array([0.0, 0.0, 0.03]), np.deg2rad(WAYPOINTS_DEG[-1])).theta
    body.command(geo.motor_lengths(theta))  # 30 mm above the paper
    air = rec.stray_marks()
    assert air.contact_s == 0.0 and air.max_distance is None and air.peak_force == 0.0
    body.command(geo.motor_lengths(ik.solve(x_place - np.array([0.0, 0.0, 0.01]), theta).theta))  # into the paper
    rec.unwatch()
    s = rec.stray_marks()
    assert s.contact_s > 0 and s.peak_force > 0 and s.dither_contact_s == s.contact_s
    assert s.max_distance is not None and s.max_distance < 0.1
    assert np.linalg.norm(s.farthest_xy - x_place[:2]) == pytest.approx(s.max_distance)
    assert not arm.tick_observers  # detached
    body.command(geo.motor_lengths(theta))
    assert rec.stray_marks().contact_s == s.contact_s  # detached: nothing counted after unwatch()
    assert rec.result(x_place).to_metrics()["stray_marks"]["contact_s"] == s.contact_s
    # the face pressed straight down at 10 mm below a point 30 mm off x_place: all of it is stray (> 3 mm)
    assert s.far_contact_s == pytest.approx(s.contact_s) and s.far_max_distance > 0.003


def test_run_task_pins_torch_to_one_thread_and_restores_it(monkeypatch, tmp_path):
    import torch

    import stamp_task.task_run as task_run
    from stamp_task.task_config import TaskConfig

    seen = []
    monkeypatch.setattr(task_run, "_run_task", lambda *a: seen.append(torch.get_num_threads()) or {"ok": True})
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        assert task_run.run_task(TaskConfig(), tmp_path) == {"ok": True}
        assert seen == [1] and torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


def test_face_jacobian_matches_finite_differences():
    ik = StampIK(SceneConfig().stamp_face_center_hand)
    theta = np.deg2rad([40.0, -5.0, -30.0, -110.0, 35.0])
    fd = np.array([(ik.face_pose(theta + 1e-6 * e)[0] - ik.face_pose(theta - 1e-6 * e)[0]) / 2e-6 for e in np.eye(5)]).T
    np.testing.assert_allclose(ik.face_jacobians(theta)[0], fd, atol=1e-7)  # ∂p/∂θ of the face centre
