"""rclpy face of stereo_camera: raw pairs in (topics, USB or files), rectified pairs out.

Publishes, as image_proc does, ``/stereo/{left,right}/image_rect`` (mono8: the greyscale is rectified, a third
of the colour's cost) and ``/stereo/{left,right}/image_rect_color`` (the input's colour encoding), both with
sensor-data QoS and each rectified only while someone subscribes, and ``/stereo/{left,right}/camera_info_rect``
(K = rectified P[:3, :3], D = 0, R = the rectifying rotation, P with ``Tx = -fx b`` on the right), all of a
pair with the stamp of the raw pair. With ``source: topics`` each raw camera_info pair gives the
camera_info_rect pair, and the raw images are subscribed only while someone subscribes to a rectified one.
With a USB or files source it also publishes the raw pair (``image_raw``) with its ``camera_info`` (each
camera's K and D, the rectifying R and P). Calibration comes
from camera_info YAML files plus an extrinsics file, or, with ``source: topics`` and no files, from the
incoming camera_info of a parallel rig (K, D of each camera; baseline from the right camera's ``P[3] = -fx b``).
"""
from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from ibvs_common.diagnostics import DiagnosticsPublisher
from ibvs_common.image_conversion import from_image_msg, to_image_msg
from ibvs_common.node_runner import run_node
from ibvs_common.parameters import declare
from ibvs_common.qos import LATEST_IMAGE
from ibvs_common.stamps import StageLatency, age_s, stamp_to_seconds
from ibvs_common.synchronizer import ExactTimeSynchronizer
from ibvs_core.image_encoding import ImageConversionError, to_grey
from stereo_camera.calibration_io import (
    CalibrationError,
    CameraCalibration,
    StereoExtrinsics,
    load_camera_info_yaml,
    load_extrinsics_yaml,
)
from stereo_camera.rectification import StereoRectifier
from stereo_camera.sources import FileStereoSource, SourceError, UsbSettings, UsbStereoSource

SIDES = ("left", "right")


def calibration_from_camera_info(msg: CameraInfo, name: str) -> CameraCalibration:
    """A calibration from a raw CameraInfo message (K, D, R, P as given)."""
    return CameraCalibration(name, msg.width, msg.height, np.array(msg.k).reshape(3, 3),
                             msg.distortion_model or "plumb_bob", np.array(msg.d, dtype=float),
                             np.array(msg.r).reshape(3, 3), np.array(msg.p).reshape(3, 4))


def camera_info_msg(calibration: CameraCalibration, header: Header) -> CameraInfo:
    """CameraInfo of a calibration."""
    return CameraInfo(header=header, width=calibration.width, height=calibration.height,
                      distortion_model=calibration.distortion_model, d=[float(v) for v in calibration.distortion],
                      k=calibration.camera_matrix.reshape(-1).tolist(), r=calibration.rectification.reshape(-1).tolist(),
                      p=calibration.projection.reshape(-1).tolist())


