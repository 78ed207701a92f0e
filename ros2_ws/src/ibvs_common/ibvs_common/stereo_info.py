"""The rectified stereo pair as its camera_info messages describe it, and the rig's ROS parameters.

A rectified pair (``/stereo/{left,right}/camera_info_rect``) is one pinhole camera ``P_left`` with the
right camera ``baseline`` metres along x (``P_right[0, 3] = -fx * baseline``); ``R_left`` rotates the left
camera's optical frame to the rectified one. Every node that reasons in the rectified frame reads the
pair through :func:`rectified_pair` and the rig through :func:`declare_rig`, so they agree.

A node that needs only the latest camera_info of a side (not the one of each image's stamp) keeps it with
:func:`subscribe_latest_camera_info`, which converts a message into Python only when its content changes:
camera_info comes with every frame and is the same frame after frame; its conversion costs ~0.3 ms a message in
a slow hour of this machine, against ~0.1 ms taken serialized (``benchmarks/message_intake.py``).
"""
from __future__ import annotations

import struct

import numpy as np
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import CameraInfo

from ibvs_common.parameters import declare
from ibvs_core.errors import IbvsInputError
from scara_description.camera import PinholeCamera
from scara_description.stereo_rig import StereoRig, default_mount
from scara_description.transforms import homogeneous

CDR_LITTLE_ENDIAN = b"\x00\x01"
_STAMP = struct.Struct("<iI")
_STAMP_END = 4 + _STAMP.size


class LatestCameraInfo:
    """The latest CameraInfo of a serialized stream, in ``infos[side]``: a message whose bytes after its stamp
    equal the last one's (the same calibration, frame_id and size) only moves the stored message's stamp; any
    other (or one not in little-endian CDR) is converted again."""

    def __init__(self, infos: dict[str, CameraInfo], side: str) -> None:
        self._infos, self._side = infos, side
        self._payload: bytes | None = None

    def __call__(self, data: bytes) -> None:
        payload = data[_STAMP_END:]
        info = self._infos.get(self._side)
        if info is not None and payload == self._payload and data[:2] == CDR_LITTLE_ENDIAN:
            info.header.stamp.sec, info.header.stamp.nanosec = _STAMP.unpack_from(data, 4)
            return
        self._infos[self._side] = deserialize_message(data, CameraInfo)
        self._payload = payload


def subscribe_latest_camera_info(node: Node, name: str) -> dict[str, CameraInfo]:
    """The latest ``stereo/{left,right}/<name>`` by side, kept up to date by subscriptions (see
    :class:`LatestCameraInfo`)."""
    infos: dict[str, CameraInfo] = {}
    for side in ("left", "right"):
        node.create_subscription(CameraInfo, f"stereo/{side}/{name}", LatestCameraInfo(infos, side),
                                 qos_profile_sensor_data, raw=True)
    return infos


def subscribe_rectified_camera_info(node: Node) -> dict[str, CameraInfo]:
    """The latest ``stereo/{left,right}/camera_info_rect`` by side."""
    return subscribe_latest_camera_info(node, "camera_info_rect")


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
