"""Point, parallel-stereo and verged-stereo interaction matrices against finite differences (Eq. 5-24)."""
import numpy as np
import pytest

from finite_difference import camera_motion_jacobian
from ibvs_controller.interaction import (
    InvalidFeatureError,
    general_stereo_interaction_matrix,
    point_interaction_matrix,
    stereo_interaction_matrix,
)
from ibvs_core.errors import IbvsInputError
from scara_description.camera import PinholeCamera
from scara_description.stereo_rig import StereoRig
from scara_description.transforms import invert_transform

CAMERA = PinholeCamera(fx=622.0, fy=618.0, cx=320.0, cy=241.0)
RNG = np.random.default_rng(42)
POINTS = np.column_stack([RNG.uniform(-0.08, 0.08, (40, 2)), RNG.uniform(0.1, 0.45, 40)])


def in_frame(transform, points):
    inverse = invert_transform(transform)
    return points @ inverse[:3, :3].T + inverse[:3, 3]


def assert_close_relative(analytic, numeric):
    assert np.abs(analytic - numeric).max() <= 1e-6 * np.abs(analytic).max()


@pytest.mark.parametrize("point", POINTS)
def test_point_matrix_matches_finite_differences(point):
    u, v = CAMERA.project(point[None])[0]
    analytic = point_interaction_matrix(u, v, point[2], CAMERA.fx, CAMERA.fy, CAMERA.cx, CAMERA.cy)
    numeric = camera_motion_jacobian(lambda motion: CAMERA.project(in_frame(motion, point[None])))
    assert analytic.shape == (2, 6)
    assert_close_relative(analytic, numeric)


def test_point_matrix_stacks_points_in_order():
    pixels = CAMERA.project(POINTS[:3])
    stacked = point_interaction_matrix(pixels[:, 0], pixels[:, 1], POINTS[:3, 2], CAMERA.fx, CAMERA.fy,
                                       CAMERA.cx, CAMERA.cy)
    second = point_interaction_matrix(pixels[1, 0], pixels[1, 1], POINTS[1, 2], CAMERA.fx, CAMERA.fy,
                                      CAMERA.cx, CAMERA.cy)
    assert stacked.shape == (6, 6)
    np.testing.assert_array_equal(stacked[2:4], second)


def stereo_features(rig, points):
    def observe(motion):
        moved = in_frame(motion, points)
        left = rig.camera.project(moved)
        right = rig.camera.project(in_frame(rig.left_to_right, moved))
        return np.hstack([left, right])
    return observe


@pytest.mark.parametrize("point", POINTS)
def test_parallel_stereo_matrix_matches_finite_differences(point):
    rig = StereoRig(camera=CAMERA, baseline=0.06)
    observe = stereo_features(rig, point[None])
    ul, vl, ur, vr = observe(np.eye(4))[0]
    analytic = stereo_interaction_matrix(ul, vl, ur, vr, CAMERA.fx, CAMERA.fy, CAMERA.cx, CAMERA.cy, 0.06)
    assert analytic.shape == (4, 6)
    assert_close_relative(analytic, camera_motion_jacobian(observe))


@pytest.mark.parametrize("verge_deg", [0.0, 5.0, 12.0, 25.0])
def test_general_stereo_matrix_matches_finite_differences(verge_deg):
    rig = StereoRig(camera=CAMERA, baseline=0.07, verge_angle=np.deg2rad(verge_deg))
    points = POINTS[:10]
    observe = stereo_features(rig, points)
    features = observe(np.eye(4))
    analytic = general_stereo_interaction_matrix(features[:, :2], features[:, 2:], CAMERA, CAMERA,
                                                 rig.left_to_right)
    assert analytic.shape == (40, 6)
    assert_close_relative(analytic, camera_motion_jacobian(observe))


def test_general_form_equals_the_rectified_form_on_a_parallel_rig():
    rig = StereoRig(camera=CAMERA)
    features = stereo_features(rig, POINTS[:5])(np.eye(4))
    general = general_stereo_interaction_matrix(features[:, :2], features[:, 2:], CAMERA, CAMERA,
                                                rig.left_to_right)
    rectified = stereo_interaction_matrix(*features.T, CAMERA.fx, CAMERA.fy, CAMERA.cx, CAMERA.cy, rig.baseline)
    np.testing.assert_allclose(general, rectified, rtol=1e-9, atol=1e-9)


INTRINSICS = (CAMERA.fx, CAMERA.fy, CAMERA.cx, CAMERA.cy)


@pytest.mark.parametrize("u, v, z", [(np.nan, 1.0, 0.2), (1.0, np.inf, 0.2), (1.0, 1.0, 0.0),
                                     (1.0, 1.0, -0.3), ([1.0, 2.0], [1.0], [0.2, 0.2]), ([], [], [])])
def test_point_matrix_rejects_bad_input(u, v, z):
    with pytest.raises(InvalidFeatureError):
        point_interaction_matrix(u, v, z, *INTRINSICS)


@pytest.mark.parametrize("ul, vl, ur, vr", [(300.0, 200.0, 300.0, 200.0), (300.0, 200.0, 310.0, 200.0),
                                            (np.nan, 200.0, 250.0, 200.0), ([300.0, 320.0], 200.0, 250.0, 200.0)])
def test_stereo_matrix_rejects_bad_input(ul, vl, ur, vr):
    with pytest.raises(InvalidFeatureError):
        stereo_interaction_matrix(ul, vl, ur, vr, *INTRINSICS, 0.06)


def test_stereo_matrix_rejects_bad_baseline_and_rays_behind():
    with pytest.raises(InvalidFeatureError):
        stereo_interaction_matrix(300.0, 200.0, 250.0, 200.0, *INTRINSICS, 0.0)
    rig = StereoRig(camera=CAMERA)
    with pytest.raises(InvalidFeatureError):
        general_stereo_interaction_matrix(np.array([[300.0, 200.0]]), np.array([[330.0, 200.0]]), CAMERA, CAMERA,
                                          rig.left_to_right)


def test_feature_errors_are_value_errors_of_the_product_family():
    assert issubclass(InvalidFeatureError, IbvsInputError)
    assert issubclass(InvalidFeatureError, ValueError)
