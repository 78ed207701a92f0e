"""Helper process for test_transport: publishes 640x480 rgb8 images at 15 Hz on /transport_test/image."""
import sys

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image

from ibvs_common.node_runner import run_node


class LargeImagePublisher(Node):
    def __init__(self, reliability: str) -> None:
        super().__init__("large_image_publisher")
        policy = ReliabilityPolicy.BEST_EFFORT if reliability == "best_effort" else ReliabilityPolicy.RELIABLE
        self._publisher = self.create_publisher(Image, "/transport_test/image",
                                                QoSProfile(depth=5, reliability=policy))
        self._count = 0
        self.create_timer(1.0 / 15.0, self._publish)

    def _publish(self) -> None:
        image = Image(height=480, width=640, encoding="rgb8", step=640 * 3)
        pixels = np.full((480, 640, 3), self._count % 256, dtype=np.uint8)
        image.data = pixels.tobytes()
        image.header.frame_id = str(self._count)
        self._publisher.publish(image)
        self._count += 1


if __name__ == "__main__":
    raise SystemExit(run_node(lambda: LargeImagePublisher(sys.argv[1])))