class StereoCameraNode(Node):
    """Rectifies stereo pairs from one of three sources."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__("stereo_camera", **node_options)
        self.source = declare(self, "source", "topics", "where raw pairs come from", choices=("topics", "usb", "files"),
                              read_only=True)
        files = [declare(self, name, "", description, read_only=True) for name, description in (
            ("left_calibration", "left camera_info YAML (empty: from camera_info, topics only)"),
            ("right_calibration", "right camera_info YAML"), ("extrinsics", "stereo extrinsics YAML"))]
        self.alpha = declare(self, "alpha", 0.0, "rectification scaling: 0 crops to valid pixels, 1 keeps all",
                             minimum=0.0, maximum=1.0, read_only=True)
        self.files_path = declare(self, "files_path", "", "folder of left*/right* pairs, or 'left.mp4,right.mp4' "
                                  "(source: files)", read_only=True)
        self.rate = declare(self, "rate", 30.0, "capture/replay rate for usb and files (Hz)", minimum=0.1,
                            maximum=120.0, read_only=True)
        self.usb = UsbSettings(
            left_device=declare(self, "usb_left_device", "/dev/video0", "left V4L2 device", read_only=True),
            right_device=declare(self, "usb_right_device", "/dev/video2", "right V4L2 device", read_only=True),
            side_by_side=declare(self, "usb_side_by_side", False, "one device delivering both halves", read_only=True),
            width=declare(self, "usb_width", 640, "capture width per camera", minimum=160, maximum=4096, read_only=True),
            height=declare(self, "usb_height", 480, "capture height", minimum=120, maximum=4096, read_only=True),
            fps=self.rate,
            exposure=declare(self, "usb_exposure", -1.0, "manual exposure (-1 = auto)", minimum=-1.0, maximum=10000.0,
                             read_only=True),
            capture_latency=declare(self, "usb_capture_latency", 0.0, "measured exposure-to-grab delay subtracted "
                                    "from the grab time when the driver gives no timestamp (s)", minimum=0.0,
                                    maximum=1.0, read_only=True))
        self.rectifier: StereoRectifier | None = None
        self.rectified: tuple[CameraCalibration, CameraCalibration] | None = None
        self.raw: tuple[CameraCalibration, CameraCalibration] | None = None
        self.pair_id = ""
        if all(files):
            self._set_calibration(load_camera_info_yaml(files[0]), load_camera_info_yaml(files[1]),
                                  load_extrinsics_yaml(files[2]))
        elif any(files) or self.source != "topics":
            raise CalibrationError("left_calibration, right_calibration and extrinsics must all be given "
                                   "(only source 'topics' may take the calibration from camera_info)")
        self.counters = {"pairs": 0, "rejected": 0, "last_error": "", "camera_errors": 0}
        self._rect_pubs = {side: self.create_publisher(Image, f"stereo/{side}/image_rect", qos_profile_sensor_data)
                           for side in SIDES}
        self._colour_pubs = {side: self.create_publisher(Image, f"stereo/{side}/image_rect_color",
                                                         qos_profile_sensor_data) for side in SIDES}
        self._info_pubs = {side: self.create_publisher(CameraInfo, f"stereo/{side}/camera_info_rect",
                                                       qos_profile_sensor_data) for side in SIDES}
        self._diagnostics = DiagnosticsPublisher(self, "rectification")
        self.create_timer(1.0, self._report, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._camera_infos: dict[str, CameraInfo] = {}
        self._capture = None
        self.stage = StageLatency("rectified")
        self._image_subscriptions: list = []
        if self.source == "topics":
            self._image_sync = ExactTimeSynchronizer(SIDES, self._on_pair)
            self._info_sync = ExactTimeSynchronizer(SIDES, self._on_info_pair)
            for side in SIDES:
                self.create_subscription(CameraInfo, f"stereo/{side}/camera_info",
                                         lambda msg, s=side: self._info_sync.add(s, msg), qos_profile_sensor_data)
        else:
            self._raw_pubs = {side: self.create_publisher(Image, f"stereo/{side}/image_raw", qos_profile_sensor_data)
                              for side in SIDES}
            self._raw_info_pubs = {side: self.create_publisher(CameraInfo, f"stereo/{side}/camera_info",
                                                               qos_profile_sensor_data) for side in SIDES}
            self.create_timer(1.0 / self.rate, self._capture_pair, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _set_calibration(self, left: CameraCalibration, right: CameraCalibration, extrinsics: StereoExtrinsics) -> None:
        self.rectifier = StereoRectifier(left, right, extrinsics, alpha=self.alpha)
        self.rectified = self.rectifier.rectified_calibrations()
        self.raw = self.rectifier.raw_calibrations()
        self.pair_id = self.rectifier.pair_id
        self.get_logger().info(f"rectified pair {self.pair_id}: rectified fx {self.rectifier.fx:.1f} px, "
                               f"baseline {self.rectifier.baseline:.4f} m"
                               f"{'; maps are the identity, images passed through' if all(self.rectifier.identity) else ''}")

    def _calibration_from_topics(self) -> None:
        if set(self._camera_infos) != set(SIDES):
            raise CalibrationError("no camera_info received yet on both sides")
        left, right = (calibration_from_camera_info(self._camera_infos[s], s) for s in SIDES)
        tx = right.projection[0, 3]
        if tx >= 0.0:
            raise CalibrationError("right camera_info has no Tx = -fx*b in P: give calibration files for this rig")
        self._set_calibration(left, right, StereoExtrinsics(np.eye(3), np.array([tx / right.projection[0, 0], 0, 0])))

    def _fail(self, reason: str) -> None:
        self.counters["rejected"] += 1
        self.counters["last_error"] = reason
        self.get_logger().warn(reason, throttle_duration_sec=2.0)

    def _rectified_images_wanted(self) -> bool:
        return any(p.get_subscription_count() for p in (*self._rect_pubs.values(), *self._colour_pubs.values()))

    def _on_info_pair(self, left_msg: CameraInfo, right_msg: CameraInfo) -> None:
        """A raw pair's camera_info (source ``topics``): its camera_info_rect, and the raw images subscribed
        only while someone subscribes to a rectified image (image_proc's lazy subscription: a tracker that
        detects on the raw images leaves them to it alone)."""
        started = time.perf_counter()
        self._camera_infos = {"left": left_msg, "right": right_msg}
        try:
            if self.rectifier is None:
                self._calibration_from_topics()
        except CalibrationError as exc:
            self._fail(f"pair dropped: {exc}")
            return
        self._publish_infos(left_msg.header)
        wanted = self._rectified_images_wanted()
        if wanted and not self._image_subscriptions:
            self._image_subscriptions = [
                self.create_subscription(Image, f"stereo/{side}/image_raw",
                                         lambda msg, s=side: self._image_sync.add(s, msg), LATEST_IMAGE)
                for side in SIDES]
        elif not wanted and self._image_subscriptions:
            for subscription in self._image_subscriptions:
                self.destroy_subscription(subscription)
            self._image_subscriptions = []
        if not wanted:
            self.counters["pairs"] += 1
            self.stage.add(age_s(self.get_clock(), stamp_to_seconds(left_msg.header.stamp)), started)

    def _on_pair(self, left_msg: Image, right_msg: Image) -> None:
        started = time.perf_counter()
        try:
            if left_msg.encoding != right_msg.encoding:
                raise ImageConversionError(f"left is {left_msg.encoding}, right is {right_msg.encoding}")
            self._publish_images(from_image_msg(left_msg), from_image_msg(right_msg), left_msg.encoding,
                                 left_msg.header)
        except ImageConversionError as exc:
            self._fail(f"pair dropped: {exc}")
            return
        self.counters["pairs"] += 1
        self.stage.add(age_s(self.get_clock(), stamp_to_seconds(left_msg.header.stamp)), started)

    @staticmethod
    def _side_header(header: Header, side: str) -> Header:
        return Header(stamp=header.stamp, frame_id=header.frame_id.replace("left", side, 1) if side == "right"
                      else header.frame_id)

    def _publish_infos(self, header: Header) -> None:
        for side, calibration in zip(SIDES, self.rectified):
            self._info_pubs[side].publish(camera_info_msg(calibration, self._side_header(header, side)))

    def _publish_images(self, left: np.ndarray, right: np.ndarray, encoding: str, header: Header) -> None:
        """The pair's rectified images, each kind while someone subscribes to it."""
        subscribed = lambda publishers: any(p.get_subscription_count() for p in publishers.values())
        grey = self.rectifier.rectify(to_grey(left, encoding), to_grey(right, encoding)) \
            if subscribed(self._rect_pubs) else (None, None)
        colour_rect = self.rectifier.rectify(left, right) if encoding != "mono8" and subscribed(self._colour_pubs) \
            else (None, None)
        for side, image, colour_image in zip(SIDES, grey, colour_rect):
            if image is not None:
                self._rect_pubs[side].publish(to_image_msg(image, "mono8", self._side_header(header, side)))
            if colour_image is not None:
                self._colour_pubs[side].publish(to_image_msg(colour_image, encoding, self._side_header(header, side)))

    def _open(self) -> None:
        if self.source == "usb":
            self._capture = UsbStereoSource(self.usb)
        elif "," in self.files_path:
            self._capture = FileStereoSource.from_videos(*self.files_path.split(",", 1))
        else:
            self._capture = FileStereoSource(self.files_path)

    def _capture_pair(self) -> None:
        try:
            if self._capture is None:
                self._open()
            left, right, captured = self._capture.read()
        except SourceError as exc:
            self.counters["camera_errors"] += 1
            self._fail(f"{self.source} source: {exc}; retrying")
            if self._capture is not None:
                self._capture.close()
            self._capture = None
            return
        encoding = "bgr8" if left.ndim == 3 else "mono8"
        age = Duration(seconds=max(time.time() - captured, 0.0))
        header = Header(stamp=(self.get_clock().now() - age).to_msg(), frame_id="left_camera_optical_frame")
        for side, image, calibration in zip(SIDES, (left, right), self.raw):
            side_header = Header(stamp=header.stamp, frame_id=f"{side}_camera_optical_frame")
            self._raw_pubs[side].publish(to_image_msg(image, encoding, side_header))
            self._raw_info_pubs[side].publish(camera_info_msg(calibration, side_header))
        started = time.perf_counter()
        self._publish_images(left, right, encoding, header)
        self._publish_infos(header)
        self.counters["pairs"] += 1
        self.stage.add(age_s(self.get_clock(), stamp_to_seconds(header.stamp)), started)

    def _report(self) -> None:
        c = self.counters
        level = "ok" if c["pairs"] and not c["camera_errors"] else "warn" if c["pairs"] else "error"
        message = "rectifying" if c["pairs"] else c["last_error"] or "waiting for images"
        self._diagnostics.publish(level, message, {"source": self.source, "rectified_pair_id": self.pair_id,
                                                   **c, **self.stage.values()})

    def on_shutdown(self) -> None:
        """Release the cameras."""
        if self._capture is not None:
            self._capture.close()


def main(args: Sequence[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM."""
    return run_node(StereoCameraNode, args)
