"""The latest camera_info kept from its serialized stream, converted only when its content changes."""
import numpy as np
from rclpy.serialization import serialize_message
from sensor_msgs.msg import CameraInfo

from ibvs_common.stamps import seconds_to_stamp
from ibvs_common.stereo_info import LatestCameraInfo


def info_bytes(stamp_s: float, fx: float = 500.0, frame_id: str = "left_optical") -> bytes:
    info = CameraInfo(width=640, height=480, distortion_model="plumb_bob", d=[0.1, 0.0, 0.0, 0.0, 0.0],
                      k=[fx, 0.0, 320.0, 0.0, fx, 240.0, 0.0, 0.0, 1.0],
                      p=[fx, 0.0, 320.0, 0.0, 0.0, fx, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    info.header.stamp, info.header.frame_id = seconds_to_stamp(stamp_s), frame_id
    return serialize_message(info)


def test_an_unchanged_camera_info_moves_only_the_stamp_and_a_changed_one_is_converted_again():
    infos: dict[str, CameraInfo] = {}
    keep = LatestCameraInfo(infos, "left")
    keep(info_bytes(1.0))
    first = infos["left"]
    assert first.p[0] == 500.0 and first.header.stamp.sec == 1 and first.d[0] == 0.1
    keep(info_bytes(2.5))
    assert infos["left"] is first
    assert (first.header.stamp.sec, first.header.stamp.nanosec) == (2, 500_000_000)
    keep(info_bytes(3.0, fx=510.0))
    assert infos["left"] is not first and infos["left"].p[0] == 510.0 and infos["left"].header.stamp.sec == 3
    keep(info_bytes(4.0, fx=510.0, frame_id="right_optical"))
    assert infos["left"].header.frame_id == "right_optical"
    np.testing.assert_array_equal(infos["left"].k, [510.0, 0.0, 320.0, 0.0, 510.0, 240.0, 0.0, 0.0, 1.0])
