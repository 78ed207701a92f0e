"""``ibvs_record``: a node that records chosen topics to an MCAP file, as ``ros2 bag record -s mcap`` would.

Profile ``ros2``, schemas ``ros2msg`` (the full message definition), messages ``cdr`` exactly as received
(raw subscriptions: nothing is deserialized), so ``ros2 bag info/play`` on a real ROS 2 install and Foxglove
read the file. Topics that appear later are picked up (the graph is checked every second). Each
subscription takes its publishers' reliability (best effort for the camera streams). The file is finished
(summary, index) on SIGINT/SIGTERM; ``/diagnostics`` reports the messages and bytes written per topic.
"""
from __future__ import annotations

import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from ibvs_common.diagnostics import DiagnosticsPublisher
from ibvs_common.msg_definitions import MessageDefinitionError, full_definition, message_class
from ibvs_common.node_runner import run_node
from ibvs_common.parameters import declare

DEFAULT_TOPICS = ["joint_states", "scara/joint_velocity_cmd", "features/stereo", "target/prediction",
                  "ibvs/step", "ibvs/status", "sim/target_pose", "/diagnostics"]
COMPRESSIONS = {"none": CompressionType.NONE, "lz4": CompressionType.LZ4, "zstd": CompressionType.ZSTD}


class RecorderNode(Node):
    """Raw CDR of the chosen topics into one MCAP file."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__("ibvs_recorder", **node_options)
        self.topics = list(dict.fromkeys(
            self.resolve_topic_name(topic) for topic in
            declare(self, "topics", DEFAULT_TOPICS, "topics to record (relative names resolve in the recorder's "
                    "namespace)", read_only=True)))
        output = declare(self, "output", "", "MCAP file to write (default: recording_<time>.mcap here)",
                         read_only=True) or time.strftime("recording_%Y%m%d_%H%M%S.mcap")
        compression = declare(self, "compression", "lz4", "chunk compression", choices=tuple(COMPRESSIONS),
                              read_only=True)
        self.path = Path(output)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb")
        self._writer = Writer(self._file, compression=COMPRESSIONS[compression])
        self._writer.start(profile="ros2", library="ibvs_record")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.counts: Counter = Counter()
        self.bytes: Counter = Counter()
        self._diagnostics = DiagnosticsPublisher(self, "recorder")
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self._subscribe_new_topics, clock=steady)
        self.create_timer(1.0, self._report, clock=steady)
        self._subscribe_new_topics()

    def _subscribe_new_topics(self) -> None:
        types = dict(self.get_topic_names_and_types())
        for topic in self.topics:
            if topic in self._channels or topic not in types:
                continue
            type_name = types[topic][0]
            try:
                definition = full_definition(type_name)
            except MessageDefinitionError as exc:
                self.get_logger().error(f"cannot record {topic}: {exc}", throttle_duration_sec=10.0)
                continue
            if type_name not in self._schemas:
                self._schemas[type_name] = self._writer.register_schema(type_name, "ros2msg", definition.encode())
            self._channels[topic] = self._writer.register_channel(topic, "cdr", self._schemas[type_name])
            self.create_subscription(message_class(type_name), topic,
                                     lambda data, t=topic: self._write(t, data), self._qos(topic), raw=True)
            self.get_logger().info(f"recording {topic} [{type_name}]")

    def _qos(self, topic: str) -> QoSProfile:
        publishers = self.get_publishers_info_by_topic(topic)
        if any(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for p in publishers):
            return qos_profile_sensor_data
        return QoSProfile(depth=100)

    def _write(self, topic: str, data: bytes) -> None:
        now = time.time_ns()
        self.counts[topic] += 1
        self.bytes[topic] += len(data)
        self._writer.add_message(self._channels[topic], log_time=now, data=data, publish_time=now,
                                 sequence=self.counts[topic])

    def _report(self) -> None:
        missing = [t for t in self.topics if t not in self._channels]
        values = {f"{t} messages": self.counts[t] for t in self._channels} | {
            "file": str(self.path), "megabytes": f"{sum(self.bytes.values()) / 1e6:.2f}",
            "waiting_for": ",".join(missing)}
        self._diagnostics.publish("ok", f"recording {len(self._channels)}/{len(self.topics)} topics", values)

    def on_shutdown(self) -> None:
        """Finish the file (summary and index), so readers see every message."""
        self._writer.finish()
        self._file.close()


def main(args: Sequence[str] | None = None) -> int:
    """Run the recorder until SIGINT/SIGTERM."""
    return run_node(RecorderNode, args)
