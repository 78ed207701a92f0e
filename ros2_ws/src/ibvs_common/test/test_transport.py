"""The shipped Fast DDS profile carries 640x480 images between processes (the default SHM segment drops them)."""
from pathlib import Path

import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image

from ibvs_testing import python_process, wait_until

HELPER = Path(__file__).with_name("large_image_publisher.py")
PROFILE_SEGMENT_BYTES = 16 * 1024 * 1024


def large_shm_segments():
    """Fast DDS shared-memory segments at least as large as the profile's (the default is 512 KiB)."""
    return [p for p in Path("/dev/shm").glob("fastrtps_*") if p.stat().st_size >= PROFILE_SEGMENT_BYTES]


@pytest.mark.parametrize("reliability", ["reliable", "best_effort"])
def test_full_vga_images_cross_processes(ros_env, probe, reliability):
    policy = ReliabilityPolicy.BEST_EFFORT if reliability == "best_effort" else ReliabilityPolicy.RELIABLE
    received = []
    probe.create_subscription(Image, "/transport_test/image", received.append, QoSProfile(depth=5, reliability=policy))
    with python_process(HELPER, ros_env, reliability) as publisher:
        assert wait_until(probe, lambda: probe.count_publishers("/transport_test/image") > 0, 20.0), publisher.lines
        assert wait_until(probe, lambda: len(received) >= 15, 10.0), \
            f"only {len(received)} images in 10 s; publisher said {publisher.lines}"
        assert publisher.poll() is None
        assert large_shm_segments(), "the shipped Fast DDS profile (16 MiB SHM segment) is not in effect"
    assert publisher.poll() == 0
    image = received[-1]
    assert (image.width, image.height, len(image.data)) == (640, 480, 640 * 480 * 3)
    assert bytes(image.data[:3]) == bytes([int(image.header.frame_id) % 256] * 3)
