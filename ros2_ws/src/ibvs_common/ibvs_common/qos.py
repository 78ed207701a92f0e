"""The QoS of the per-frame pipeline topics on the receiving side: only the newest frame is kept.

A node that falls behind (a busy core) then skips the stale frames instead of working through a queue of
them, so that its output is about the latest image; images keep the sensor-data reliability (best effort).
"""
from __future__ import annotations

from rclpy.qos import HistoryPolicy, QoSProfile, qos_profile_sensor_data

LATEST_FRAME = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1)
"""Reliable, newest only: features, predictions."""

LATEST_IMAGE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=qos_profile_sensor_data.reliability,
                          durability=qos_profile_sensor_data.durability)
"""Sensor data (best effort), newest only: images."""
