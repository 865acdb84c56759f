"""Rendered scene (640x480): the hand board is seen at a working posture, and hidden → "not observed"."""

import numpy as np
import pytest

from calibration.files import Calibration, HandBoardSpec, MarkerSpec
from calibration.transforms import invert, rotation_about, rotation_angle, transform_errors
from olfc.geometric import GeometricModel
from olfc.protocol import command_posture
from olfc.sim import SimArmConfig, SimulatedArm
from stamp_task.estimation import JointEstimator, cold_starts, theta_from_lengths
from stamp_task.routine import WAYPOINTS_DEG
from stamp_task.scene import CAMERA_NAME, SceneConfig, StampScene
from stamp_task.truth import true_intrinsics, true_site_pose, true_T_body_camera, true_T_world_camera
from stamp_task.vision import MarkerTracker, SceneCamera

W, H = 640, 480
THETA = np.deg2rad([30.0, -20.0, 10.0, -90.0, 30.0])


def _true_calibration(arm, cfg: SceneConfig) -> Calibration:
    """The scene's exact calibration (ideal intrinsics at cfg's render size, true camera pose, design board)."""
    board = HandBoardSpec(cfg.hand_board_ids, cfg.hand_marker_size, tuple(map(tuple, cfg.hand_marker_centers)))
    return Calibration(
        true_intrinsics(arm.model, cfg.width, cfg.height),
        true_T_body_camera(arm.model, arm.data),
        MarkerSpec(cfg.dictionary, cfg.desk_marker_id, cfg.desk_marker_size, board),
        cfg.T_hand_board,
    )


def _setup(show_board: bool, width: int = W, height: int = H):
    cfg = SceneConfig(width=width, height=height, show_hand_board=show_board)
    arm = SimulatedArm(SimArmConfig(joint_sensors=False), seed=0, extend=StampScene(cfg).extend)
    geo = GeometricModel().with_zero_offset(arm.zero_posture_lengths())
    cal = _true_calibration(arm, cfg)
    state = command_posture(arm, geo, THETA)
    camera = SceneCamera(arm.model, CAMERA_NAME, width, height)
    image = camera.render(arm.data)
    camera.close()
    return arm, geo, cal, state, image


@pytest.fixture(scope="module")
def visible():
    return _setup(True)


def test_board_observed_and_pose_close_to_truth(visible):
    """At θ_cmd = (30, −20, 10, −90, 30)° the board is observed (prior: the truth turned by 10°, as a model
    prediction would be) and its pose is within 10 mm / 3° of the truth."""
    arm, _, cal, _, image = visible
    T_true = invert(true_T_world_camera(arm.model, arm.data)) @ true_site_pose(arm.model, arm.data)
    T_prior = T_true.copy()
    T_prior[:3, :3] = T_true[:3, :3] @ rotation_about("y", np.deg2rad(10.0))
    frame = MarkerTracker(cal).observe(image, T_prior)
    assert frame.board.observed, frame.board.reason
    dp, dr = transform_errors(frame.board.T_camera_board, T_true)
    assert dp < 0.010 and np.rad2deg(dr) < 3.0


def test_detected_board_corners_match_their_true_projections(visible):
    """At θ_cmd the hand board's detected marker corners sit on their true projections: mean offset < 0.15 px per
    axis, every corner < 0.3 px, markers within 0.06 px of their true size. AprilTag corners left in AprilTag's
    pixel convention are 0.4 px off; markers standing out of the board plane look 0.12 px larger."""
    import cv2

    from calibration.transforms import rvec_tvec

    arm, _, cal, _, image = visible
    rvec, tvec = rvec_tvec(invert(true_T_world_camera(arm.model, arm.data)) @ true_site_pose(arm.model, arm.data))
    corners = MarkerTracker(cal).detect(image)
    board = cal.markers.hand_board
    assert set(board.ids) <= corners.keys()
    offsets, growth = [], []
    for i in board.ids:
        true, _ = cv2.projectPoints(board.object_corners(i), rvec, tvec, cal.camera.matrix, cal.camera.dist)
        true = true.reshape(4, 2)
        offsets.append(corners[i] - true)
        centre = true.mean(axis=0)
        radial = np.linalg.norm(corners[i] - centre, axis=1) - np.linalg.norm(true - centre, axis=1)
        growth.append(np.sqrt(2.0) * radial.mean())  # change of the marker's side [px]
    offsets = np.array(offsets).reshape(-1, 2)
    assert np.all(np.abs(offsets.mean(axis=0)) < 0.15), offsets.mean(axis=0)
    assert np.abs(offsets).max() < 0.3 and abs(np.mean(growth)) < 0.06, (np.abs(offsets).max(), np.mean(growth))


