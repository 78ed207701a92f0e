"""Epipolar matching: accepted matches triangulate exactly; every rejection has its reason."""
import numpy as np

from feature_tracker.matching import MatchingSettings, match_and_triangulate
from scara_description.camera import PinholeCamera

CAMERA = PinholeCamera(622.0, 622.0, 320.0, 241.0)
BASELINE = 0.06


def test_matches_are_checked_and_triangulated():
    points = np.array([[0.01, 0.02, 0.3], [0.0, 0.0, 0.2], [0.02, -0.01, 0.25], [0.0, 0.01, 0.3], [0.0, 0.0, 3.0],
                       [0.01, 0.0, 0.2]])
    left = CAMERA.project(points)
    right = CAMERA.project(points - [BASELINE, 0, 0])
    right[1, 1] += 3.0
    right[2, 0] = left[2, 0] + 1.0
    left[3] = np.nan
    right[5] = np.nan
    features, reasons = match_and_triangulate(left, right, CAMERA, BASELINE, MatchingSettings(max_depth=1.0))
    assert features.valid.tolist() == [True, False, False, False, False, False]
    np.testing.assert_allclose(features.points[0], points[0], rtol=1e-9)
    assert reasons == {"off_epipolar_line": 1, "non_positive_disparity": 1, "not_in_left": 1,
                       "depth_out_of_range": 1, "not_in_right": 1}
    assert np.isnan(features.points[1:]).all()
