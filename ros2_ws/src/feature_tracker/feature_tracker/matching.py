"""Left/right matching under the epipolar constraint of a rectified pair, and triangulation.

Features carry the target model's ids, so a match is the same id in both images; it is accepted when
it lies on the same row within ``row_tolerance`` px, has positive disparity and a depth
``Z = fx * b / d`` inside ``[min_depth, max_depth]``. Rejections are counted by reason. Pixels are kept
for every feature seen in an image (NaN where not seen); ``valid`` and the 3D point only for matches.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from ibvs_core.features import StereoFeatures
from scara_description.camera import PinholeCamera
from scara_description.triangulation import triangulate_rectified


@dataclass(frozen=True)
class MatchingSettings:
    """Acceptance of a left/right match."""

    row_tolerance: float = 1.5
    min_depth: float = 0.05
    max_depth: float = 1.0


def match_and_triangulate(left: np.ndarray, right: np.ndarray, camera: PinholeCamera, baseline: float,
                          settings: MatchingSettings) -> tuple[StereoFeatures, Counter]:
    """Matched features (all of the model, invalid where rejected) and the rejection counts by reason."""
    count = len(left)
    features = StereoFeatures.empty(count)
    features.left[:], features.right[:] = left, right
    reasons: Counter = Counter()
    for i in range(count):
        seen_left, seen_right = np.isfinite(left[i]).all(), np.isfinite(right[i]).all()
        if not (seen_left and seen_right):
            reasons["not_in_left" if not seen_left else "not_in_right"] += 1
            continue
        if abs(left[i, 1] - right[i, 1]) > settings.row_tolerance:
            reasons["off_epipolar_line"] += 1
            continue
        disparity = left[i, 0] - right[i, 0]
        if disparity <= 0.0:
            reasons["non_positive_disparity"] += 1
            continue
        depth = camera.fx * baseline / disparity
        if not settings.min_depth <= depth <= settings.max_depth:
            reasons["depth_out_of_range"] += 1
            continue
        features.valid[i] = True
    if features.valid.any():
        rows = np.flatnonzero(features.valid)
        features.points[rows] = triangulate_rectified(features.left[rows], features.right[rows, 0], camera, baseline)
    return features, reasons
