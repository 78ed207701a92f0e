"""Pinhole camera model (paper Eq. 3 and 6), REP-103 optical frame: z forward, x right, y down."""
from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from ibvs_core.errors import IbvsInputError
from ibvs_core.validation import as_finite_array


class PointBehindCameraError(IbvsInputError):
    """A 3D point has zero or negative depth in the camera frame and cannot be projected."""


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics of an undistorted (or rectified) camera in pixels."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int = 640
    height: int = 480

    def __post_init__(self) -> None:
        as_finite_array("camera intrinsics", [self.fx, self.fy, self.cx, self.cy])
        if self.fx <= 0.0 or self.fy <= 0.0:
            raise IbvsInputError(f"camera focal lengths must be positive, got fx={self.fx}, fy={self.fy}")
        if self.width <= 0 or self.height <= 0:
            raise IbvsInputError(f"camera size must be positive, got {self.width}x{self.height}")

    @property
    def matrix(self) -> np.ndarray:
        """The 3x3 intrinsic matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def project(self, points: np.ndarray) -> np.ndarray:
        """Project N points (Nx3, camera frame, metres) to Nx2 pixel coordinates (u, v)."""
        points = as_finite_array("points", points, (None, 3))
        depth = points[:, 2]
        if np.any(depth <= 0.0):
            raise PointBehindCameraError(f"points behind the camera (Z = {depth[depth <= 0.0]})")
        u = self.fx * points[:, 0] / depth + self.cx
        v = self.fy * points[:, 1] / depth + self.cy
        return np.column_stack([u, v])

    def normalized(self, pixels: np.ndarray) -> np.ndarray:
        """Nx2 pixel coordinates to Nx2 normalized image coordinates (x, y) = (X/Z, Y/Z)."""
        pixels = as_finite_array("pixels", pixels, (None, 2))
        return np.column_stack([(pixels[:, 0] - self.cx) / self.fx, (pixels[:, 1] - self.cy) / self.fy])

    def back_project(self, pixels: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """Nx2 pixels with N depths to Nx3 points in the camera frame."""
        normalized = self.normalized(pixels)
        depth = as_finite_array("depth", depth, (normalized.shape[0],))
        if np.any(depth <= 0.0):
            raise PointBehindCameraError("depth must be positive")
        return np.column_stack([normalized * depth[:, None], depth])


def rectified_pair_id(left_projection: np.ndarray, right_projection: np.ndarray) -> str:
    """Fingerprint of a rectified stereo pair (its two 3x4 ``P`` matrices, rounded to 1e-4): a set-point
    records the pair it was taught with, and the controller refuses one taught with another."""
    matrices = np.round(np.concatenate([np.asarray(left_projection, float).reshape(-1),
                                        np.asarray(right_projection, float).reshape(-1)]), 4) + 0.0
    return hashlib.sha256(matrices.tobytes()).hexdigest()[:12]
