"""Exact pinhole rendering with PyBullet: OpenGL matrices from intrinsics, lens distortion, noise.

PyBullet's renderers do not map normalized device coordinates onto the W x H pixel grid the way the
pinhole model needs: measured here against the centroids of rendered discs (tests/test_world.py), both
scale NDC as if the image were (W + 1) x (H + 1) pixels, and need the principal point shifted by
(0.5, 1.5) px (TinyRenderer) or (1.0, 1.0) px (EGL); with both corrections the rendered features sit
within 0.15 px of their projections. Images follow the OpenCV convention: pixel (0, 0) is the centre of
the top-left pixel.
"""
from __future__ import annotations

import numpy as np

from scara_description.camera import PinholeCamera

PIXEL_OFFSET = {"tiny": (0.5, 1.5), "egl": (1.0, 1.0)}


def opengl_view_matrix(world_to_camera_pose: np.ndarray) -> list[float]:
    """PyBullet view matrix (column-major) of an optical frame (z forward, y down) at ``world_to_camera_pose``."""
    gl_from_optical = np.diag([1.0, -1.0, -1.0, 1.0])
    view = gl_from_optical @ np.linalg.inv(world_to_camera_pose)
    return view.T.reshape(-1).tolist()


def opengl_projection_matrix(camera: PinholeCamera, renderer: str, near: float = 0.01,
                             far: float = 3.0) -> list[float]:
    """PyBullet projection matrix (column-major) reproducing the pinhole ``camera`` in ``renderer``."""
    offset_u, offset_v = PIXEL_OFFSET[renderer]
    w, h = camera.width, camera.height
    projection = np.array([
        [2.0 * camera.fx / (w + 1), 0.0, 1.0 - 2.0 * (camera.cx + offset_u) / (w + 1), 0.0],
        [0.0, 2.0 * camera.fy / (h + 1), 2.0 * (camera.cy + offset_v) / (h + 1) - 1.0, 0.0],
        [0.0, 0.0, -(far + near) / (far - near), -2.0 * far * near / (far - near)],
        [0.0, 0.0, -1.0, 0.0]])
    return projection.T.reshape(-1).tolist()


class LensDistortion:
    """Turns an ideal pinhole image into one with OpenCV plumb-bob distortion (k1, k2, p1, p2, k3).

    For each distorted output pixel, the ideal pixel it sees is computed once (``cv2.undistortPoints``)
    and images are resampled with ``cv2.remap`` per frame.
    """

    def __init__(self, camera: PinholeCamera, coefficients: tuple[float, float, float, float, float]) -> None:
        import cv2

        self._cv2 = cv2
        self.enabled = any(c != 0.0 for c in coefficients)
        if not self.enabled:
            return
        u, v = np.meshgrid(np.arange(camera.width, dtype=np.float32), np.arange(camera.height, dtype=np.float32))
        pixels = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
        ideal = cv2.undistortPoints(pixels, camera.matrix, np.array(coefficients), P=camera.matrix)
        ideal = ideal.reshape(camera.height, camera.width, 2)
        self._map_u = np.ascontiguousarray(ideal[..., 0])
        self._map_v = np.ascontiguousarray(ideal[..., 1])

    def apply(self, image: np.ndarray) -> np.ndarray:
        """The distorted image (identity when all coefficients are zero)."""
        if not self.enabled:
            return image
        return self._cv2.remap(image, self._map_u, self._map_v, self._cv2.INTER_LINEAR,
                               borderMode=self._cv2.BORDER_REPLICATE)


def add_noise(image: np.ndarray, std: float, rng: np.random.Generator) -> np.ndarray:
    """Gaussian pixel noise of ``std`` grey levels (seeded), clipped to uint8."""
    if std <= 0.0:
        return image
    noisy = image.astype(np.float32) + rng.normal(0.0, std, image.shape).astype(np.float32)
    return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
