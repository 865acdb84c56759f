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
from stamp_task.routine import WAYPOINTS_DEG, JointSensorSource, Measurement, RoutineConfig, StampRoutine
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
    """A stand-in feedback controller: geometric step toward θ_ref (records calls)."""

    def __init__(self, geo):
        self.geo, self.calls = geo, 0

    def reset(self):
        pass

    def delta_length(self, state, theta_ref):
        self.calls += 1
        return 0.5 * (self.geo.lengths(theta_ref) - self.geo.lengths(state.theta))


def _dithered_scene(scene_arm, body_cls):
    """The reset scene arm behind a command counter, wrapped in `body_cls` (a DitheredBody, 2 cycles), with the stamp
    IK and a joint-sensor source that sees every frame: (body, ik, source)."""
    from olfc.control.dither import DitherConfig

    arm, geo, scene_cfg = scene_arm
    arm.reset()
    counter = _CountingArm(arm)
    ik = StampIK(scene_cfg.stamp_face_center_hand)
    return body_cls(counter, geo, DitherConfig(cycles=2)), ik, _ScriptedSource(ik, counter, hidden=lambda i: False)


def _routine(arm, geo, scene_cfg, source, controller, cfg):
    ik = StampIK(scene_cfg.stamp_face_center_hand)
    t = stamp_targets(_marker(0.31, 0.0, PAPER_Z + 0.001))  # the desk marker's plate is 1 mm thick
    return StampRoutine(arm, geo, controller, source, ik, t, t.x_place, cfg)


def test_hold_on_missing_observation_issues_no_command(scene_arm):
    arm, geo, scene_cfg = scene_arm
    arm.reset()
    counter = _CountingArm(arm)
    ik = StampIK(scene_cfg.stamp_face_center_hand)
    source = _ScriptedSource(ik, counter, hidden=lambda i: True)
    ctrl = _StepController(geo)
    cfg = RoutineConfig(approach_steps=3, max_holds=4, recover_hidden=100)  # no recovery move: holds only
    result = _routine(counter, geo, scene_cfg, source, ctrl, cfg).run(waypoints=False)
    assert result.aborted and "no valid estimate" in result.abort_reason
    assert ctrl.calls == 0  # no feedback command was computed
    assert all(not s.commanded and s.reason.startswith("hold") for s in result.steps)
    # the abort relaxes only by lengthening (no tension above the relief level was present): no motion command
    assert counter.commands == 0


def test_hold_then_continue_with_alternating_frames(scene_arm):
    arm, geo, scene_cfg = scene_arm
    arm.reset()
    counter = _CountingArm(arm)
    ik = StampIK(scene_cfg.stamp_face_center_hand)
    source = _ScriptedSource(ik, counter, hidden=lambda i: i % 2 == 1)
    ctrl = _StepController(geo)
    cfg = RoutineConfig(approach_steps=4, descend_max_steps=2, rock_cycles=0)
    routine = _routine(counter, geo, scene_cfg, source, ctrl, cfg)
    result = routine.run()
    assert not result.aborted
    approach = [s for s in result.steps if s.phase == "approach"]
    held = [s for s in approach if not s.commanded and s.reason.startswith("hold")]
    assert held, "some approach steps must have been held"
    # between a hidden frame and the next measurement no command was sent (in the approach and the descent; after
    # them the press and the lift-off send fixed commands without frames)
    n_feedback = sum(1 for s in result.steps if s.phase in ("approach", "descend"))
    assert n_feedback < len(source.log)
    for i in range(n_feedback - 1):
        hidden, n_cmd = source.log[i]
        if hidden:
            assert source.log[i + 1][1] == n_cmd
    feedback = [s for s in result.steps if s.phase in ("approach", "descend") or s.reason.startswith("up to")]
    assert ctrl.calls == sum(s.commanded for s in feedback)  # the lift's feedback steps too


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
    cfg = RoutineConfig(approach_steps=4, descend_max_steps=1, rock_cycles=0, recover_rejected=2, max_holds=5)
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
    from stamp_task.routine import _T_world_body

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
    rec._lift_points.append((1, x_place[:2] + np.array([0.008, 0.003])))
    r = rec.result(x_place)
    assert r.lift_drag == pytest.approx(0.008) and r.smear == pytest.approx(0.008)
    np.testing.assert_allclose(r.center[:2], x_place[:2] + np.array([0.00125, 0.0015]))  # the centre: press only


