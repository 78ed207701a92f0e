"""What taking a message costs a node: converted into Python by rclpy, against taken serialized.

In one process under the nodes' executor (``IBVS_EXECUTOR``, rclpy's ``EventsExecutor`` by default), a node
publishes a message and another node's subscription takes it; the figure is the wall time from just before
the publication to the end of the receiving callback, which holds what the node needs of the message:

- ``image``: a 640x480 rgb8 Image (the driver's ``image_raw``), its pixels as a numpy array
  (``from_image_msg``) from rclpy's Python message (for scale: the tracker takes two a frame);
- ``camera_info``: the same CameraInfo every time with a new stamp (as every frame's camera_info is), the
  message from rclpy, or kept by ``LatestCameraInfo`` (converted only when it changes: what the tracker,
  predictor and controller do, eight per frame);
- ``point_cloud``: a 4-feature cloud (``features/stereo``), the features from rclpy's message, or from the
  bytes deserialized by the controller only when it is the input in use (``skipped``: the other input).

The variants alternate message by message, so both see the same machine. Prints the median and p90 (us) of
each and writes JSON (default ``results/message_intake.json``).

    python benchmarks/message_intake.py [--messages 2000]
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
import rclpy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import CameraInfo, Image, PointCloud2

from ibvs_common.feature_cloud import from_cloud, to_cloud
from ibvs_common.image_conversion import from_image_msg, to_image_msg
from ibvs_common.node_runner import make_executor
from ibvs_common.qos import LATEST_FRAME, LATEST_IMAGE
from ibvs_common.ros_env import ros_environment
from ibvs_common.stamps import seconds_to_stamp
from ibvs_common.stereo_info import LatestCameraInfo
from ibvs_core.features import StereoFeatures
from ibvs_core.files import write_atomically


def sample_messages() -> dict[str, object]:
    """One message of each kind, as the simulated pipeline sends them."""
    rng = np.random.default_rng(0)
    image = to_image_msg(rng.integers(0, 255, (480, 640, 3), dtype=np.uint8), "rgb8")
    image.header.frame_id = "stereo_left_optical_frame"
    info = CameraInfo(width=640, height=480, distortion_model="plumb_bob", d=[0.0] * 5,
                      k=[554.3, 0.0, 320.0, 0.0, 554.3, 240.0, 0.0, 0.0, 1.0],
                      r=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                      p=[554.3, 0.0, 320.0, -33.3, 0.0, 554.3, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    info.header.frame_id = "stereo_left_optical_frame"
    points = np.array([[-0.01, -0.01, 0.3], [0.01, -0.01, 0.3], [0.01, 0.01, 0.3], [-0.01, 0.01, 0.3]])
    left = 554.3 * points[:, :2] / points[:, 2:] + [320.0, 240.0]
    features = StereoFeatures(np.arange(4), np.ones(4, bool), left, left - [110.9, 0.0], points)
    return {"image": image, "camera_info": info, "point_cloud": to_cloud(features, image.header)}


class Intake:
    """The receiving side's ways of taking each kind, keyed ``(kind, variant)``; each ends with what the node
    uses of the message."""

    def __init__(self) -> None:
        self.infos: dict[str, CameraInfo] = {}
        self.kept_info = LatestCameraInfo(self.infos, "left")

    def handlers(self) -> dict[tuple[str, str], tuple[type, bool, object]]:
        """``(kind, variant) -> (message type, raw, callback)``."""
        return {("image", "rclpy"): (Image, False, from_image_msg),
                ("camera_info", "rclpy"): (CameraInfo, False, lambda msg: self.infos.__setitem__("right", msg)),
                ("camera_info", "kept"): (CameraInfo, True, self.kept_info),
                ("point_cloud", "rclpy"): (PointCloud2, False, from_cloud),
                ("point_cloud", "serialized"): (PointCloud2, True,
                                                lambda data: from_cloud(deserialize_message(data, PointCloud2))),
                ("point_cloud", "skipped"): (PointCloud2, True, lambda data: None)}


def measure(messages: int) -> dict[str, dict[str, float]]:
    """Median and p90 (us) of publication -> callback done, per kind and variant."""
    rclpy.init()
    try:
        sender, receiver = rclpy.create_node("intake_sender"), rclpy.create_node("intake_receiver")
        executor = make_executor()
        executor.add_node(sender)
        executor.add_node(receiver)
        intake, done, samples = Intake(), [], {}
        publishers = {}
        for (kind, variant), (kind_type, raw, handle) in intake.handlers().items():
            topic = f"intake/{kind}_{variant}"
            qos = LATEST_IMAGE if kind == "image" else LATEST_FRAME
            receiver.create_subscription(kind_type, topic, lambda msg, h=handle: (h(msg), done.append(
                time.perf_counter())), qos, raw=raw)
            publishers[kind, variant] = sender.create_publisher(kind_type, topic, qos)
            samples[kind, variant] = []
        deadline = time.monotonic() + 20.0
        while any(p.get_subscription_count() == 0 for p in publishers.values()) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        message_of = sample_messages()
        for index in range(messages):
            for key, publisher in publishers.items():
                msg = message_of[key[0]]
                msg.header.stamp = seconds_to_stamp(1.0 + index / 30.0)
                done.clear()
                started = time.perf_counter()
                publisher.publish(msg)
                while not done and time.perf_counter() - started < 1.0:
                    executor.spin_once(timeout_sec=0.1)
                if done and index >= messages // 10:
                    samples[key].append(done[0] - started)
        executor.shutdown()
        sender.destroy_node()
        receiver.destroy_node()
    finally:
        rclpy.try_shutdown()
    return {f"{kind} {variant}": {"median_us": 1e6 * float(np.median(values)),
                                  "p90_us": 1e6 * float(np.percentile(values, 90)), "samples": len(values)}
            for (kind, variant), values in samples.items()}


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=2000, help="messages of each kind and variant")
    parser.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID (default: a free one)")
    parser.add_argument("--json", type=Path, default=Path("results/message_intake.json"))
    args = parser.parse_args(argv)
    os.environ.update(ros_environment(domain_id=args.domain_id))
    figures = measure(args.messages)
    for name, values in figures.items():
        print(f"{name:26s} median {values['median_us']:8.1f} us, p90 {values['p90_us']:8.1f} us "
              f"({values['samples']} messages)")
    write_atomically(args.json, json.dumps({"messages": args.messages, "executor": os.environ.get(
        "IBVS_EXECUTOR", "events"), "figures": figures}, indent=2))
    print(f"message_intake: {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
