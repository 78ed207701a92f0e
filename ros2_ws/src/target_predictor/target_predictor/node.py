"""rclpy face of the target predictor: matched features and joint states in, predicted features out.

Subscribes ``/features/stereo``, ``/joint_states`` and the rectified camera_info; publishes
``/target/prediction`` (the prediction cloud of :mod:`ibvs_common.feature_cloud`: features predicted at
the look-ahead time with their target-motion image velocity ``de/dt`` and position sigma), stamped with
the image's stamp (so in lockstep the controller's answer still names the frame), and its health on
``/diagnostics`` (estimator, innovation, NIS, rejected outliers, resets, look-ahead, compute time). The part is
predicted at the look-ahead time with the estimator's model (a CA filter's acceleration, an EKF's turn) and
projected into the camera as it was at the image stamp: the camera's own motion over the horizon is the
controller's to add, from the joint velocities it has commanded.
The estimator and its noise settings change at run time (the tracks restart).
"""
from __future__ import annotations

import time
from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState, PointCloud2

from ibvs_common.diagnostics import DiagnosticsPublisher
from ibvs_common.feature_cloud import FeatureCloudError, from_cloud, to_prediction_cloud
from ibvs_common.joint_state_wait import JointStateWait
from ibvs_common.node_runner import run_node
from ibvs_common.parameters import declare
from ibvs_common.qos import LATEST_FRAME
from ibvs_common.stamps import LatencyEstimate, StageLatency, age_s, stamp_to_seconds
from ibvs_common.stereo_info import (
    declare_rig,
    flange_to_rectified_left,
    rectified_pair,
    subscribe_rectified_camera_info,
)
from ibvs_core.errors import IbvsInputError
from ibvs_core.features import TargetPrediction
from scara_description.joint_history import JointHistory
from scara_description.kinematics import InvalidJointStateError, ScaraKinematics, reorder_joint_state
from target_predictor.estimators import ESTIMATORS, EstimatorSettings
from target_predictor.table_tracker import TableTracker

ESTIMATOR_PARAMETERS = ("measurement_std", "pixel_std", "acceleration_std", "turn_acceleration_std", "gate",
                        "loss_timeout", "forgetting", "max_rejections", "jerk_std", "manoeuvre_jerk_std", "jump_acceleration_std",
                        "mode_switch_probability", "velocity_std", "velocity_correlation_time")


