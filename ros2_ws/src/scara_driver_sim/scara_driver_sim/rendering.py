"""Exact pinhole rendering with PyBullet: OpenGL matrices from intrinsics, lens distortion, noise.

PyBullet's renderers map normalized device coordinates onto the W x H pixel grid, and sample each pixel at
its corner (TinyRenderer, rows counted from the bottom) or at its centre (EGL, OpenGL's convention); in the
OpenCV convention used here (pixel (0, 0) is the centre of the top-left pixel) the principal point is
shifted by (0, 1) px (TinyRenderer) or (0.5, 0.5) px (EGL). Checked against the centroids of rendered discs
and the corners of rendered squares at 320x240 and 640x480 (within 0.03 px of their projections,
tests/test_world.py). EGL misplaces the features of images larger than 1024 x 768 by up to 0.7 px
(measured at 1088 x 816 and 1280 x 960), so ``auto`` renders those with TinyRenderer, and images of up to
320 x 240 too: there TinyRenderer, its right camera in a second process, renders a pair 1.3-2.3x faster
than EGL on Mesa's llvmpipe (docs/benchmarks.md, the simulator's table). The near plane sits
at 5 cm: at 1 cm EGL's depth buffer merged a 0.1 mm thick mark with the face it lies on, 27 cm away.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from scara_description.camera import PinholeCamera

PIXEL_OFFSET = {"tiny": (0.0, 1.0), "egl": (0.5, 0.5)}
EGL_LARGEST_IMAGE = (1024, 768)
TINY_FASTER_PIXELS = 320 * 240
"""Images of up to this many pixels are rendered faster by TinyRenderer (two processes) than by EGL."""


def auto_renderer(camera: PinholeCamera, egl_works: Callable[[], bool]) -> str:
    """The renderer ``auto`` picks for images of ``camera``'s size: TinyRenderer up to ``TINY_FASTER_PIXELS``
    and above ``EGL_LARGEST_IMAGE``, EGL between when ``egl_works()`` (asked only then: it probes)."""
    if camera.width * camera.height <= TINY_FASTER_PIXELS:
        return "tiny"
    fits = camera.width <= EGL_LARGEST_IMAGE[0] and camera.height <= EGL_LARGEST_IMAGE[1]
    return "egl" if fits and egl_works() else "tiny"


def opengl_view_matrix(world_to_camera_pose: np.ndarray) -> list[float]:
    """PyBullet view matrix (column-major) of an optical frame (z forward, y down) at ``world_to_camera_pose``."""
    gl_from_optical = np.diag([1.0, -1.0, -1.0, 1.0])
    view = gl_from_optical @ np.linalg.inv(world_to_camera_pose)
    return view.T.reshape(-1).tolist()


def opengl_projection_matrix(camera: PinholeCamera, renderer: str, near: float = 0.05,
                             far: float = 3.0) -> list[float]:
    """PyBullet projection matrix (column-major) reproducing the pinhole ``camera`` in ``renderer``."""
    offset_u, offset_v = PIXEL_OFFSET[renderer]
    w, h = camera.width, camera.height
    projection = np.array([
        [2.0 * camera.fx / w, 0.0, 1.0 - 2.0 * (camera.cx + offset_u) / w, 0.0],
        [0.0, 2.0 * camera.fy / h, 2.0 * (camera.cy + offset_v) / h - 1.0, 0.0],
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