def test_stray_marks_are_the_face_paper_contacts_while_watched(scene_arm):
    from calibration.transforms import invert
    from olfc.control.dither import DitherConfig, DitheredBody
    from stamp_task.routine import _T_world_body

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
    assert rec._observe_tick not in arm.tick_observers
    body.command(geo.motor_lengths(theta))
    assert rec.stray_marks().contact_s == s.contact_s  # detached: nothing counted after unwatch()
    assert rec.result(x_place).to_metrics()["stray_marks"]["contact_s"] == s.contact_s


def test_run_task_pins_torch_to_one_thread_and_restores_it(monkeypatch, tmp_path):
    import torch

    import stamp_task.cli as cli

    seen = []
    monkeypatch.setattr(cli, "_run_task", lambda *a: seen.append(torch.get_num_threads()) or {"ok": True})
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        assert cli.run_task(cli.TaskConfig(), tmp_path) == {"ok": True}
        assert seen == [1] and torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


def test_short_end_to_end(tmp_path):
    from stamp_task.cli import TaskConfig, run_task, task_main

    cfg = TaskConfig(
        width=640,
        height=480,
        episodes=1,
        trials=2,
        approach_steps=4,
        descend_max_steps=4,
        occlude_fraction=0.3,
        saved_frames=2,
    )
    m = run_task(cfg, tmp_path / "run", progress=False)
    saved = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert set(saved["provenance"]["packages"]) == {"numpy", "mujoco", "pin", "opencv", "torch"}
    for key in ("before", "after"):
        curve = saved[key]["position_error_mm"]
        assert 1 <= len(curve) <= cfg.approach_steps + 1
        assert all(v is None or v >= 0 for v in curve)
    assert set(saved["imprint"]) >= {
        "center_error_mm",
        "peak_force_N",
        "coverage",
        "stray_marks",
        "smear_mm",
        "lift_contact_s",
        "lift_drag_mm",
    }
    assert saved["config"]["press"] == "force" and saved["routine_config"]["press_mode"] == "force"
    lift = [s["reason"] for s in saved["after"]["steps"] if s["phase"] == "lift"]
    assert lift[:2] == ["release the press (tensions)", "lift off: 30 N up"] and lift[-1] == "up to 50 mm", lift
    assert saved["config"]["stamp_gimbal"] == 0.3  # the self-aligning mount is the default
    assert saved["after"]["imprint"]["stray_marks"]["contact_s"] >= 0
    assert set(saved["after"]["imprint"]["stray_marks"]) == {
        "contact_s",
        "dither_contact_s",
        "max_distance_mm",
        "farthest_xy_mm",
        "peak_force_N",
    }
    assert saved["frames"]["occluded"] > 0
    assert (tmp_path / "run" / "error_per_step.png").exists() and (tmp_path / "run" / "imprint_map.png").exists()
    assert m["runtime_s"] > 0
    assert saved["dither"]["amplitude_deg"] == 10.0 and saved["dither"]["dithered_commands"] > 0
    # bad input: one-line error, exit 2
    assert task_main(["--out", str(tmp_path / "bad"), "--occlude-fraction", "1.5"]) == 2
    assert task_main(["--out", str(tmp_path / "bad"), "--dither-deg", "-1"]) == 2
    assert task_main(["--out", str(tmp_path / "bad"), "--stamp-gimbal", "-1"]) == 2
    assert task_main(["--out", str(tmp_path / "bad"), "--press-force", "100"]) == 2
    bad_configs = (
        {"press_mode": "push"},
        {"press_force": -1.0},
        {"lift_ramp": 0},
        {"release_steps": -1},
        {"touchdown_step": 0.0},
        {"near_dither_scale": -0.5},
    )
    for bad in (*bad_configs, {"near_dither": "x"}, {"upward_margin": -0.01}, {"touchdown_hover": 0.004}):
        with pytest.raises(OlfcError):
            RoutineConfig(**bad)
    from stamp_task.cli import FEEDBACK_NEAR_PAPER, TaskConfig

    with pytest.raises(OlfcError, match="near-paper"):
        TaskConfig(near_paper="none")
    earlier = RoutineConfig(**FEEDBACK_NEAR_PAPER)  # `--near-paper feedback`: the stop-8 settings
    assert not earlier.fine_placement and earlier.near_dither == "swing" and earlier.touchdown_hover == 0.0


