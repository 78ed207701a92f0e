"""Depth from a stereo pair: rectified disparity (Z = fx * b / d), its covariance, and general two-view
triangulation."""
from __future__ import annotations

import numpy as np

from ibvs_core.errors import IbvsInputError
from ibvs_core.validation import as_finite_array
from scara_description.camera import PinholeCamera, PointBehindCameraError


class InvalidDisparityError(IbvsInputError):
    """A left/right match has zero or negative disparity (or rays that do not meet in front)."""


def disparity_depth(u_left: np.ndarray, u_right: np.ndarray, fx: float, baseline: float) -> np.ndarray:
    """Depth of rectified matches, ``Z = fx * baseline / (u_left - u_right)``; disparity must be > 0."""
    u_left = np.atleast_1d(as_finite_array("u_left", u_left))
    u_right = np.atleast_1d(as_finite_array("u_right", u_right))
    if u_left.shape != u_right.shape or u_left.ndim != 1:
        raise IbvsInputError(f"u_left {u_left.shape} and u_right {u_right.shape} must be matching 1-D arrays")
    disparity = u_left - u_right
    if np.any(disparity <= 0.0):
        raise InvalidDisparityError(f"disparity must be positive, got {disparity[disparity <= 0.0]} px")
    return fx * baseline / disparity


def triangulate_rectified(left_px: np.ndarray, u_right: np.ndarray, camera: PinholeCamera,
                          baseline: float) -> np.ndarray:
    """Nx3 points in the left rectified optical frame from left pixels (Nx2) and right columns (N)."""
    left_px = as_finite_array("left pixels", left_px, (None, 2))
    depth = disparity_depth(left_px[:, 0], u_right, camera.fx, baseline)
    return camera.back_project(left_px, depth)


def rectified_point_covariance(points: np.ndarray, camera: PinholeCamera, baseline: float,
                               pixel_std: float) -> np.ndarray:
    """Nx3x3 covariances (m^2, left rectified optical frame) of Nx3 points triangulated by
    :func:`triangulate_rectified`, for independent pixel noise of ``pixel_std`` on ``u_left``, ``u_right`` and
    ``v``: ``s^2 J J^T`` with ``J`` the Jacobian of ``(X, Y, Z) = (b (u_l - c_x) / d, b f_x (v - c_y) / (f_y d),
    f_x b / d)``, ``d = u_l - u_r = f_x b / Z``. The depth error grows as ``Z^2 / (f_x b)`` and leaks into ``X``
    and ``Y`` off the optical axis."""
    x, y, z = np.asarray(points, float).T
    disparity = camera.fx * baseline / z
    jacobian = np.zeros((len(z), 3, 3))
    jacobian[:, :, 0] = np.column_stack([(baseline - x) / disparity, -y / disparity, -z / disparity])
    jacobian[:, :, 1] = np.column_stack([x, y, z]) / disparity[:, None]
    jacobian[:, 1, 2] = z / camera.fy
    return pixel_std ** 2 * jacobian @ jacobian.transpose(0, 2, 1)


def triangulate(left_px: np.ndarray, right_px: np.ndarray, left_camera: PinholeCamera,
                right_camera: PinholeCamera, left_to_right: np.ndarray) -> np.ndarray:
    """Nx3 points in the left optical frame by the midpoint of the two viewing rays (any rig)."""
    left_px = as_finite_array("left pixels", left_px, (None, 2))
    right_px = as_finite_array("right pixels", right_px, (left_px.shape[0], 2))
    left_to_right = as_finite_array("left_to_right", left_to_right, (4, 4))
    rotation, origin = left_to_right[:3, :3], left_to_right[:3, 3]
    rays_left = np.column_stack([left_camera.normalized(left_px), np.ones(len(left_px))])
    rays_right = np.column_stack([right_camera.normalized(right_px), np.ones(len(right_px))]) @ rotation.T
    points = np.empty((len(left_px), 3))
    for i, (ray_l, ray_r) in enumerate(zip(rays_left, rays_right)):
        system = np.column_stack([ray_l, -ray_r])
        (scale_l, scale_r), *_ = np.linalg.lstsq(system, origin, rcond=None)
        if scale_l <= 0.0 or scale_r <= 0.0:
            raise InvalidDisparityError(f"rays of match {i} do not meet in front of both cameras")
        points[i] = 0.5 * (scale_l * ray_l + origin + scale_r * ray_r)
    if np.any(points[:, 2] <= 0.0):
        raise PointBehindCameraError("triangulated point behind the left camera")
    return points