class TargetPredictorNode(Node):
    """KF / EKF / RLS / CA / IMM / OU prediction of the target's features, ego-motion removed through forward
    kinematics."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__("target_predictor", **node_options)
        self.kinematics = ScaraKinematics()
        self.rig = declare_rig(self)
        self.estimator = declare(self, "estimator", "ekf", "none, kf, ekf, rls, ca, imm or ou "
                                 "(changeable at run time)",
                                 choices=ESTIMATORS)
        self.lookahead = declare(self, "lookahead_s", -1.0, "how far after the image stamp the part is predicted (s), "
                                 "seen from the camera as it was at the stamp (the controller adds the camera's "
                                 "own motion); < 0: the measured pipeline latency", minimum=-1.0, maximum=1.0)
        defaults = EstimatorSettings()
        declare(self, "pixel_std", defaults.pixel_std, "image noise of a matched feature (px) per coordinate, "
                "propagated through the triangulation into each measurement's covariance; 0: measurement_std",
                minimum=0.0, maximum=20.0)
        declare(self, "measurement_std", defaults.measurement_std, "table-position noise of a feature (m) when "
                "pixel_std is 0", minimum=1e-6, maximum=0.1)
        declare(self, "acceleration_std", defaults.acceleration_std, "white-noise acceleration (m/s^2)",
                minimum=1e-6, maximum=10.0)
        declare(self, "turn_acceleration_std", defaults.turn_acceleration_std, "EKF turn-rate noise (rad/s^2)",
                minimum=1e-6, maximum=100.0)
        declare(self, "jerk_std", defaults.jerk_std, "CA model's white-noise jerk (m/s^3); the IMM's smooth model",
                minimum=1e-6, maximum=100.0)
        declare(self, "manoeuvre_jerk_std", defaults.manoeuvre_jerk_std, "the IMM's manoeuvre model's white-noise "
                "jerk (m/s^3)", minimum=1e-6, maximum=100.0)
        declare(self, "jump_acceleration_std", defaults.jump_acceleration_std, "the IMM's velocity-jump model's "
                "white-noise acceleration (m/s^2)", minimum=1e-6, maximum=100.0)
        declare(self, "mode_switch_probability", defaults.mode_switch_probability, "IMM: probability of leaving a "
                "model per update (split between the other two)", minimum=1e-4, maximum=0.6)
        declare(self, "velocity_std", defaults.velocity_std, "OU model: the part's velocity spread per axis (m/s)",
                minimum=1e-6, maximum=10.0)
        declare(self, "velocity_correlation_time", defaults.velocity_correlation_time, "OU model: time in which the "
                "part's velocity forgets itself (s; large: the constant-velocity model)", minimum=1e-3, maximum=100.0)
        declare(self, "gate", defaults.gate, "NIS above which a measurement is an outlier (11.62: chi-square, "
                "2 dof, 99.7 %; the default is looser, as a manoeuvre's innovations exceed the noise's)",
                minimum=1.0, maximum=1e6)
        declare(self, "loss_timeout", defaults.loss_timeout, "seconds without a measurement before a track resets",
                minimum=0.01, maximum=10.0)
        declare(self, "forgetting", defaults.forgetting, "RLS forgetting factor per sample", minimum=0.5,
                maximum=1.0)
        declare(self, "max_rejections", defaults.max_rejections, "outliers in a row after which a track restarts",
                minimum=1, maximum=1000)
        self.settings = self._estimator_settings({})
        self.add_on_set_parameters_callback(self._on_parameters)
        self.tracker: TableTracker | None = None
        self.history = JointHistory()
        self.latency = LatencyEstimate()
        self.stage = StageLatency("prediction")
        self.counters: Counter = Counter()
        self.last_frame = {"mean_nis": 0.0, "mean_innovation_mm": 0.0, "tracked": 0}
        self.create_subscription(PointCloud2, "features/stereo", self._on_features, LATEST_FRAME)
        self.create_subscription(JointState, "joint_states", self._on_joints, 50)
        self.infos = subscribe_rectified_camera_info(self)
        self._prediction_pub = self.create_publisher(PointCloud2, "target/prediction", 10)
        self._diagnostics = DiagnosticsPublisher(self, "prediction")
        self.create_timer(1.0, self._report, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._frames = JointStateWait(self, self.history, declare(
            self, "joint_state_wait_s", 0.05, "wait this long (wall s) for the joint state of a frame's stamp "
            "before extrapolating the last one", minimum=0.0, maximum=0.5, read_only=True), self._process)

    def _estimator_settings(self, changed: dict) -> EstimatorSettings:
        return EstimatorSettings(**{name: changed.get(name, self.get_parameter(name).value)
                                    for name in ESTIMATOR_PARAMETERS})

    def _on_parameters(self, parameters) -> SetParametersResult:
        changed = {p.name: p.value for p in parameters}
        if "estimator" in changed and changed["estimator"] not in ESTIMATORS:
            return SetParametersResult(successful=False, reason=f"estimator must be one of {ESTIMATORS}")
        if "lookahead_s" in changed:
            self.lookahead = float(changed["lookahead_s"])
        if "estimator" in changed or set(changed) & set(ESTIMATOR_PARAMETERS):
            self.estimator = changed.get("estimator", self.estimator)
            self.settings = self._estimator_settings(changed)
            if self.tracker is not None:
                self.tracker.configure(self.estimator, self.settings)
        return SetParametersResult(successful=True)

    def _on_joints(self, msg: JointState) -> None:
        try:
            q, qdot = reorder_joint_state(msg.name, msg.position, msg.velocity, self.kinematics.joint_names)
        except InvalidJointStateError:
            self.counters["bad_joint_states"] += 1
            return
        self.history.add(stamp_to_seconds(msg.header.stamp), q, np.zeros(len(q)) if qdot is None else qdot)
        self._frames.flush()

    def _camera_pose(self, q: np.ndarray) -> np.ndarray:
        return self.kinematics.forward(q) @ flange_to_rectified_left(self.rig, self.infos["left"])

    def _on_features(self, msg: PointCloud2) -> None:
        """Frames wait (in order) for the joint state of their stamp, so the camera pose is interpolated, not
        extrapolated: the result then does not depend on which topic's message came first."""
        self._frames.add(stamp_to_seconds(msg.header.stamp), msg)

    def _process(self, msg: PointCloud2) -> None:
        started = time.perf_counter()
        try:
            features = from_cloud(msg)
        except FeatureCloudError as exc:
            self.counters["bad_feature_cloud"] += 1
            self.get_logger().warn(f"feature cloud dropped: {exc}", throttle_duration_sec=2.0)
            return
        t = stamp_to_seconds(msg.header.stamp)
        count = len(features.ids)
        if self.tracker is None or self.tracker.count != count:
            self.tracker = TableTracker(self.estimator, count, self.settings)
        self.latency.add(age_s(self.get_clock(), t))
        q = self.history.at(t)
        untracked = TargetPrediction(features, np.zeros((count, 2)), np.zeros((count, 2)), np.full(count, np.nan),
                                     np.zeros(count, dtype=bool))
        if q is None or set(self.infos) != {"left", "right"}:
            self.counters["no_joint_state" if q is None else "no_camera_info"] += 1
            self._prediction_pub.publish(to_prediction_cloud(untracked, msg.header))
            return
        try:
            camera, baseline = rectified_pair(self.infos["left"], self.infos["right"])
            base_t_camera = self._camera_pose(q)
            report = self.tracker.update(t, features, base_t_camera, camera, baseline)
            horizon = self.lookahead if self.lookahead >= 0.0 else self.latency.value
            prediction = self.tracker.predict(t + horizon, base_t_camera, camera, baseline, features)
        except IbvsInputError as exc:
            self.counters["estimator_errors"] += 1
            self.get_logger().warn(f"no prediction: {exc}", throttle_duration_sec=2.0)
            prediction = untracked
            report = None
        self._prediction_pub.publish(to_prediction_cloud(prediction, msg.header))
        self.stage.add(age_s(self.get_clock(), t), started)
        self.counters["frames"] += 1
        if report is not None:
            self.counters["rejected_outliers"] += report.rejected
            self.last_frame = {"mean_nis": report.mean_nis, "mean_innovation_mm": 1e3 * report.mean_innovation,
                               "tracked": int(prediction.tracked.sum())}
            manoeuvre = self.tracker.manoeuvre_probability
            if manoeuvre is not None:
                self.last_frame["manoeuvre_probability"] = manoeuvre

    def _report(self) -> None:
        tracker = self.tracker
        values = {"estimator": self.estimator, **self.counters, **{k: f"{v:.3f}" if isinstance(v, float) else v
                                                                  for k, v in self.last_frame.items()},
                  "resets": tracker.reset_count if tracker else 0, "features": tracker.count if tracker else 0,
                  "latency_s": f"{self.latency.value:.4f}", "frames_before_joint_state": self._frames.waited,
                  "joint_state_waits_expired": self._frames.expired,
                  "lookahead_s": f"{self.lookahead if self.lookahead >= 0 else self.latency.value:.4f}",
                  **self.stage.values()}
        if tracker is None or self.counters["frames"] == 0:
            self._diagnostics.publish("warn", "waiting for features, joint states and camera_info", values)
        elif self.estimator != "none" and self.last_frame["tracked"] == 0:
            self._diagnostics.publish("warn", "LOST: no feature tracked", values)
        else:
            self._diagnostics.publish("ok", f"{self.estimator}: {self.last_frame['tracked']} features tracked",
                                      values)


def main(args: Sequence[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM."""
    return run_node(TargetPredictorNode, args)
