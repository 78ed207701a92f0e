"""Point and stereo interaction matrices in pixel units (paper Eq. 5-24, derived anew).

Convention (the paper's Eq. 1/5): a point fixed in the world, the camera moving with twist
``u_c = (vx, vy, vz, wx, wy, wz)`` expressed in its own REP-103 optical frame, so that a point ``P`` in
the camera frame moves as ``dP/dt = -v - w x P``.

The paper's printed stereo matrices contain typos: Eq. 19 gives dy_r/dX = 1/Z where it is 0; Eq. 21
writes ``w_x Y`` for ``w_z Y`` in dX/dt and ``v_x`` for ``v_y`` in dY/dt; Eq. 23 calls ``x_l + x_r`` the
disparity, which is ``x_l - x_r``. Here the stereo matrix is derived by composition and checked
against finite differences in the tests: the right camera is a rigidly attached frame, so its twist is
``V(R, t) u_c`` (see :func:`scara_description.transforms.twist_transform`) and its rows are the point
matrix of the right camera times ``V``. For the rectified parallel rig (right camera at ``+b`` along the
left x axis) this gives, in normalized coordinates with ``y = y_l = y_r`` and ``b/Z = x_l - x_r``::

    dx_r = -vx/Z + x_r vz/Z + x_r y wx - (1 + x_l x_r) wy + y wz
    dy_r = -vy/Z + y vz/Z + (1 + y^2) wx - x_l y wy - x_l wz

Stacked features are ordered per point: ``(u_l, v_l, u_r, v_r)`` for stereo, ``(u, v)`` for mono.
"""
from __future__ import annotations

import numpy as np

from ibvs_core.errors import IbvsInputError
from ibvs_core.validation import as_finite_array
from scara_description.camera import PinholeCamera
from scara_description.transforms import twist_transform
from scara_description.triangulation import InvalidDisparityError, disparity_depth, triangulate


class InvalidFeatureError(IbvsInputError):
    """Feature coordinates or depths cannot yield an interaction matrix (NaN, bad size, Z <= 0)."""


def _feature_vector(name: str, value: object) -> np.ndarray:
    array = np.atleast_1d(as_finite_array(name, value, error=InvalidFeatureError))
    if array.ndim != 1 or array.size == 0:
        raise InvalidFeatureError(f"{name}: expected a scalar or a non-empty 1-D array, got shape {array.shape}")
    return array


def point_interaction_matrix(u: object, v: object, Z: object, fx: float, fy: float,
                             cx: float, cy: float) -> np.ndarray:
    """Interaction matrix of N pixel points (Eq. 8-9 with separate fx, fy): a (2N)x6 ndarray.

    ``u, v, Z`` are scalars or length-N arrays; rows are ``(du_1, dv_1, du_2, dv_2, ...)``.
    """
    u, v, Z = (_feature_vector(n, a) for n, a in (("u", u), ("v", v), ("Z", Z)))
    if not u.shape == v.shape == Z.shape:
        raise InvalidFeatureError(f"u {u.shape}, v {v.shape} and Z {Z.shape} must have one length")
    if np.any(Z <= 0.0):
        raise InvalidFeatureError(f"depth Z must be positive (point in front of the camera), got {Z[Z <= 0.0]}")
    as_finite_array("intrinsics", [fx, fy, cx, cy], error=InvalidFeatureError)
    if fx <= 0.0 or fy <= 0.0:
        raise InvalidFeatureError(f"focal lengths must be positive, got fx={fx}, fy={fy}")
    x = (u - cx) / fx
    y = (v - cy) / fy
    inv_z = 1.0 / Z
    matrix = np.zeros((2 * u.size, 6))
    rows_u, rows_v = matrix[0::2], matrix[1::2]
    rows_u[:, 0] = -fx * inv_z
    rows_u[:, 2] = fx * x * inv_z
    rows_u[:, 3] = fx * x * y
    rows_u[:, 4] = -fx * (1.0 + x * x)
    rows_u[:, 5] = fx * y
    rows_v[:, 1] = -fy * inv_z
    rows_v[:, 2] = fy * y * inv_z
    rows_v[:, 3] = fy * (1.0 + y * y)
    rows_v[:, 4] = -fy * x * y
    rows_v[:, 5] = -fy * x
    return matrix


