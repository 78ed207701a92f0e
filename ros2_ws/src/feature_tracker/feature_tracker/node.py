"""rclpy face of feature_tracker: stereo pairs in (raw, or rectified), matched and triangulated features out.

Subscribes to the raw pair (``stereo/*/image_raw`` with its ``camera_info``) and rectifies only the detected
points (:mod:`feature_tracker.raw_points`), or with ``input_images: rectified`` to the rectified greyscale pair
(``stereo/*/image_rect``; ``image_rect_color`` for the colour blob target); the rectified pair is
``stereo/*/camera_info_rect`` either way. Publishes ``/features/stereo`` (PointCloud2, fields of
:mod:`ibvs_common.feature_cloud`, header = the left image's), ``/features/debug_image`` (rgb8 overlay of the
image detected on, drawn only while someone subscribes) and per-second ``/diagnostics``. Each image is
searched in a window around the features it last held (:mod:`feature_tracker.region`), whole when they are lost.
"""
from __future__ import annotations

import dataclasses
import time
from collections import Counter
from collections.abc import Sequence
from typing import Any

import cv2
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image, PointCloud2

from feature_tracker.matching import MatchingSettings, match_and_triangulate
from feature_tracker.preprocessing import DetectionImage
from feature_tracker.raw_points import PointRectifier, point_rectifier
from feature_tracker.region import RegionOfInterestDetector, RegionSettings
from feature_tracker.targets import TARGET_MODELS, ArucoTarget, BlobTarget, make_target
from ibvs_common.diagnostics import DiagnosticsPublisher
from ibvs_common.feature_cloud import to_cloud
from ibvs_common.image_conversion import from_image_msg, to_image_msg
from ibvs_common.node_runner import run_node
from ibvs_common.parameters import declare
from ibvs_common.qos import LATEST_IMAGE
from ibvs_common.stamps import StageLatency, age_s, stamp_to_seconds
from ibvs_common.stereo_info import rectified_pair, subscribe_latest_camera_info, subscribe_rectified_camera_info
from ibvs_common.synchronizer import ExactTimeSynchronizer
from ibvs_core.errors import IbvsInputError
from ibvs_core.image_encoding import ImageConversionError, to_bgr
from scara_description.camera import PinholeCamera

TRACK_CHOICES = ("part", "fixture")
INPUT_CHOICES = ("rectified", "raw")

SIDES = ("left", "right")


