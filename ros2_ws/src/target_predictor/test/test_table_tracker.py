"""Table-plane tracking: ego-motion removed, de/dt of the target's motion, prediction into both images."""
from dataclasses import replace

import numpy as np
import pytest

from ibvs_core.features import StereoFeatures
from scara_description.camera import PinholeCamera
from scara_description.joint_history import JointHistory
from scara_description.kinematics import ScaraKinematics
from scara_description.stereo_rig import StereoRig
from target_predictor.estimators import EstimatorSettings
from target_predictor.table_tracker import TableTracker

CAMERA = PinholeCamera(622.0, 622.0, 320.0, 241.0)
BASELINE = 0.06
KINEMATICS = ScaraKinematics()
FLANGE_TO_LEFT = StereoRig().flange_to_left
PERIOD = 1.0 / 30.0
PART_HEIGHT = 0.004
CORNERS = np.array([[-0.02, -0.02], [0.02, -0.02], [0.02, 0.02], [-0.02, 0.02]])


def joints(t):
    """A camera that keeps moving (all four joints), hovering over the part."""
    return np.array([0.2 + 0.05 * np.sin(0.7 * t), 1.5 + 0.04 * np.cos(0.5 * t), 0.05 + 0.01 * np.sin(t), 0.3 * t])


def camera_pose(q):
    return KINEMATICS.forward(q) @ FLANGE_TO_LEFT


def part_corners(t, speed):
    """The part's corners on the table (base frame), its centre on a circle."""
    angle = speed * t / 0.03
    centre = np.array([0.268 + 0.03 * np.cos(angle), 0.223 + 0.03 * np.sin(angle)])
    return np.column_stack([centre + CORNERS, np.full(4, PART_HEIGHT)])


def observe(points_base, base_t_camera):
    inverse = np.linalg.inv(base_t_camera)
    points = points_base @ inverse[:3, :3].T + inverse[:3, 3]
    left = CAMERA.project(points)
    right = CAMERA.project(points - [BASELINE, 0.0, 0.0])
    return StereoFeatures(np.arange(len(points)), np.ones(len(points), bool), left, right, points)


def test_camera_sees_the_part_in_this_synthetic_set_up():
    features = observe(part_corners(0.0, 0.02), camera_pose(joints(0.0)))
    assert ((features.left > 0) & (features.left < [640, 480])).all()
    assert (features.points[:, 2] > 0.05).all()


def run(estimator, speed, seconds=4.0):
    tracker = TableTracker(estimator, 4)
    for k in range(int(seconds / PERIOD)):
        t = k * PERIOD
        tracker.update(t, observe(part_corners(t, speed), camera_pose(joints(t))), camera_pose(joints(t)), CAMERA,
                       BASELINE)
    return tracker, t


@pytest.mark.parametrize("estimator", ["kf", "ekf", "rls"])
def test_a_still_part_seen_from_a_moving_camera_has_no_target_velocity(estimator):
    tracker, t = run(estimator, speed=0.0)
    pose = camera_pose(joints(t))
    prediction = tracker.predict(t + 0.1, pose, CAMERA, BASELINE, observe(part_corners(t, 0.0), pose))
    assert prediction.tracked.all()
    assert np.abs(prediction.velocity_left).max() < 0.5 and np.abs(prediction.velocity_right).max() < 0.5
    np.testing.assert_allclose(prediction.features.left, observe(part_corners(t, 0.0), pose).left, atol=0.2)


@pytest.mark.parametrize("estimator", ["kf", "ekf", "rls"])
def test_image_velocity_is_the_target_motion_with_the_camera_held_still(estimator):
    tracker, t = run(estimator, speed=0.02)
    lookahead = 0.05
    pose = camera_pose(joints(t + lookahead))
    prediction = tracker.predict(t + lookahead, pose, CAMERA, BASELINE, observe(part_corners(t, 0.02), pose))
    step = 1e-4
    ahead = observe(part_corners(t + lookahead + step, 0.02), pose)
    behind = observe(part_corners(t + lookahead - step, 0.02), pose)
    true_left = (ahead.left - behind.left) / (2 * step)
    true_right = (ahead.right - behind.right) / (2 * step)
    scale = np.abs(true_left).max()
    assert scale > 20.0
    tolerance = {"kf": 0.25, "ekf": 0.1, "rls": 0.3}[estimator]
    assert np.abs(prediction.velocity_left - true_left).max() < tolerance * scale
    assert np.abs(prediction.velocity_right - true_right).max() < tolerance * scale
    truth = observe(part_corners(t + lookahead, 0.02), pose)
    assert np.abs(prediction.features.left - truth.left).max() < 2.0
    assert np.abs(prediction.features.right - truth.right).max() < 2.0