@pytest.mark.parametrize("near_dither", ["upward", "swing"])
def test_descent_dither_moves_every_joint_then_keeps_off_the_paper_and_stops_at_it(scene_arm, near_dither):
    """Down to `contact_level` the dither moves every joint; from there to the hover above the paper it either moves
    every joint shifted upward ("upward": no half-cycle lowers the face, design model, first order) or swings the face
    only horizontally ("swing": no height or tilt change); the commands onto the paper and the press are plain."""
    from olfc.control.dither import DitheredBody

    class _SpyDither(DitheredBody):
        """Logs (enabled, scale, directions, theta_hint, bias, bias_direction) of every settled command."""

        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            self.log = []

        def command(self, length_ref, duration=3.0, settle=True):
            if settle:
                bias = None if self.bias is None else (self.bias.copy(), self.bias_direction.copy())
                self.log.append((self.enabled, self.scale, self.directions.copy(), self.theta_hint.copy(), bias))
            return super().command(length_ref, duration, settle)

    body, ik, source = _dithered_scene(scene_arm, _SpyDither)
    _, geo, scene_cfg = scene_arm
    # joint-space feedback at the final level, no hover step and a 1 mm contact margin: the fine placement, the
    # (dithered) hover or a low height reading at the final level may declare contact first, and then no plain command
    # follows (`test_the_fine_placement_takes_the_final_level`)
    # The full near-paper amplitude (`near_dither_scale` 1): in this scripted scene (joint sensors, a geometric step
    # controller) half of it put the face on the paper at the 10 mm level, where the descent then ends.
    cfg = RoutineConfig(
        approach_steps=2,
        descend_max_steps=16,
        contact_margin=0.001,
        rock_cycles=0,
        near_dither=near_dither,
        near_dither_scale=1.0,
        fine_placement=False,
        touchdown_hover=0.0,
    )
    routine = _routine(body, geo, scene_cfg, source, _StepController(geo), cfg)
    result = routine.run()
    assert not result.aborted
    active = [e for e in body.log if e[0] and e[1] > 0]
    every = [e for e in active if np.array_equal(e[2], np.eye(5)) and e[4] is None]
    near = [e for e in active if not np.array_equal(e[2], np.eye(5)) or e[4] is not None]
    approach_cmds = sum(1 for r in result.steps if r.phase == "approach" and r.commanded)
    # 5 waypoints + the approach commands, then at least the 40, 30 and 20 mm levels of the descent
    assert len(every) >= len(WAYPOINTS_DEG) + approach_cmds + 3, (len(every), approach_cmds)
    assert near, "no near-paper dither"
    for _, scale, d, theta, bias in near:
        J = ik.pose_jacobian(theta)
        if near_dither == "swing":
            assert bias is None
            moved = J @ d.T  # (5, 2): face x, y, z and axis x, y per unit swing
            assert np.allclose(moved[2:], 0.0, atol=1e-9)
            swing = cfg.level_swing / body.config.amplitude
            np.testing.assert_allclose(np.abs(moved[:2]), swing * np.eye(2), atol=1e-9)
        else:
            w, b = bias
            assert scale == cfg.near_dither_scale  # the near-paper amplitude (half the approach's by default)
            np.testing.assert_allclose(d, np.eye(5))
            np.testing.assert_allclose(J @ b, [0.0, 0.0, 1.0, 0.0, 0.0], atol=1e-9)  # the shift lifts the face only
            lowest = w * (J[2] @ b) - np.abs(J[2])  # per unit amplitude, the lower half-cycle of each joint [m/rad]
            assert (lowest >= cfg.upward_margin - 1e-9).all(), lowest
    reasons = [(round(r.height_true, 4), r.reason) for r in result.steps if r.phase == "descend"]
    assert any(on and sc == 0.0 for on, sc, _, _, _ in body.log), reasons  # onto the paper: plain
    assert any(not on for on, _, _, _, _ in body.log)  # press: off
    assert body.enabled and body.scale == 1.0 and np.array_equal(body.directions, np.eye(5))  # restored
    np.testing.assert_allclose(body.theta_hint, routine.theta_ref)