@pytest.mark.parametrize("offset_m", [0.0, 0.03, 0.3])
def test_board_region_gives_the_full_frame_result(visible, offset_m):
    """With the prior board pose at the truth the board is found in a crop; with the prior 3 cm off (region cuts
    the board: searched again around it) or 30 cm off (region misses it: full-frame fallback) the result still is
    the board pose of a full-frame-only tracker, within 0.1 mm / 0.01°."""
    arm, _, cal, _, image = visible
    T_true = invert(true_T_world_camera(arm.model, arm.data)) @ true_site_pose(arm.model, arm.data)
    T_prior = T_true.copy()
    T_prior[:3, 3] += np.array([1.0, 0.0, 0.0]) * offset_m
    full = MarkerTracker(cal, region=None).observe(image, T_prior)
    tracker = MarkerTracker(cal)
    frame = tracker.observe(image, T_prior)
    assert full.board.observed and frame.board.observed, frame.board.reason
    assert frame.board.marker_ids == full.board.marker_ids
    dp, dr = transform_errors(frame.board.T_camera_board, full.board.T_camera_board)
    assert dp < 1e-4 and np.rad2deg(dr) < 0.01
    region = tracker.last_region
    if offset_m == 0.0:
        assert region is not None and (region.x1 - region.x0) * (region.y1 - region.y0) < 0.25 * W * H
    if offset_m == 0.3:
        assert region is None  # the region near the wrong prior held no board
    # the next frame searches around the board just found, even without a prior
    tracker.observe(image)
    assert tracker.last_region is not None


def test_warm_start_equals_cold_start(visible):
    """The muscle-length guess with the prior (truth + 4°) as an extra start equals the cold guess within 1e-4°,
    and the estimate with that prior equals the one without within 0.01° (both valid)."""
    arm, geo, cal, state, image = visible
    limits = arm.joint_limits
    prior = arm.true_theta() + np.deg2rad(4.0)
    cold = theta_from_lengths(geo, state.length, limits, tension=state.tension)
    warm = theta_from_lengths(geo, state.length, limits, tension=state.tension, extra_starts=prior)
    assert np.rad2deg(np.abs(warm - cold)).max() < 1e-4
    estimator = JointEstimator(MarkerTracker(cal), geo, limits)
    est_cold = estimator.estimate(image, state)
    estimator.tracker.T_camera_board_prev = None
    est_warm = estimator.estimate(image, state, theta_prior=prior)
    assert est_cold.valid and est_warm.valid, (est_cold.reason, est_warm.reason)
    assert np.rad2deg(np.abs(est_warm.theta - est_cold.theta)).max() < 0.01


def test_batched_guess_is_the_best_of_the_single_starts(visible):
    """The cold guess (three starts solved in one batch) equals one of the three starts run alone; the default
    design's starts are rest, the reference posture and deep elbow flexion."""
    arm, geo, _, state, _ = visible
    limits = arm.joint_limits
    starts = cold_starts(geo.design)
    np.testing.assert_allclose(np.rad2deg(starts), [[0, 0, 0, 0, 0], [30, -30, 30, -60, 30], [30, -30, 30, -100, 30]])
    singles = [theta_from_lengths(geo, state.length, limits, s, tension=state.tension) for s in starts]
    batched = theta_from_lengths(geo, state.length, limits, tension=state.tension)
    assert min(np.abs(batched - s).max() for s in singles) < 1e-9


def test_batched_guess_on_another_design():
    """On the two-joint planar_arm the cold starts have its size (deep flexion bends its elbow to -100°) and the
    guess recovers postures from their design muscle lengths within 1e-3°."""
    geo = GeometricModel("planar_arm")
    starts = cold_starts(geo.design)
    np.testing.assert_allclose(np.rad2deg(starts), [[0, 0], [-30, -60], [-30, -100]])
    for deg in ([-30.0, -60.0], [-50.0, -90.0], [-10.0, -35.0]):
        theta = np.deg2rad(deg)
        guess = theta_from_lengths(geo, geo.motor_lengths(theta), geo.design.joint_limits)
        assert np.rad2deg(np.abs(guess - theta)).max() < 1e-3, (deg, np.rad2deg(guess))


