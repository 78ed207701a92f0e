"""Exact pinhole rendering with PyBullet: OpenGL matrices from intrinsics, lens distortion, noise.

PyBullet's renderers map normalized device coordinates onto the W x H pixel grid, and sample each pixel at
its corner (TinyRenderer, rows counted from the bottom) or at its centre (EGL, OpenGL's convention); in the
OpenCV convention used here (pixel (0, 0) is the centre of the top-left pixel) the principal point is
shifted by (0, 1) px (TinyRenderer) or (0.5, 0.5) px (EGL). Checked against the centroids of rendered discs
and the corners of rendered squares at 320x240 and 640x480 (within 0.03 px of their projections,
tests/test_world.py). EGL misplaces the features of images larger than 1024 x 768 by up to 0.7 px
(measured at 1088 x 816 and 1280 x 960). TinyRenderer is the default: with the table's top painted
(:class:`scara_driver_sim.world.SimWorld`) and its right camera in a second process it renders a pair 2.2x
(640x480) to 3.5x (320x240) faster than EGL on Mesa's llvmpipe (docs/benchmarks.md, the simulator's
table). The near plane sits at 5 cm: at 1 cm EGL's depth buffer merged a 0.1 mm thick mark with the face it
lies on, 27 cm away.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from scara_description.camera import PinholeCamera

PIXEL_OFFSET = {"tiny": (0.0, 1.0), "egl": (0.5, 0.5)}


def opengl_view_matrix(world_to_camera_pose: np.ndarray) -> list[float]:
    """PyBullet view matrix (column-major) of an optical frame (z forward, y down) at ``world_to_camera_pose``."""
    gl_from_optical = np.diag([1.0, -1.0, -1.0, 1.0])
    view = gl_from_optical @ np.linalg.inv(world_to_camera_pose)
    return view.T.reshape(-1).tolist()


def camera_pose_from_view(view_matrix: Sequence[float]) -> np.ndarray:
    """The world pose (4x4) of the optical frame a PyBullet view matrix looks from: the inverse of
    :func:`opengl_view_matrix`."""
    view = np.array(view_matrix, dtype=float).reshape(4, 4).T
    return np.linalg.inv(np.diag([1.0, -1.0, -1.0, 1.0]) @ view)


def sees_only_rectangle(camera: PinholeCamera, pose: np.ndarray, x_range: tuple[float, float],
                        y_range: tuple[float, float], height: float) -> bool:
    """Whether the ray of every pixel of ``camera`` at ``pose`` meets the plane z = ``height``, ahead of the
    camera, inside ``x_range`` x ``y_range``: the rays through the image's four outer corners do (on a plane,
    the footprint of a pinhole's rays is the convex hull of the corners' footprints)."""
    corners = np.array([[-0.5, -0.5, 1.0], [camera.width - 0.5, -0.5, 1.0], [-0.5, camera.height - 0.5, 1.0],
                        [camera.width - 0.5, camera.height - 0.5, 1.0]])
    rays = np.linalg.solve(camera.matrix, corners.T).T @ pose[:3, :3].T
    above = pose[2, 3] - height
    if above <= 0.0 or (rays[:, 2] >= 0.0).any():
        return False
    footprint = pose[:3, 3] + rays * (-above / rays[:, 2])[:, None]
    return bool(((footprint[:, 0] > x_range[0]) & (footprint[:, 0] < x_range[1]) &
                 (footprint[:, 1] > y_range[0]) & (footprint[:, 1] < y_range[1])).all())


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