def test_the_fine_placement_takes_the_final_level(scene_arm, monkeypatch):
    """With the defaults the final level's commands and the hover are task-space steps of the fine placement (toward
    the level, then `touchdown_hover` above the paper), dithered ones teach its gain, and the routine still reaches
    contact and presses."""
    import stamp_task.routine as routine_module
    from olfc.control.dither import DitheredBody
    from stamp_task.placement import SecantPlacer

    calls = []

    class _SpyPlacer(SecantPlacer):
        def step(self, x_face, x_target, learn=True, gain=None):
            calls.append((float(x_target[2]), learn, gain))
            return super().step(x_face, x_target, learn, gain)

    monkeypatch.setattr(routine_module, "SecantPlacer", _SpyPlacer)
    body, _, source = _dithered_scene(scene_arm, DitheredBody)
    _, geo, scene_cfg = scene_arm
    # (no re-placement after an off-target touch: `test_an_off_target_touch_is_placed_again`; the full near-paper
    # amplitude, as in the dither test above)
    cfg = RoutineConfig(
        approach_steps=2, descend_max_steps=16, rock_cycles=0, touchdown_retries=0, near_dither_scale=1.0
    )
    routine = _routine(body, geo, scene_cfg, source, _StepController(geo), cfg)
    result = routine.run()
    assert not result.aborted and result.contact_step is not None, result.contact_reason
    heights = np.array([z for z, _, _ in calls]) - PAPER_Z
    assert len(calls) >= 2 and np.isclose(heights[0], cfg.final_level), heights
    assert all(learn for h, (_, learn, _) in zip(heights, calls, strict=True) if h > 1e-9)  # dithered: learn
    hover = [c for h, c in zip(heights, calls, strict=True) if np.isclose(h, cfg.touchdown_hover)]
    assert all(gain == 1.0 for _, _, gain in hover)  # the hover aims the whole way
    assert routine.placer.updates >= 1
    assert any(r.phase == "press" for r in result.steps)


def test_a_stall_high_above_the_paper_is_not_contact(scene_arm):
    """A vision face height that does not change (friction holding the arm) 20 mm above the paper is no contact:
    the descent goes on to its step limit; 1 mm above the paper it is contact (measured height)."""
    arm, geo, scene_cfg = scene_arm
    t = stamp_targets(_marker(0.31, 0.0, PAPER_Z + 0.001))

    class _FrozenView:
        def __init__(self, height):
            self.x_face = t.x_place + np.array([0.0, 0.0, height])

        def measure(self, state):
            return Measurement(np.deg2rad([50.0, -5.0, -25.0, -120.0, 30.0]), "", self.x_face.copy())

    for height, contact in ((0.020, None), (0.001, "measured face")):
        arm.reset()
        cfg = RoutineConfig(approach_steps=1, descend_max_steps=9, rock_cycles=0, relief_tension=1e9)
        result = _routine(arm, geo, scene_cfg, _FrozenView(height), _StepController(geo), cfg).run(waypoints=False)
        if contact is None:
            assert result.contact_step is None and "no contact" in result.contact_reason, result.contact_reason
            assert sum(1 for r in result.steps if r.phase == "descend") == cfg.descend_max_steps
        else:
            assert result.contact_step is not None and result.contact_reason.startswith(contact)
    with pytest.raises(OlfcError, match="final_level"):
        RoutineConfig(final_level=0.0)


