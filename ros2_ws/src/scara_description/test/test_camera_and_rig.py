"""Pinhole projection, stereo rig geometry and triangulation."""
import numpy as np
import pytest

from scara_description.camera import PinholeCamera, PointBehindCameraError
from scara_description.stereo_rig import StereoRig
from scara_description.transforms import invert_transform, so3_exp
from scara_description.triangulation import (
    InvalidDisparityError,
    disparity_depth,
    rectified_point_covariance,
    triangulate,
    triangulate_rectified,
)

CAMERA = PinholeCamera(fx=622.0, fy=610.0, cx=320.0, cy=241.0)


def to_frame(transform, points):
    inverse = invert_transform(transform)
    return points @ inverse[:3, :3].T + inverse[:3, 3]


def test_projection_and_back_projection_are_inverse():
    points = np.array([[0.01, -0.02, 0.3], [-0.05, 0.04, 0.2]])
    pixels = CAMERA.project(points)
    np.testing.assert_allclose(pixels[0], [320.0 + 622.0 * 0.01 / 0.3, 241.0 - 610.0 * 0.02 / 0.3])
    np.testing.assert_allclose(CAMERA.back_project(pixels, points[:, 2]), points)


def test_points_behind_the_camera_are_refused():
    with pytest.raises(PointBehindCameraError):
        CAMERA.project(np.array([[0.0, 0.0, -0.1]]))


def test_parallel_rig_is_rectified_and_verged_rig_converges():
    parallel = StereoRig(camera=CAMERA)
    np.testing.assert_allclose(parallel.left_to_right[:3, :3], np.eye(3), atol=1e-15)
    np.testing.assert_allclose(parallel.left_to_right[:3, 3], [0.06, 0.0, 0.0])
    verged = StereoRig(camera=CAMERA, verge_angle=np.deg2rad(10.0))
    left_axis = verged.rig_to_left[:3, 2]
    right_axis = verged.rig_to_right[:3, 2]
    assert left_axis[0] > 0.0 > right_axis[0]
    assert np.degrees(np.arccos(left_axis @ right_axis)) == pytest.approx(10.0)


def test_rectified_triangulation_recovers_depth():
    rig = StereoRig(camera=CAMERA)
    points = np.array([[0.01, 0.02, 0.1], [-0.03, 0.01, 0.4]])
    left = CAMERA.project(points)
    right = CAMERA.project(to_frame(rig.left_to_right, points))
    np.testing.assert_allclose(triangulate_rectified(left, right[:, 0], CAMERA, rig.baseline), points)
    with pytest.raises(InvalidDisparityError):
        disparity_depth(np.array([100.0]), np.array([100.0]), CAMERA.fx, 0.06)


def test_rectified_point_covariance_matches_the_scatter_of_noisy_matches():
    rig = StereoRig(camera=CAMERA)
    points = np.array([[0.01, 0.02, 0.1], [-0.05, 0.03, 0.3], [0.08, -0.06, 0.5]])
    left = CAMERA.project(points)
    u_right = CAMERA.project(to_frame(rig.left_to_right, points))[:, 0]
    covariance = rectified_point_covariance(triangulate_rectified(left, u_right, CAMERA, rig.baseline), CAMERA,
                                            rig.baseline, 0.3)
    rng = np.random.default_rng(7)
    for index in range(len(points)):
        noise = rng.normal(0.0, 0.3, (20000, 3))
        noisy_left = left[index] + noise[:, [0, 2]]
        scatter = triangulate_rectified(noisy_left, u_right[index] + noise[:, 1], CAMERA, rig.baseline)
        np.testing.assert_allclose(covariance[index], np.cov(scatter.T), rtol=0.08,
                                   atol=0.05 * np.abs(covariance[index]).max())
    assert covariance[2, 2, 2] > 20 * covariance[0, 2, 2]


def test_general_triangulation_on_a_verged_rig():
    rng = np.random.default_rng(3)
    rig = StereoRig(camera=CAMERA, verge_angle=np.deg2rad(12.0))
    points = np.column_stack([rng.uniform(-0.05, 0.05, (10, 2)), rng.uniform(0.1, 0.4, 10)])
    left = CAMERA.project(points)
    right = CAMERA.project(to_frame(rig.left_to_right, points))
    np.testing.assert_allclose(triangulate(left, right, CAMERA, CAMERA, rig.left_to_right), points, atol=1e-12)


def test_so3_exp_is_a_rotation_by_the_vector_norm():
    rotation = so3_exp(np.array([0.0, 0.0, np.pi / 2]))
    np.testing.assert_allclose(rotation @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)
