"""Raw feature points carried to the rectified image: the same pixels as the stereo rectifier's, on a verged
rig with a distorted lens; untouched where rectification moves nothing."""
import numpy as np
import pytest

from feature_tracker.raw_points import point_rectifier
from stereo_camera.calibration_io import CameraCalibration, StereoExtrinsics
from stereo_camera.rectification import StereoRectifier

pytestmark = pytest.mark.unit
K = np.array([[622.0, 0.0, 320.0], [0.0, 622.0, 241.0], [0.0, 0.0, 1.0]])


def rectifier(verge_angle, distortion):
    """A rig of two such cameras 6 cm apart, each turned by half the verge angle toward the other."""
    calibration = CameraCalibration("cam", 640, 480, K, "plumb_bob", np.array(distortion, dtype=float), np.eye(3),
                                    np.hstack([K, np.zeros((3, 1))]))
    half = verge_angle / 2.0
    turn = lambda a: np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    left, right = turn(half), turn(-half)
    extrinsics = StereoExtrinsics(right.T @ left, -right.T @ np.array([0.06, 0.0, 0.0]))
    return StereoRectifier(calibration, calibration, extrinsics)


def test_points_of_a_verged_distorted_rig_land_where_the_rectifier_puts_them():
    stereo = rectifier(0.087, (0.12, -0.26, 0.0, 0.0, 0.10))
    raw = np.array([[40.0, 30.0], [320.0, 241.0], [600.0, 450.0], [np.nan, np.nan]])
    for side, raw_info, rect_info in zip(("left", "right"), stereo.raw_calibrations(), stereo.rectified_calibrations()):
        points = point_rectifier(raw_info.camera_matrix.ravel(), raw_info.distortion, rect_info.rectification.ravel(),
                                 rect_info.projection.ravel())
        assert not points.identity
        rectified = points.rectify(raw)
        np.testing.assert_allclose(rectified[:3], stereo.rectify_points(side, raw[:3]), atol=1e-9)
        assert np.isnan(rectified[3]).all()
        assert np.abs(rectified[:3] - raw[:3]).max() > 5.0


def test_a_parallel_rig_without_distortion_keeps_its_pixels_exactly():
    stereo = rectifier(0.0, (0.0,) * 5)
    raw_info, rect_info = stereo.raw_calibrations()[1], stereo.rectified_calibrations()[1]
    points = point_rectifier(raw_info.camera_matrix.ravel(), raw_info.distortion, rect_info.rectification.ravel(),
                             rect_info.projection.ravel())
    pixels = np.array([[12.25, 400.125], [np.nan, np.nan]])
    assert points.identity
    np.testing.assert_array_equal(points.rectify(pixels), pixels)