@pytest.mark.parametrize(("offset_mm", "gain"), [(5.0, 0.5), (20.0, 1.0)])
def test_approach_takes_half_steps_near_the_target(scene_arm, offset_mm, gain):
    """Within `near_error` (vision) of x_ref the approach sends `near_gain` × the controller's Δl, beyond it all."""
    arm, geo, scene_cfg = scene_arm
    arm.reset()

    class _FixedView:
        def __init__(self, x_face):
            self.x_face = x_face

        def measure(self, state):
            return Measurement(np.deg2rad([50.0, -5.0, -25.0, -120.0, 30.0]), "", self.x_face)

    class _Recorder(_StepController):
        first = None

        def delta_length(self, state, theta_ref):
            d = super().delta_length(state, theta_ref)
            self.first = d if self.first is None else self.first
            return d

    class _FirstCommand(_CountingArm):
        def command(self, length_ref, duration=3.0, settle=True):
            if self.commands == 0:
                self.first = np.asarray(length_ref) - self._arm.state().length_ref
            return super().command(length_ref, duration, settle)

    t = stamp_targets(_marker(0.31, 0.0, PAPER_Z + 0.001))
    ctrl, body = _Recorder(geo), _FirstCommand(arm)
    source = _FixedView(t.x_ref + np.array([offset_mm * 1e-3, 0.0, 0.0]))
    cfg = RoutineConfig(approach_steps=1, descend_max_steps=1, rock_cycles=0, relief_tension=1e9)
    _routine(body, geo, scene_cfg, source, ctrl, cfg).run(waypoints=False)
    np.testing.assert_allclose(body.first, gain * ctrl.first, atol=1e-12)
    with pytest.raises(OlfcError, match="near_gain"):
        RoutineConfig(near_gain=0.0)


def test_face_jacobian_matches_finite_differences():
    ik = StampIK(SceneConfig().stamp_face_center_hand)
    theta = np.deg2rad([40.0, -5.0, -30.0, -110.0, 35.0])
    fd = np.array([(ik.face_pose(theta + 1e-6 * e)[0] - ik.face_pose(theta - 1e-6 * e)[0]) / 2e-6 for e in np.eye(5)]).T
    np.testing.assert_allclose(ik._face_and_jacobians(theta)[2], fd, atol=1e-7)  # ∂p/∂θ of the IK residual


def _onto_the_paper(arm, geo, scene_cfg, cfg):
    """A routine on body 0 and the arm commanded (design model, plain) from the waypoints down in 3 mm steps until the
    face touches the paper."""
    from stamp_task.routine import RoutineResult

    arm.reset()
    ik = StampIK(scene_cfg.stamp_face_center_hand)
    routine = _routine(arm, geo, scene_cfg, JointSensorSource(ik), _StepController(geo), cfg)
    result = RoutineResult()
    state = routine.reach_waypoints(arm.state(), result)
    x_place = routine.targets.x_place
    theta = ik.solve(x_place + np.array([0.0, 0.0, 0.02]), np.deg2rad(WAYPOINTS_DEG[-1])).theta
    for dz in np.arange(0.02, -0.04, -0.003):
        theta = ik.solve(x_place + np.array([0.0, 0.0, dz]), theta).theta
        state = arm.command(geo.motor_lengths(theta))
        if routine.recorder.contact_force() > 0:
            break
    return routine, state, result


@pytest.mark.parametrize("mode", ["force", "offset"])
def test_the_force_press_pushes_without_sliding(scene_arm, mode):
    """In contact, the force press adds `press_force` of push and rocks with a moment while the face stays where it
    touched (≤ 1 mm); the length-offset press, whose model error moves the arm, slides it further (measured here:
    the reason the force press is the default)."""
    arm, geo, scene_cfg = scene_arm
    routine, state, result = _onto_the_paper(arm, geo, scene_cfg, RoutineConfig(press_mode=mode))
    touch = routine.recorder.sample()
    assert touch.total_force > 0  # on the paper
    p0 = routine.true_face()
    path = []
    routine.arm.tick_observers.append(lambda: path.append(routine.true_face()))
    try:
        if mode == "force":
            routine._force_press(state, arm.true_theta(), result)
        else:
            th = routine.ik.solve(routine.targets.x_place, arm.true_theta()).theta
            routine._offset_press(state, state.length_ref.copy(), th, geo.motor_lengths(th), result)
    finally:
        routine.arm.tick_observers.pop()
    slide = max(float(np.linalg.norm((p - p0)[:2])) for p in path)
    press = routine.recorder.samples[1:]
    peak = max(s.total_force for s in press)
    if mode == "force":
        assert slide <= 0.001, slide
        assert peak >= 10.0 and peak > touch.total_force
        assert all(s.total_force > 0 for s in press)
    else:
        assert slide > 0.002, slide