def test_estimate_close_to_truth():
    """Vision-only θ_est at that posture, rendered at 1280x960, is valid and within 3° of the true θ on every joint."""
    arm, geo, cal, state, image = _setup(True, 1280, 960)
    tracker = MarkerTracker(cal)
    est = JointEstimator(tracker, geo, arm.joint_limits).estimate(image, state)
    assert est.theta is not None, est.reason + str(est.frame.board)
    assert est.valid, est.reason
    assert np.rad2deg(np.abs(est.theta - arm.true_theta())).max() < 3.0


def test_hidden_board_is_not_observed():
    """With the hand board hidden the estimate is "not observed" (typed, invalid, no θ), not an exception."""
    arm, geo, cal, state, image = _setup(False)
    est = JointEstimator(MarkerTracker(cal), geo, arm.joint_limits).estimate(image, state)
    assert not est.frame.board.observed and est.theta is None and not est.valid
    assert "not observed" in est.reason


def test_board_position_precise_near_the_approach_pose():
    """Around the stamp approach pose (±6° per joint, 6 postures, 1280x960, true calibration) the hand-board
    position is within 2.5 mm of the truth in the median (AprilTag corner refinement; SUBPIX alone gave 3.4 mm
    median, 6.6 mm max on such postures) and no observed board is more than 4.5 mm off."""
    cfg = SceneConfig()
    arm = SimulatedArm(SimArmConfig(joint_sensors=False), seed=0, extend=StampScene(cfg).extend)
    geo = GeometricModel().with_zero_offset(arm.zero_posture_lengths())
    cal = _true_calibration(arm, cfg)
    camera = SceneCamera(arm.model, CAMERA_NAME, cfg.width, cfg.height)
    tracker = MarkerTracker(cal)
    rng = np.random.default_rng(1)
    approach = np.deg2rad([41.9, -5.1, -29.5, -110.1, 37.9])
    errors = []
    for _ in range(6):
        command_posture(arm, geo, approach + np.deg2rad(rng.uniform(-6.0, 6.0, 5)))
        tracker.T_camera_board_prev = None
        frame = tracker.observe(camera.render(arm.data))
        if frame.board.observed:
            T_true = invert(true_T_world_camera(arm.model, arm.data)) @ true_site_pose(arm.model, arm.data)
            errors.append(transform_errors(frame.board.T_camera_board, T_true)[0])
    camera.close()
    assert len(errors) >= 5
    assert np.median(errors) < 0.0025 and max(errors) < 0.0045, np.round(np.array(errors) * 1e3, 2)


def test_gimbal_mount_puts_the_face_on_two_spring_hinges():
    """With `stamp_gimbal_stiffness` the face spheres sit on a plate hinged to the hand (y and z, ±20°, the given
    stiffness); the springs hold it within 0.5° of the rigid orientation at the approach posture (no contact); the
    default scene has no such plate."""
    cfg = SceneConfig(width=64, height=48, stamp_gimbal_stiffness=0.3)
    arm = SimulatedArm(SimArmConfig(), seed=0, extend=StampScene(cfg).extend)
    m = arm.model
    plate, hand = m.body("stamp_face_plate").id, m.body("hand").id
    assert m.body_parentid[plate] == hand
    for name in ("stamp_gimbal_y", "stamp_gimbal_z"):
        j = m.joint(name)
        assert j.bodyid[0] == plate and m.jnt_stiffness[j.id] == pytest.approx(0.3)
        np.testing.assert_allclose(m.jnt_range[j.id], np.deg2rad([-20.0, 20.0]))
    faces = [i for i in range(m.ngeom) if m.geom(i).name.startswith("stamp_face_")]
    assert len(faces) == 69 and all(m.geom_bodyid[i] == plate for i in faces)
    geo = GeometricModel().with_zero_offset(arm.zero_posture_lengths())
    for deg in (*WAYPOINTS_DEG, (41.9, -5.1, -29.5, -110.1, 37.9)):  # over the desk to the approach pose
        command_posture(arm, geo, np.deg2rad(deg))
    assert arm.data.ncon == 0
    R = arm.data.xmat[hand].reshape(3, 3).T @ arm.data.xmat[plate].reshape(3, 3)
    assert np.rad2deg(rotation_angle(R)) < 0.5
    rigid = SimulatedArm(SimArmConfig(), seed=0, extend=StampScene(SceneConfig(width=64, height=48)).extend)
    with pytest.raises(KeyError):
        rigid.model.body("stamp_face_plate")
    with pytest.raises(ValueError, match="gimbal"):
        SceneConfig(stamp_gimbal_stiffness=-1.0)