def _interleave_stereo(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    n_points = left.shape[0] // 2
    return np.concatenate([left.reshape(n_points, 2, 6), right.reshape(n_points, 2, 6)], axis=1).reshape(-1, 6)


def stereo_interaction_matrix(ul: object, vl: object, ur: object, vr: object, fx: float, fy: float,
                              cx: float, cy: float, baseline: float) -> np.ndarray:
    """Stereo interaction matrix of a rectified parallel rig (Eq. 15-24, corrected): (4N)x6 ndarray.

    The right camera sits at ``+baseline`` along the left camera's x axis with the same orientation and
    intrinsics; the twist is the LEFT camera's, in the left frame; depth comes from the disparity
    ``ul - ur`` of each point (``Z = fx * baseline / (ul - ur)``), which must be positive.
    """
    ul, vl, ur, vr = (_feature_vector(n, a) for n, a in (("ul", ul), ("vl", vl), ("ur", ur), ("vr", vr)))
    if not ul.shape == vl.shape == ur.shape == vr.shape:
        raise InvalidFeatureError("ul, vl, ur, vr must have one length")
    if not np.isfinite(baseline) or baseline <= 0.0:
        raise InvalidFeatureError(f"baseline must be positive, got {baseline}")
    try:
        depth = disparity_depth(ul, ur, fx, baseline)
    except InvalidDisparityError as exc:
        raise InvalidFeatureError(str(exc)) from exc
    left = point_interaction_matrix(ul, vl, depth, fx, fy, cx, cy)
    right_twist = twist_transform(np.eye(3), np.array([baseline, 0.0, 0.0]))
    right = point_interaction_matrix(ur, vr, depth, fx, fy, cx, cy) @ right_twist
    return _interleave_stereo(left, right)


def general_stereo_interaction_matrix(left_px: np.ndarray, right_px: np.ndarray,
                                      left_camera: PinholeCamera, right_camera: PinholeCamera,
                                      left_to_right: np.ndarray) -> np.ndarray:
    """Stereo interaction matrix of any rig (parallel or verged): (4N)x6, twist of the left camera.

    ``left_px``/``right_px`` are Nx2 pixel matches; ``left_to_right`` is the right optical frame's pose
    in the left optical frame. Each point's depth in both cameras comes from triangulating the match.
    """
    left_px = as_finite_array("left pixels", left_px, (None, 2), InvalidFeatureError)
    right_px = as_finite_array("right pixels", right_px, (left_px.shape[0], 2), InvalidFeatureError)
    try:
        points_left = triangulate(left_px, right_px, left_camera, right_camera, left_to_right)
    except IbvsInputError as exc:
        raise InvalidFeatureError(str(exc)) from exc
    rotation, origin = left_to_right[:3, :3], left_to_right[:3, 3]
    depth_right = ((points_left - origin) @ rotation)[:, 2]
    if np.any(depth_right <= 0.0):
        raise InvalidFeatureError("point behind the right camera")
    left = point_interaction_matrix(left_px[:, 0], left_px[:, 1], points_left[:, 2], left_camera.fx,
                                    left_camera.fy, left_camera.cx, left_camera.cy)
    right = point_interaction_matrix(right_px[:, 0], right_px[:, 1], depth_right, right_camera.fx,
                                     right_camera.fy, right_camera.cx, right_camera.cy)
    return _interleave_stereo(left, right @ twist_transform(rotation, origin))


IBVS_MODES = ("stereo", "mono")


def stack_features(left: np.ndarray, right: np.ndarray, mode: str) -> np.ndarray:
    """The feature vector ``s`` of N matches (Nx2 left, Nx2 right pixels) in the layout of the matrices
    above: ``(u, v)`` per point for ``mono`` (left camera), ``(u_l, v_l, u_r, v_r)`` per point for ``stereo``."""
    return np.asarray(left).reshape(-1) if mode == "mono" else np.hstack([left, right]).reshape(-1)


def interaction_matrix(mode: str, left: np.ndarray, right: np.ndarray, depth: np.ndarray, camera: PinholeCamera,
                       baseline: float) -> np.ndarray:
    """The matrix matching :func:`stack_features` for a rectified pair: mono with the given depths (the left
    camera), or stereo with depth from disparity."""
    if mode == "mono":
        return point_interaction_matrix(left[:, 0], left[:, 1], depth, camera.fx, camera.fy, camera.cx, camera.cy)
    return stereo_interaction_matrix(left[:, 0], left[:, 1], right[:, 0], right[:, 1], camera.fx, camera.fy,
                                     camera.cx, camera.cy, baseline)