def test_none_passes_the_measurement_through_and_unmeasured_features_are_not_tracked():
    tracker, t = run("none", speed=0.02)
    pose = camera_pose(joints(t))
    measured = observe(part_corners(t, 0.02), pose)
    prediction = tracker.predict(t + 0.1, pose, CAMERA, BASELINE, measured)
    np.testing.assert_array_equal(prediction.features.left, measured.left)
    assert not prediction.velocity_left.any()
    ekf, t = run("ekf", speed=0.02, seconds=1.0)
    late = ekf.predict(t + 1.0, pose, CAMERA, BASELINE, measured)
    assert not late.tracked.any() and not late.velocity_left.any()


def test_switching_the_estimator_restarts_the_tracks_and_counts_them():
    tracker, _ = run("kf", speed=0.02, seconds=0.5)
    tracker.configure("rls", tracker.settings)
    assert tracker.estimator == "rls" and tracker.reset_count == 4


def test_outliers_are_gated_out():
    tracker, t = run("kf", speed=0.02, seconds=2.0)
    pose = camera_pose(joints(t + PERIOD))
    wrong = observe(part_corners(t + PERIOD, 0.02) + [0.05, 0.0, 0.0], pose)
    report = tracker.update(t + PERIOD, wrong, pose, CAMERA, BASELINE)
    assert report.rejected == 4 and report.mean_nis > tracker.settings.gate and tracker.rejected_count == 4


def test_the_imm_reports_its_manoeuvre_probability_and_the_other_estimators_none():
    assert run("ekf", speed=0.02, seconds=0.5)[0].manoeuvre_probability is None
    assert TableTracker("imm", 4).manoeuvre_probability is None
    steady, t = run("imm", speed=0.02, seconds=2.0)
    calm = steady.manoeuvre_probability
    for k in range(1, 10):
        pose = camera_pose(joints(t + k * PERIOD))
        jolted = part_corners(t + k * PERIOD, 0.02) + [0.5 * 0.4 * (k * PERIOD) ** 2, 0.0, 0.0]
        steady.update(t + k * PERIOD, observe(jolted, pose), pose, CAMERA, BASELINE)
    assert 0.0 < calm < 0.5 < steady.manoeuvre_probability <= 1.0


@pytest.mark.parametrize("pixel_std", [0.45, 0.0])
def test_the_measurement_noise_follows_the_depth_unless_it_is_given_in_metres(pixel_std):
    settings = replace(EstimatorSettings(), pixel_std=pixel_std)
    stds = {}
    for quill in (0.0, 0.1):
        q = np.array([0.2, 1.5, quill, 0.3])
        pose = camera_pose(q)
        features = observe(part_corners(0.0, 0.0), pose)
        tracker = TableTracker("kf", 4, settings)
        tracker.update(0.0, features, pose, CAMERA, BASELINE)
        stds[float(np.median(features.points[:, 2]))] = tracker.predict(0.0, pose, CAMERA, BASELINE, features).sigma
    (near, near_std), (far, far_std) = sorted(stds.items())
    assert far > 1.5 * near
    if pixel_std:
        np.testing.assert_allclose(near_std / far_std, near / far, rtol=0.15)
        assert 0.3 * pixel_std * near / CAMERA.fx < near_std.min() < 3 * pixel_std * near / CAMERA.fx
    else:
        np.testing.assert_allclose([near_std, far_std], settings.measurement_std)


def test_joint_history_interpolates_and_extrapolates_a_little():
    history = JointHistory(horizon=1.0, max_extrapolation=0.1)
    assert history.at(0.0) is None
    history.add(0.0, np.zeros(4), np.ones(4))
    history.add(0.1, np.ones(4) * 0.1, np.ones(4))
    np.testing.assert_allclose(history.at(0.05), 0.05)
    np.testing.assert_allclose(history.at(0.15), 0.15)
    assert history.at(0.3) is None and history.at(-0.1) is None
    history.add(0.05, np.zeros(4), np.zeros(4))
    assert history.at(0.0) is None
    np.testing.assert_allclose(history.at(0.1), 0.0)