def test_stamp_estimate_reports_the_frame_split(tmp_path):
    """`run_estimation` (2 postures, 640x480, true calibration) records render / detect / estimate ms (median and
    p95) and per frame; each frame's time is the sum of its three stages."""
    from calibration.files import save_calibration
    from stamp_task.estimate_cli import EstimateConfig, run_estimation

    cfg = SceneConfig(width=W, height=H)
    arm = SimulatedArm(SimArmConfig(joint_sensors=False), seed=0, extend=StampScene(cfg).extend)
    save_calibration(tmp_path / "cal.json", _true_calibration(arm, cfg))
    m = run_estimation(
        EstimateConfig(postures=2, width=W, height=H, saved_frames=0), tmp_path / "o", tmp_path / "cal.json", False
    )
    for stage in ("frame", "render", "detect", "estimate"):
        assert m[f"{stage}_ms_median"] > 0 and m[f"{stage}_ms_p95"] >= m[f"{stage}_ms_median"]
    assert 0.0 <= m["board_region_fraction"] <= 1.0
    for row in (r for r in m["frames"] if r["commanded"]):
        assert row["frame_ms"] == pytest.approx(row["render_ms"] + row["detect_ms"] + row["estimate_ms"])


def test_region_render_equals_the_full_render_crop():
    """`SceneCamera.render(data, region)` gives the full render's pixels of that region within one grey level, for
    a region in the middle and one on the image border; a region of another frame size is refused."""
    from stamp_task.board_region import PixelRegion
    from stamp_task.vision import VisionError

    arm, _, _, _, _ = _setup(True)
    camera = SceneCamera(arm.model, CAMERA_NAME, W, H)
    full = camera.render(arm.data)
    for region in (PixelRegion(200, 150, 330, 260, W, H), PixelRegion(0, 400, 90, 480, W, H)):
        crop = camera.render(arm.data, region)
        assert crop.shape == (region.y1 - region.y0, region.x1 - region.x0, 3)
        assert np.abs(crop.astype(int) - region.crop(full).astype(int)).max() <= 1
    with pytest.raises(VisionError, match="region"):
        camera.render(arm.data, PixelRegion(0, 0, 10, 10, 2 * W, 2 * H))
    camera.close()


@pytest.mark.parametrize("prior_offset_deg", [None, 40.0])
def test_estimate_from_region_capture_equals_the_full_frame_estimate(visible, prior_offset_deg):
    """`estimate_from` (capturing the board's search region, the whole frame only if needed) gives the θ_est of
    `estimate` on the whole frame within 0.01°: with the muscle-length guess as prior it captures only the region;
    with a prior 40° off on every joint the region misses the board and it captures the whole frame as well."""
    arm, geo, cal, state, image = visible
    camera = SceneCamera(arm.model, CAMERA_NAME, W, H)
    asked = []

    def capture(region):
        asked.append(region)
        return camera.render(arm.data, region)

    prior = None if prior_offset_deg is None else arm.true_theta() + np.deg2rad(prior_offset_deg)
    full = JointEstimator(MarkerTracker(cal), geo, arm.joint_limits).estimate(image, state, prior)
    est = JointEstimator(MarkerTracker(cal), geo, arm.joint_limits).estimate_from(capture, state, prior)
    camera.close()
    assert est.theta is not None and full.theta is not None, (est.reason, full.reason)
    assert est.valid == full.valid
    assert np.rad2deg(np.abs(est.theta - full.theta)).max() < 0.01
    assert est.render_s > 0.0
    if prior_offset_deg is None:
        assert len(asked) == 1 and asked[0] is not None
    else:
        assert asked[-1] is None