@pytest.mark.parametrize("release_steps", [4, 0])
def test_the_press_is_released_and_lifted_off_by_tensions(scene_arm, release_steps):
    """After the force press, the release (the press force ramped to zero by the tension servo) and the lift-off
    (an upward face force) take the face off the paper; while it still touches, the face stays where it printed
    (≤ 1 mm). With `release_steps=0` the press is released by going back to the lengths at contact (the earlier
    release): the lift-off must still take the face off the paper."""
    arm, geo, scene_cfg = scene_arm
    cfg = RoutineConfig(release_steps=release_steps)
    routine, state, result = _onto_the_paper(arm, geo, scene_cfg, cfg)
    theta = arm.true_theta()
    l_contact, f_contact = state.length_ref.copy(), state.tension.copy()
    state = routine._force_press(state, theta, result)
    p0 = routine.true_face()
    path = []  # true face [m] while the face touches the paper
    routine.arm.tick_observers.append(
        lambda: path.append(routine.true_face()) if routine.recorder.contact_force() > 0 else None
    )
    try:
        if release_steps:
            state = routine._release_press(state, theta, f_contact, result)
            assert routine.recorder.contact_force() > 0  # zero press force: still resting on the paper
            state = routine._lift_off(state, theta, result, base=f_contact)
        else:
            _, state = routine._execute(state, l_contact - state.length_ref, result)
            state = routine._lift_off(state, theta, result)
    finally:
        routine.arm.tick_observers.pop()
    assert routine.recorder.contact_force() == 0  # off the paper
    assert routine.true_face()[2] > routine.targets.x_place[2]
    slide = max(float(np.linalg.norm((p - p0)[:2])) for p in path)
    if release_steps:
        assert slide <= 0.001, slide
        assert next(s.reason for s in result.steps if s.phase == "lift") == "release the press (tensions)"


@pytest.mark.parametrize("retries", [2, 0])
def test_an_off_target_touch_is_placed_again(scene_arm, retries):
    """A touchdown whose measured face is more than `touchdown_tol` from x_place is not pressed: the face goes back up
    (straight up to `contact_level`) and is placed again (at most `touchdown_retries` times), then the routine presses.
    Here the source reads the face 6 mm off in x at the first frame that reads it on the paper (within
    `contact_margin`); with retries off the routine presses there."""
    from olfc.control.dither import DitheredBody

    body, _, inner = _dithered_scene(scene_arm, DitheredBody)
    _, geo, scene_cfg = scene_arm
    # the full near-paper amplitude, as in the dither test above: with half of it this scene reaches the paper 37 mm
    # off and stuck, and the move up does not leave it
    cfg = RoutineConfig(approach_steps=2, rock_cycles=0, touchdown_retries=retries, near_dither_scale=1.0)
    routine = _routine(body, geo, scene_cfg, inner, _StepController(geo), cfg)
    bad = []

    class _OffOnThePaper:
        def measure(self, state):
            m = inner.measure(state)
            on_paper = m.x_face is not None and m.x_face[2] - routine.targets.x_place[2] <= cfg.contact_margin
            if not bad and on_paper:
                bad.append(len(inner.log))
                return dataclasses.replace(m, x_face=m.x_face + np.array([0.006, 0.0, 0.0]))
            return m

    routine.source = _OffOnThePaper()
    result = routine.run()
    assert not result.aborted and bad, result.contact_reason
    descend = [r for r in result.steps if r.phase == "descend"]
    again = [i for i, r in enumerate(descend) if "placed again" in r.reason]
    assert result.touchdown_retries == len(again) <= retries
    if retries:
        assert again, [r.reason for r in descend]
        for i in again:  # the face left the paper toward the final level, and the descent went on
            assert descend[i].commanded and i + 1 < len(descend)
            assert descend[i + 1].height_true > descend[i].height_true + 0.001
    else:
        assert "placed again" not in " ".join(r.reason for r in descend)
    assert any(r.phase == "press" for r in result.steps)
