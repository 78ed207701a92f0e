"""Rigid-body helpers: rotations, homogeneous transforms and the 6x6 twist transform."""
from __future__ import annotations

import numpy as np


def skew(vector: np.ndarray) -> np.ndarray:
    """3x3 matrix ``[a]x`` with ``[a]x @ b == cross(a, b)``."""
    ax, ay, az = vector
    return np.array([[0.0, -az, ay], [az, 0.0, -ax], [-ay, ax, 0.0]])


def rot_x(angle: float) -> np.ndarray:
    """Rotation matrix about x by ``angle`` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> np.ndarray:
    """Rotation matrix about y by ``angle`` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> np.ndarray:
    """Rotation matrix about z by ``angle`` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def wrap_angle(angle: float) -> float:
    """``angle`` (rad) wrapped into [-pi, pi)."""
    return float((angle + np.pi) % (2.0 * np.pi) - np.pi)


def yaw_of(transform: np.ndarray) -> float:
    """The rotation about z of a 4x4 (or 3x3) transform whose z axis is vertical (rad)."""
    return float(np.arctan2(transform[1, 0], transform[0, 0]))


def homogeneous(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """4x4 transform from a 3x3 rotation and a 3-vector translation."""
    transform = np.eye(4)
    transform[:3, :3] = rotation
    transform[:3, 3] = translation
    return transform


def invert_transform(transform: np.ndarray) -> np.ndarray:
    """Inverse of a 4x4 rigid transform."""
    rotation = transform[:3, :3]
    return homogeneous(rotation.T, -rotation.T @ transform[:3, 3])


def twist_transform(rotation_ab: np.ndarray, translation_ab: np.ndarray) -> np.ndarray:
    """6x6 map from the twist of frame A (in A) to the twist of a frame B rigidly attached to it (in B).

    Frame B has orientation ``rotation_ab`` and origin ``translation_ab`` expressed in A. Twists are
    ordered ``(v, w)``: ``v_B = R^T (v_A + w_A x t)``, ``w_B = R^T w_A``.
    """
    rt = rotation_ab.T
    transform = np.zeros((6, 6))
    transform[:3, :3] = rt
    transform[:3, 3:] = -rt @ skew(translation_ab)
    transform[3:, 3:] = rt
    return transform


def so3_exp(rotation_vector: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector (axis * angle), by Rodrigues' formula."""
    angle = float(np.linalg.norm(rotation_vector))
    if angle < 1e-12:
        return np.eye(3) + skew(rotation_vector)
    k = skew(np.asarray(rotation_vector) / angle)
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def vee(skew_matrix: np.ndarray) -> np.ndarray:
    """The vector ``a`` of a skew-symmetric matrix ``[a]x`` (antisymmetric part taken)."""
    m = 0.5 * (skew_matrix - skew_matrix.T)
    return np.array([m[2, 1], m[0, 2], m[1, 0]])


def quaternion_from_matrix(rotation: np.ndarray) -> list[float]:
    """Unit quaternion ``[x, y, z, w]`` of a rotation matrix (ROS / PyBullet order)."""
    w = np.sqrt(max(0.0, 1.0 + rotation[0, 0] + rotation[1, 1] + rotation[2, 2])) / 2.0
    x = np.copysign(np.sqrt(max(0.0, 1.0 + rotation[0, 0] - rotation[1, 1] - rotation[2, 2])) / 2.0,
                    rotation[2, 1] - rotation[1, 2])
    y = np.copysign(np.sqrt(max(0.0, 1.0 - rotation[0, 0] + rotation[1, 1] - rotation[2, 2])) / 2.0,
                    rotation[0, 2] - rotation[2, 0])
    z = np.copysign(np.sqrt(max(0.0, 1.0 - rotation[0, 0] - rotation[1, 1] + rotation[2, 2])) / 2.0,
                    rotation[1, 0] - rotation[0, 1])
    return [float(x), float(y), float(z), float(w)]
