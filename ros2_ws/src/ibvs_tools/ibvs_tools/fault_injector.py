"""``ibvs_fault_injector``: a node between the camera driver and ``stereo_camera`` that spoils the image stream.

It subscribes to ``/stereo/{left,right}/image_raw`` and ``camera_info``, and republishes them on
``/faults/{left,right}/...``; ``stereo_camera`` and the tracker (on the raw pair) are started remapped onto
those topics. The faults are parameters that can be changed at run time, and they act only between
``start_s`` and ``start_s + duration_s`` of image time (``duration_s`` < 0: until the end):
- ``drop_rate``: this fraction of pairs is lost;
- ``delay_s`` ± ``jitter_s``: pairs are delivered late (wall time, for realtime runs);
- ``desync_frames``: the right image is N frames older than the left, with the left's stamp;
- ``noise_std``: Gaussian noise in grey levels;
- ``blur_sigma``: Gaussian blur in px;
- ``brightness``: a gain on the image (sudden lighting change);
- ``occlusion``: a grey box over this fraction of the width, centred on the image (partial occlusion);
- ``blank``: the target leaves the view (a uniform grey image).
"""
from __future__ import annotations

import heapq
import itertools
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

import cv2
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image

from ibvs_common.diagnostics import DiagnosticsPublisher
from ibvs_common.image_conversion import from_image_msg, to_image_msg
from ibvs_common.node_runner import run_node
from ibvs_common.parameters import declare
from ibvs_common.stamps import stamp_to_seconds
from ibvs_common.synchronizer import ExactTimeSynchronizer

FAULTS = {"drop_rate": (0.0, 0.0, 1.0), "delay_s": (0.0, 0.0, 5.0), "jitter_s": (0.0, 0.0, 5.0),
          "desync_frames": (0, 0, 30), "noise_std": (0.0, 0.0, 100.0), "blur_sigma": (0.0, 0.0, 20.0),
          "brightness": (1.0, 0.0, 5.0), "occlusion": (0.0, 0.0, 1.0)}


def spoil(image: np.ndarray, faults: dict, rng: np.random.Generator) -> np.ndarray:
    """The image with the photometric faults applied (uint8 in and out)."""
    out = image.astype(np.float32)
    if faults["blank"]:
        return np.full_like(image, 128)
    if faults["blur_sigma"] > 0.0:
        out = cv2.GaussianBlur(out, (0, 0), faults["blur_sigma"])
    out *= faults["brightness"]
    if faults["noise_std"] > 0.0:
        out += rng.normal(0.0, faults["noise_std"], out.shape)
    if faults["occlusion"] > 0.0:
        width = image.shape[1]
        half = int(width * faults["occlusion"] / 2)
        out[:, width // 2 - half:width // 2 + half] = 128.0
    return np.clip(out, 0, 255).astype(np.uint8)


class FaultInjectorNode(Node):
    """Republishes the stereo stream with the configured faults."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__("fault_injector", **node_options)
        for name, (default, low, high) in FAULTS.items():
            declare(self, name, default, f"fault: {name}", minimum=low, maximum=high)
        declare(self, "blank", False, "fault: the target leaves the view (uniform grey images)")
        declare(self, "start_s", 0.0, "image time at which the faults start (s)", minimum=0.0, maximum=1e9)
        declare(self, "duration_s", -1.0, "how long they last (s); < 0: until the end", minimum=-1.0, maximum=1e9)
        self.rng = np.random.default_rng(declare(self, "seed", 0, "random seed", minimum=0, maximum=2**31 - 1))
        self._image_pubs = {side: self.create_publisher(Image, f"faults/{side}/image_raw", qos_profile_sensor_data)
                            for side in ("left", "right")}
        self._info_pubs = {side: self.create_publisher(CameraInfo, f"faults/{side}/camera_info", qos_profile_sensor_data)
                           for side in ("left", "right")}
        self._sync = ExactTimeSynchronizer(("left", "right"), self._on_pair)
        self._infos: dict[str, CameraInfo] = {}
        for side in ("left", "right"):
            self.create_subscription(Image, f"stereo/{side}/image_raw", lambda m, s=side: self._sync.add(s, m),
                                     qos_profile_sensor_data)
            self.create_subscription(CameraInfo, f"stereo/{side}/camera_info",
                                     lambda m, s=side: self._infos.__setitem__(s, m), qos_profile_sensor_data)
        self._history: deque[Image] = deque(maxlen=31)
        self._queue: list = []
        self._order = itertools.count()
        self.counts = {"pairs": 0, "dropped": 0, "delayed": 0, "spoiled": 0}
        self._diagnostics = DiagnosticsPublisher(self, "faults")
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.002, self._release_due, clock=steady)
        self.create_timer(1.0, self._report, clock=steady)

    def _faults(self) -> dict:
        return {name: self.get_parameter(name).value for name in (*FAULTS, "blank")}

    def _active(self, stamp_s: float) -> bool:
        start, duration = self.get_parameter("start_s").value, self.get_parameter("duration_s").value
        return stamp_s >= start and (duration < 0.0 or stamp_s < start + duration)

    def _on_pair(self, left: Image, right: Image) -> None:
        self.counts["pairs"] += 1
        self._history.append(right)
        stamp_s = stamp_to_seconds(left.header.stamp)
        faults = self._faults()
        if not self._active(stamp_s) or set(self._infos) != {"left", "right"}:
            self._publish(left, right)
            return
        if self.rng.random() < faults["drop_rate"]:
            self.counts["dropped"] += 1
            return
        if faults["desync_frames"] > 0 and len(self._history) > faults["desync_frames"]:
            old = self._history[-1 - faults["desync_frames"]]
            right = Image(header=right.header, height=old.height, width=old.width, encoding=old.encoding,
                          is_bigendian=old.is_bigendian, step=old.step, data=old.data)
        images = [self._spoiled(msg, faults) for msg in (left, right)]
        delay = faults["delay_s"] + (self.rng.uniform(-1.0, 1.0) * faults["jitter_s"] if faults["jitter_s"] else 0.0)
        if delay > 0.0:
            self.counts["delayed"] += 1
            heapq.heappush(self._queue, (time.monotonic() + delay, next(self._order), images))
            return
        self._publish(*images)

    def _spoiled(self, msg: Image, faults: dict) -> Image:
        if faults["noise_std"] == 0.0 and faults["blur_sigma"] == 0.0 and faults["brightness"] == 1.0 and \
                faults["occlusion"] == 0.0 and not faults["blank"]:
            return msg
        self.counts["spoiled"] += 1
        return to_image_msg(spoil(from_image_msg(msg), faults, self.rng), msg.encoding, msg.header)

    def _release_due(self) -> None:
        now = time.monotonic()
        while self._queue and self._queue[0][0] <= now:
            _, _, images = heapq.heappop(self._queue)
            self._publish(*images)

    def _publish(self, left: Image, right: Image) -> None:
        for side, msg in (("left", left), ("right", right)):
            info = self._infos.get(side)
            if info is not None:
                info.header = msg.header
                self._info_pubs[side].publish(info)
            self._image_pubs[side].publish(msg)

    def _report(self) -> None:
        self._diagnostics.publish("warn" if self.counts["dropped"] or self.counts["spoiled"] else "ok",
                                  "injecting faults", {**self.counts, **self._faults()})


def main(args: Sequence[str] | None = None) -> int:
    """Run the injector until SIGINT/SIGTERM."""
    return run_node(FaultInjectorNode, args)
