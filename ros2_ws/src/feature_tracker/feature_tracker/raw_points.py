"""Features detected on a raw image, carried to the rectified image: the points are rectified, not the image.

A raw camera (``K``, distortion ``D``: its camera_info) and the rectified one it becomes (the rectifying
rotation ``R`` and projection ``P``: camera_info_rect) fix, for every raw pixel, its rectified pixel
(``cv2.undistortPoints`` with ``R`` and ``P``, the inverse of the maps that rectify the image). Detecting on
the raw image and rectifying the few feature points skips the rectification of two whole images and a
process hop; the detector then sees the lens's distortion, which over a marker's few centimetres is close
to an affine map.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class PointRectifier:
    """The raw-to-rectified pixel map of one camera."""

    camera_matrix: np.ndarray
    distortion: np.ndarray
    rotation: np.ndarray
    projection: np.ndarray

    @property
    def identity(self) -> bool:
        """True when rectification moves no pixel (no distortion, no rotation, the same intrinsics)."""
        return bool(not np.any(self.distortion) and np.array_equal(self.rotation, np.eye(3))
                    and np.array_equal(self.projection[:, :3], self.camera_matrix))

    def rectify(self, pixels: np.ndarray) -> np.ndarray:
        """Raw pixels (Nx2; NaN rows: not detected) as rectified pixels (NaN rows kept)."""
        pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        if self.identity:
            return pixels.copy()
        out = np.full_like(pixels, np.nan)
        found = np.isfinite(pixels).all(axis=1)
        if found.any():
            out[found] = cv2.undistortPoints(pixels[found].reshape(-1, 1, 2), self.camera_matrix, self.distortion,
                                             R=self.rotation, P=self.projection).reshape(-1, 2)
        return out


def point_rectifier(k: list[float], d: list[float], r: list[float], p: list[float]) -> PointRectifier:
    """The map of a raw camera_info's ``k`` and ``d`` and a camera_info_rect's ``r`` and ``p`` (row-major lists)."""
    return PointRectifier(np.array(k, dtype=float).reshape(3, 3), np.array(d, dtype=float),
                          np.array(r, dtype=float).reshape(3, 3), np.array(p, dtype=float).reshape(3, 4))
