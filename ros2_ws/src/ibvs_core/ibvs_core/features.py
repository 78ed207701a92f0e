"""The matched stereo features of one image pair and the target predictor's estimate, as plain arrays.

These are the types every core module passes around (matching, servo law, table tracker); their ROS
message form, a PointCloud2 with named fields, is :mod:`ibvs_common.feature_cloud`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class StereoFeatures:
    """Matched features of one stereo pair, as arrays of length N (the target model's feature count).

    ``ids`` (N,) model feature index; ``valid`` (N,) seen in both images and matched; ``left``/``right``
    (N, 2) rectified pixels, NaN where not seen; ``points`` (N, 3) metres, left rectified optical frame,
    NaN where not valid.
    """

    ids: np.ndarray
    valid: np.ndarray
    left: np.ndarray
    right: np.ndarray
    points: np.ndarray

    @classmethod
    def empty(cls, count: int) -> StereoFeatures:
        """N features, none valid."""
        nan2 = np.full((count, 2), np.nan)
        return cls(np.arange(count), np.zeros(count, bool), nan2.copy(), nan2.copy(), np.full((count, 3), np.nan))


@dataclass
class TargetPrediction:
    """The predictor's estimate: predicted features, their target-motion image velocity (px/s, (N, 2) per
    image: the ``de/dt`` of Eq. 29-30), the table-position standard deviation (m, (N,)) and which features
    are tracked ((N,) bool)."""

    features: StereoFeatures
    velocity_left: np.ndarray
    velocity_right: np.ndarray
    sigma: np.ndarray
    tracked: np.ndarray
