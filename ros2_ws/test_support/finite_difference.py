"""Central finite differences, the reference every analytic Jacobian of the product is tested against."""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from scara_description.transforms import homogeneous, so3_exp


def central_difference_jacobian(function: Callable[[np.ndarray], np.ndarray], x: np.ndarray,
                                step: float = 1e-6) -> np.ndarray:
    """``d function / d x`` at ``x`` (an m x n matrix for m outputs and n inputs) by central differences."""
    x = np.asarray(x, dtype=float)
    columns = []
    for i in range(x.size):
        delta = np.zeros_like(x)
        delta[i] = step
        columns.append((np.asarray(function(x + delta)) - np.asarray(function(x - delta))).reshape(-1) / (2 * step))
    return np.column_stack(columns)


def camera_motion_jacobian(observe: Callable[[np.ndarray], np.ndarray], step: float = 1e-6) -> np.ndarray:
    """Jacobian of ``observe(T)`` with respect to the camera twist (v, w) in the camera's own frame.

    ``observe`` maps a 4x4 camera displacement ``T`` (new camera pose in the old camera frame) to the
    features seen from the displaced camera; the twist is applied as ``T = (exp([w]x eps), v eps)``.
    """
    def displaced(twist: np.ndarray) -> np.ndarray:
        return observe(homogeneous(so3_exp(twist[3:]), twist[:3]))

    return central_difference_jacobian(displaced, np.zeros(6), step)
