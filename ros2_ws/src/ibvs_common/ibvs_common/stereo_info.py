"""The rectified stereo pair as its camera_info messages describe it, and the rig's ROS parameters.

A rectified pair (``/stereo/{left,right}/camera_info_rect``) is one pinhole camera ``P_left`` with the
right camera ``baseline`` metres along x (``P_right[0, 3] = -fx * baseline``); ``R_left`` rotates the left
camera's optical frame to the rectified one. Every node that reasons in the rectified frame reads the
pair through :func:`rectified_pair` and the rig through :func:`declare_rig`, so they agree.
"""
from __future__ import annotations

import numpy as np
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo

from ibvs_common.parameters import declare
from ibvs_core.errors import IbvsInputError
from scara_description.camera import PinholeCamera
from scara_description.stereo_rig import StereoRig, default_mount
from scara_description.transforms import homogeneous


def subscribe_rectified_camera_info(node: Node) -> dict[str, CameraInfo]:
    """The latest ``/stereo/{left,right}/camera_info_rect`` by side, kept up to date by subscriptions."""
    infos: dict[str, CameraInfo] = {}
    for side in ("left", "right"):
        node.create_subscription(CameraInfo, f"stereo/{side}/camera_info_rect",
                                 lambda msg, s=side: infos.__setitem__(s, msg), qos_profile_sensor_data)
    return infos


def rectified_pair(left: CameraInfo, right: CameraInfo, width: int = 0, height: int = 0) -> tuple[PinholeCamera, float]:
    """The rectified camera and the baseline (m) of a pair; ``width``/``height`` stand in for a zero size."""
    baseline = -right.p[3] / right.p[0] if right.p[0] > 0.0 else 0.0
    if not np.isfinite(baseline) or baseline <= 0.0:
        raise IbvsInputError(f"camera_info_rect of the right camera has no positive baseline (P[0,3] = {right.p[3]})")
    return PinholeCamera(left.p[0], left.p[5], left.p[2], left.p[6], left.width or width, left.height or height), baseline


def flange_to_rectified_left(rig: StereoRig, left: CameraInfo) -> np.ndarray:
    """The left rectified optical frame in the flange frame (the rig's left camera turned by ``R_left^T``)."""
    return rig.flange_to_left @ homogeneous(np.array(left.r, dtype=float).reshape(3, 3).T, np.zeros(3))


def declare_rig(node: Node) -> StereoRig:
    """The rig from the read-only parameters ``rig_offset``, ``rig_baseline``, ``rig_verge_angle``."""
    offset = declare(node, "rig_offset", list(default_mount()[:3, 3]), "rig centre in the flange frame (m)",
                     read_only=True)
    return StereoRig(baseline=declare(node, "rig_baseline", 0.06, "nominal baseline (m)", minimum=0.01, maximum=1.0,
                                      read_only=True),
                     verge_angle=declare(node, "rig_verge_angle", 0.0, "toe-in angle (rad)", minimum=0.0, maximum=1.0,
                                         read_only=True),
                     flange_to_rig=homogeneous(np.eye(3), np.array(offset, dtype=float)))