class FeatureTrackerNode(Node):
    """Detects the target in both rectified images, matches and triangulates its features."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__("feature_tracker", **node_options)
        model = declare(self, "target_model", "aruco", "target model", choices=TARGET_MODELS, read_only=True)
        parameters = {
            "aruco": lambda: {"dictionary": declare(self, "aruco_dictionary", "DICT_4X4_50", "ArUco/AprilTag dictionary",
                                                    read_only=True),
                              "marker_id": declare(self, "aruco_id", 0, "the part's marker id (changeable at run "
                                                   "time)",
                                                   minimum=0, maximum=1023)},
            "round_part": lambda: {"ring_holes": declare(self, "ring_holes", 4, "holes around the centre", minimum=3,
                                                         maximum=12, read_only=True)},
            "blob": lambda: {"hsv_low": tuple(declare(self, "blob_hsv_low", [0, 120, 70], "HSV lower bound",
                                                      read_only=True)),
                             "hsv_high": tuple(declare(self, "blob_hsv_high", [10, 255, 255], "HSV upper bound",
                                                       read_only=True))},
        }[model]()
        self.part_target = make_target(model, **parameters)
        self.fixture_target = ArucoTarget(
            dictionary=declare(self, "fixture_dictionary", "DICT_4X4_50", "dictionary of the fixture's marker",
                               read_only=True),
            marker_id=declare(self, "fixture_marker_id", 1, "the fixture's marker (followed to place)", minimum=0,
                              maximum=1023, read_only=True))
        track = declare(self, "track", "part", "what to follow: the part (its target model) or the fixture's "
                        "marker (changeable at run time: the controller switches to place)", choices=TRACK_CHOICES)
        self.target = self.fixture_target if track == "fixture" else self.part_target
        self.region = RegionSettings(
            margin_px=declare(self, "roi_margin_px", 24.0, "smallest margin of the search window around the last "
                              "features (px)", minimum=0.0, maximum=1000.0, read_only=True),
            margin_fraction=declare(self, "roi_margin_fraction", 0.5, "margin as a fraction of the features' extent",
                                    minimum=0.0, maximum=10.0, read_only=True),
            full_search_every=declare(self, "roi_full_search_every", 0, "search the whole image every N frames "
                                      "anyway (0: only when the window loses a feature)", minimum=0, maximum=100000,
                                      read_only=True))
        self.use_windows = declare(self, "roi_search", True, "search a window around the last features (whole "
                                   "image when lost); false: every image whole", read_only=True)
        self._detectors = self._make_detectors()
        self._geometry: tuple | None = None
        self.add_on_set_parameters_callback(self._on_parameters)
        self.denoise = declare(self, "wavelet_denoise", False, "2D DWT denoising before detection (paper)")
        self.sharpen = declare(self, "sharpen", 0.0, "unsharp-mask amount before detection (0 = off)",
                               minimum=0.0, maximum=5.0)
        self.matching = MatchingSettings(
            row_tolerance=declare(self, "row_tolerance", 1.5, "max |v_l - v_r| of a match (px)", minimum=0.1,
                                  maximum=20.0),
            min_depth=declare(self, "min_depth", 0.05, "nearest accepted depth (m)", minimum=0.01, maximum=5.0),
            max_depth=declare(self, "max_depth", 1.0, "farthest accepted depth (m)", minimum=0.02, maximum=20.0))
        self.publish_debug = declare(self, "publish_debug_image", True, "publish the overlay image (drawn only "
                                     "while someone subscribes)")
        self._stats: Counter = Counter()
        self._last_cloud: PointCloud2 | None = None
        self.stage = StageLatency("features")
        self.raw_input = declare(self, "input_images", "raw", "detect on the raw pair (image_raw) and rectify only "
                                 "the feature points with camera_info's K, D and camera_info_rect's R, P, or on the "
                                 "rectified pair (stereo_camera's image_rect)", choices=INPUT_CHOICES,
                                 read_only=True) == "raw"
        self._infos = subscribe_rectified_camera_info(self)
        self._raw_infos: dict[str, CameraInfo] = subscribe_latest_camera_info(self, "camera_info") \
            if self.raw_input else {}
        self._sync = ExactTimeSynchronizer(SIDES, self._on_pair)
        self.needs_colour = isinstance(self.part_target, BlobTarget)
        stream = "image_raw" if self.raw_input else "image_rect_color" if self.needs_colour else "image_rect"
        for side in SIDES:
            self.create_subscription(Image, f"stereo/{side}/{stream}", lambda m, s=side: self._sync.add(s, m),
                                     LATEST_IMAGE)
        self._cloud_pub = self.create_publisher(PointCloud2, "features/stereo", 10)
        self._debug_pub = self.create_publisher(Image, "features/debug_image", qos_profile_sensor_data)
        self._diagnostics = DiagnosticsPublisher(self, "features")
        self.create_timer(1.0, self._report, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_parameters(self, parameters) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name == "track" and parameter.value not in TRACK_CHOICES:
                return SetParametersResult(successful=False, reason=f"track must be one of {TRACK_CHOICES}")
        for parameter in parameters:
            if parameter.name == "aruco_id" and isinstance(self.part_target, ArucoTarget):
                following_part = self.target is self.part_target
                self.part_target = ArucoTarget(dictionary=self.part_target.dictionary, marker_id=int(parameter.value))
                self.target = self.part_target if following_part else self.target
                self.get_logger().info(f"the part is now marker {parameter.value}")
            elif parameter.name == "track":
                self.target = self.fixture_target if parameter.value == "fixture" else self.part_target
                self.get_logger().info(f"now following the {parameter.value}")
        self._detectors = self._make_detectors()
        self._last_cloud = None
        return SetParametersResult(successful=True)

    def _make_detectors(self) -> dict[str, RegionOfInterestDetector]:
        """Fresh search windows for the current target (the first frame is searched whole; every frame without
        ``roi_search``)."""
        region = self.region if self.use_windows else dataclasses.replace(self.region, full_search_every=1)
        return {side: RegionOfInterestDetector(self.target, region) for side in SIDES}

    def _pair_geometry(self, width: int, height: int) -> tuple[PinholeCamera, float, dict[str, PointRectifier]]:
        """The rectified camera, the baseline and (raw input) each side's point rectifier, computed again only
        when a camera_info changes."""
        infos = [self._infos[side] for side in SIDES] + [self._raw_infos[side] for side in SIDES if self.raw_input]
        key = (width, height, *(tuple(field) for info in infos for field in (info.k, info.d, info.r, info.p)),
               *(info.width for info in infos), *(info.height for info in infos))
        if self._geometry is None or self._geometry[0] != key:
            camera, baseline = rectified_pair(self._infos["left"], self._infos["right"], width, height)
            rectifiers = {side: point_rectifier(self._raw_infos[side].k, self._raw_infos[side].d,
                                                self._infos[side].r, self._infos[side].p)
                          for side in SIDES if self.raw_input}
            self._geometry = key, (camera, baseline, rectifiers)
        return self._geometry[1]

    def _on_pair(self, left_msg: Image, right_msg: Image) -> None:
        """Features of one rectified pair. A pair seen again (a lockstep resend: the stamp of the last one) gets
        the same cloud again, not a second search: the search window has moved since, and a second answer
        could differ in the last digits, which would make a lockstep run depend on how often it was resent."""
        started = time.perf_counter()
        if self._last_cloud is not None and self._last_cloud.header.stamp == left_msg.header.stamp:
            self._stats["resent_pairs"] += 1
            self._cloud_pub.publish(self._last_cloud)
            return
        if set(self._infos) != set(SIDES) or self.raw_input and set(self._raw_infos) != set(SIDES):
            self._stats["waiting_for_camera_info"] += 1
            return
        debug = self.publish_debug and self._debug_pub.get_subscription_count() > 0
        try:
            images = [DetectionImage(from_image_msg(m), m.encoding, self.denoise, self.sharpen, self.needs_colour)
                      for m in (left_msg, right_msg)]
        except ImageConversionError as exc:
            self._stats["bad_image"] += 1
            self.get_logger().warn(f"pair dropped: {exc}", throttle_duration_sec=2.0)
            return
        if images[0].shape != images[1].shape:
            self._stats["size_mismatch"] += 1
            return
        height, width = images[0].shape
        try:
            camera, baseline, rectifiers = self._pair_geometry(width, height)
        except IbvsInputError:
            self._stats["no_baseline_in_camera_info"] += 1
            return
        detected = [self._detectors[side].detect(image) for side, image in zip(SIDES, images)]
        self._stats.update(f"{d.last_search}_searches" for d in self._detectors.values())
        left_px, right_px = (rectifiers[side].rectify(pixels) for side, pixels in zip(SIDES, detected)) \
            if self.raw_input else detected
        features, reasons = match_and_triangulate(left_px, right_px, camera, baseline, self.matching)
        self._last_cloud = to_cloud(features, left_msg.header)
        self._cloud_pub.publish(self._last_cloud)
        self.stage.add(age_s(self.get_clock(), stamp_to_seconds(left_msg.header.stamp)), started)
        self._stats.update(reasons)
        self._stats["frames"] += 1
        self._stats["features_matched"] += int(features.valid.sum())
        if debug:
            left = images[0]
            self._debug_pub.publish(to_image_msg(self._overlay(to_bgr(left.image, left.encoding), features, detected[0]),
                                                 "rgb8", left_msg.header))

    def _overlay(self, bgr: np.ndarray, features, detected: np.ndarray) -> np.ndarray:
        canvas = bgr.copy()
        for i, (u, v) in enumerate(detected):
            if not np.isfinite([u, v]).all():
                continue
            colour = (0, 200, 0) if features.valid[i] else (0, 0, 255)
            cv2.circle(canvas, (int(round(u)), int(round(v))), 4, colour, 1, cv2.LINE_AA)
            label = f"{self.target.feature_names[i]}"
            if features.valid[i]:
                label += f" z={features.points[i, 2]:.3f}"
            cv2.putText(canvas, label, (int(u) + 5, int(v) - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.35, colour, 1)
        return cv2.cvtColor(canvas, cv2.COLOR_BGR2RGB)

    def _report(self) -> None:
        frames = self._stats["frames"]
        expected = frames * len(self.target.feature_names)
        values = dict(self._stats) | self.stage.values()
        level = "ok" if frames and self._stats["features_matched"] == expected else "warn"
        if frames:
            message = f"{self._stats['features_matched']}/{expected} features matched in {frames} frames"
        elif self._stats["resent_pairs"]:
            message = f"no new pair; {self._stats['resent_pairs']} resent pairs answered with the last features"
        else:
            message = f"waiting for {'raw' if self.raw_input else 'rectified'} images"
        self._diagnostics.publish(level, message, values)
        self._stats.clear()


def main(args: Sequence[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM."""
    return run_node(FeatureTrackerNode, args)
