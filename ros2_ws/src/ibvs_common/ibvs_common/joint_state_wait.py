"""Frames that wait, in order, for the joint state of their stamp (rclpy: a wall-clock timer polls).

A frame's features and the robot's joint state come on two topics, from two publishers. Which one a node
sees first depends on the transport and on the executor (the events executor runs them in arrival order,
the single-threaded one in creation order), so a node that took "the latest joint state" would sometimes
take the one before the image's. Waiting for a
joint state stamped at or after the frame's stamp (at most ``wait_s``, wall) makes the answer depend on
the stamps alone: in lockstep, a run is then reproduced to the last digit.
"""
from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from scara_description.joint_history import JointHistory

POLL_PERIOD_S = 0.01


class JointStateWait:
    """Hands each frame to ``process`` once ``history`` covers its stamp, or after ``wait_s`` of waiting.
    ``waited`` counts the frames that came before their joint state, ``expired`` those processed without it."""

    def __init__(self, node: Node, history: JointHistory, wait_s: float, process: Callable[[Any], None]) -> None:
        self.history, self.wait_s, self.process = history, wait_s, process
        self.waited = self.expired = 0
        self._waiting: deque[tuple[float, float, Any]] = deque()
        self._timer = node.create_timer(POLL_PERIOD_S, self.flush, clock=Clock(clock_type=ClockType.STEADY_TIME),
                                        autostart=False)

    def add(self, stamp_s: float, frame: Any) -> None:
        """Queue a frame stamped ``stamp_s`` and process what is ready."""
        self._waiting.append((time.monotonic(), stamp_s, frame))
        self.waited += not self.history.covers(stamp_s)
        self.flush()

    def flush(self) -> None:
        """Process the frames whose joint state has come, or that have waited ``wait_s``, oldest first; call it
        when a joint state arrives. The timer that polls runs only while a frame waits."""
        while self._waiting:
            arrived, stamp_s, frame = self._waiting[0]
            if not self.history.covers(stamp_s):
                if time.monotonic() - arrived < self.wait_s:
                    if self._timer.is_canceled():
                        self._timer.reset()
                    return
                self.expired += 1
            self._waiting.popleft()
            self.process(frame)
        self._timer.cancel()
