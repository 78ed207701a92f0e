"""rclpy face of the IBVS controller: matched features in, stamped joint velocity commands out.

Answers every ``/features/stereo`` message (or, with ``feedforward`` on, every ``/target/prediction``
message of the target predictor) while enabled, with a command stamped with that message's (= the
image's) stamp, once the joint state of that stamp has come (:mod:`ibvs_common.joint_state_wait`: at most
``joint_state_wait_s``): the servo law while SERVOING, joint-space moves in GRASP / PLACE, zero otherwise. With
``feedforward`` the law uses the predicted features and subtracts their target-motion velocity (Eq. 30);
``integral_gain`` > 0 adds the integral term of Eq. 31 with anti-windup. Both switch at run time.
Reports each step on ``/ibvs/step`` (DiagnosticArray: error norm, condition number, command, limit),
the state on ``/ibvs/status`` (std_msgs/String) and a summary on ``/diagnostics``.
"""
from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue, SetParametersResult
from rcl_interfaces.srv import SetParameters
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

from ibvs_common.diagnostics import DiagnosticsPublisher
from ibvs_common.feature_cloud import from_cloud, from_prediction_cloud
from ibvs_common.joint_state_wait import JointStateWait
from ibvs_common.node_runner import run_node
from ibvs_common.parameters import declare, declare_kinematics
from ibvs_common.qos import LATEST_FRAME
from ibvs_common.stamps import LatencyEstimate, StageLatency, age_s, stamp_to_seconds
from ibvs_common.stereo_info import (
    declare_rig,
    flange_to_rectified_left,
    rectified_pair,
    subscribe_rectified_camera_info,
)
from ibvs_controller.control_law import ErrorIntegral
from ibvs_controller.grasp import GraspSettings, observe_part
from ibvs_controller.interaction import stack_features
from ibvs_controller.servo import (
    INTERACTION_AT,
    MODES,
    MONO_DEPTHS,
    ServoSettings,
    ServoStep,
    delay_gain_cap,
    features_usable,
    servo_step,
)
from ibvs_controller.setpoint import SetPoint, SetPointError, load_setpoint, save_setpoint
from ibvs_controller.task import ServiceRequest, SwitchTarget, Task, TaskInputs, TaskSettings, TaskState
from ibvs_core.errors import IbvsInputError
from ibvs_core.features import StereoFeatures, TargetPrediction
from scara_description.camera import rectified_pair_id
from scara_description.joint_history import JointHistory
from scara_description.kinematics import InvalidJointStateError, reorder_joint_state

SERVO_PARAMETERS = ("mode", "mono_depth", "constant_depth", "interaction_at", "gain", "adaptive_gain",
                    "gain_at_zero", "gain_at_infinity", "gain_slope", "damping")


class IbvsControllerNode(Node):
    """Stereo / monocular IBVS of the SCARA with set-point teaching and the pick-and-place task."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__("ibvs_controller", **node_options)
        self.kinematics = declare_kinematics(self)
        servo = ServoSettings()
        declare(self, "mode", servo.mode, "stereo or mono IBVS", choices=MODES)
        declare(self, "mono_depth", servo.mono_depth, "depth of the mono law", choices=MONO_DEPTHS)
        declare(self, "constant_depth", servo.constant_depth, "depth of mono_depth constant (m)", minimum=0.02,
                maximum=5.0)
        declare(self, "interaction_at", servo.interaction_at, "features the interaction matrix is evaluated at",
                choices=INTERACTION_AT)
        declare(self, "gain", servo.gain, "constant gain lambda (1/s), used when adaptive_gain is off", minimum=0.01,
                maximum=30.0)
        declare(self, "adaptive_gain", servo.adaptive_gain, "ViSP's adaptive gain lambda(||e||_inf) instead of the "
                "constant gain")
        declare(self, "gain_at_zero", servo.gain_at_zero, "adaptive gain at zero error, l0 (1/s); keep l0 T below "
                "the delay's stability limit (docs/servo_tuning.md)", minimum=0.01, maximum=30.0)
        declare(self, "gain_at_infinity", servo.gain_at_infinity, "adaptive gain far from the goal, linf (1/s)",
                minimum=0.01, maximum=30.0)
        declare(self, "gain_slope", servo.gain_slope, "slope of the adaptive gain at zero error, l0' (1/(s px))",
                minimum=0.0, maximum=100.0)
        declare(self, "damping", servo.damping, "damping of the pseudo-inverse", minimum=0.0, maximum=1000.0)
        self.horizon_setting = declare(self, "actuation_horizon_s", -1.0, "how long after the image the command acts "
                                       "(s): the law takes the error then (ego-motion from the commanded joint "
                                       "velocities, the part's from its prediction); < 0: measured, the image -> "
                                       "command latency (smoothed) + driver_delay_s", minimum=-1.0, maximum=1.0)
        self.driver_delay = declare(self, "driver_delay_s", 0.0, "command -> applied by the driver (s), added to the "
                                    "measured latency (the driver reports applied_age_ms_median)", minimum=0.0,
                                    maximum=0.5)
        self.latency = LatencyEstimate()
        self.stage = StageLatency("command")
        self.feedforward = declare(self, "feedforward", False, "servo on /target/prediction with its de/dt "
                                   "feed-forward (Eq. 30) instead of /features/stereo")
        self.integral = ErrorIntegral(
            declare(self, "integral_gain", 0.0, "mu of the integral term, Eq. 31 (1/s^2); 0 = off", minimum=0.0,
                    maximum=20.0),
            declare(self, "integral_limit", 60.0, "anti-windup clamp of the integral term (px/s)", minimum=0.1,
                    maximum=1000.0))
        self.servo = self._servo_settings()
        self.setpoint_path = declare(self, "setpoint_file", "", "set-point YAML loaded at start-up and taught to")
        self.target_model = declare(self, "target_model", "aruco", "the tracker's target model (set-points record it)",
                                    read_only=True)
        self.task = Task(TaskSettings(
            converge_px=declare(self, "converge_px", 1.5, "largest point error of convergence (px)", minimum=0.05,
                                maximum=50.0),
            converge_hold_s=declare(self, "converge_hold_s", 0.3, "time below converge_px (s)", minimum=0.0,
                                    maximum=10.0),
            auto_grasp=declare(self, "auto_grasp", False, "after convergence: descend, grasp, place"),
            grasp_attempts=declare(self, "grasp_attempts", 3, "grasps tried when the suction finds nothing (lift, "
                                   "servo on the part again); then FAULT", minimum=1, maximum=10),
            grasp_offset=tuple(declare(self, "grasp_offset", [0.0, 0.06, 0.0],
                                       "tool move from the servo pose to the grasp, flange frame (m, z = descent)")),
            place_joints=tuple(declare(self, "place_joints", [0.0, 0.0, 0.0, 0.0], "taught joints above the fixture")),
            place_check_tolerance=declare(self, "place_check_tolerance", 0.001, "after placing, look at the part "
                                          "again: placed further than this from where the tool released it (m), "
                                          "it is picked and placed again (0: no check)", minimum=0.0, maximum=0.05),
            place_check_yaw_tolerance=declare(self, "place_check_yaw_tolerance", 0.0175, "the check's yaw "
                                              "tolerance (rad)", minimum=0.001, maximum=0.5),
            place_attempts=declare(self, "place_attempts", 2, "placements tried while the check finds the part off; "
                                   "then FAULT", minimum=1, maximum=10),
            place_check_timeout_s=declare(self, "place_check_timeout_s", 5.0, "a check that has not converged "
                                          "on the part this long after switching to it ends unchecked "
                                          "(IDLE:done, unchecked) (s)", minimum=0.5, maximum=60.0),
            place_stall_s=declare(self, "place_stall_s", 0.5, "a place descent whose quill comes no closer to the "
                                  "place height for this long releases there (s)", minimum=0.05, maximum=10.0),
            enable_at_s=declare(self, "enable_at_s", -1.0, "enable the servo at the first frame stamped at or after "
                                "this time (s; reproducible trials in lockstep); < 0: off", minimum=-1.0, maximum=1e9,
                                read_only=True)), kinematics=self.kinematics, grasp_settings=self._grasp_settings())
        if self.setpoint_path and Path(self.setpoint_path).is_file():
            self.task.pick_setpoint = self._load_setpoint(self.setpoint_path)
        place_file = declare(self, "place_setpoint_file", "", "set-point on the fixture's marker (placing)")
        if place_file and Path(place_file).is_file():
            self.task.place_setpoint = load_setpoint(place_file)
        self.rig = declare_rig(self)
        if declare(self, "enabled", False, "servo from start-up"):
            self.task.enable(True)
        tracker = declare(self, "tracker_node", "feature_tracker", "node whose track parameter is switched to the "
                          "fixture to place", read_only=True)
        self._tracker_parameters = self.create_client(SetParameters, f"{tracker}/set_parameters")
        self._pending: tuple[ServiceRequest, object] | None = None
        self.add_on_set_parameters_callback(self._on_parameters)
        self.q: np.ndarray | None = None
        self.joint_history = JointHistory()
        self.last_features = None
        self.last_stamp: float | None = None
        self.counters = {"steps": 0, "lost": 0, "faults": 0, "stale_frames": 0, "last_fault": ""}
        self.last_answer: np.ndarray | None = None
        self.last_step: dict[str, str] = {}
        self._frames = JointStateWait(self, self.joint_history, declare(
            self, "joint_state_wait_s", 0.05, "wait this long (wall s) for the joint state of a frame's stamp "
            "before answering with the last one", minimum=0.0, maximum=0.5, read_only=True),
            lambda frame: self._answer(*frame))
        self.create_subscription(PointCloud2, "features/stereo", self._on_features, LATEST_FRAME, raw=True)
        self.create_subscription(PointCloud2, "target/prediction", self._on_prediction, LATEST_FRAME, raw=True)
        self.create_subscription(JointState, "joint_states", self._on_joints, 10)
        self.infos = subscribe_rectified_camera_info(self)
        self._command_pub = self.create_publisher(JointState, "scara/joint_velocity_cmd", 10)
        self._status_pub = self.create_publisher(String, "ibvs/status", 10)
        self._step_pub = self.create_publisher(DiagnosticArray, "ibvs/step", 10)
        self._gripper = self.create_client(SetBool, "scara/gripper")
        self.create_service(SetBool, "ibvs/enable", self._on_enable)
        self.create_service(Trigger, "ibvs/teach_setpoint", self._on_teach)
        self._diagnostics = DiagnosticsPublisher(self, "servo")
        self.create_timer(1.0, self._report, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _grasp_settings(self) -> GraspSettings:
        """The approach to the (moving) part: gains and tolerances (read-only parameters)."""
        defaults = GraspSettings()
        return GraspSettings(
            gain=declare(self, "grasp_gain", defaults.gain, "gain of the tool's x, y, yaw following the part (1/s)",
                         minimum=0.1, maximum=30.0, read_only=True),
            descent_gain=declare(self, "grasp_descent_gain", defaults.descent_gain, "gain of the quill's descent to "
                                 "the part (1/s; its speed is also bounded by braking within the acceleration limit)",
                                 minimum=0.1, maximum=100.0, read_only=True),
            overshoot=declare(self, "grasp_overshoot", defaults.overshoot, "how far the quill may go past the grasp "
                              "height (m; it brakes for it though each command holds a frame)", minimum=0.0,
                              maximum=0.01, read_only=True),
            blind_height=declare(self, "grasp_blind_height", defaults.blind_height, "the quill waits this high above "
                                 "the grasp height (m) until the tool is over the part, then descends the blind "
                                 "rest in one go (0: off; the tool hides the part below ~7-9 cm)", minimum=0.0,
                                 maximum=0.2, read_only=True),
            descend_within=declare(self, "grasp_descend_within", defaults.descend_within, "the quill descends "
                                   "fully once the tool is this close to over the part (m)", minimum=0.001,
                                   maximum=0.2, read_only=True),
            position_tolerance=declare(self, "grasp_position_tolerance", defaults.position_tolerance, "grip once "
                                       "the tool is this close to over the part (m), plus the part's travel in a "
                                       "frame ...", minimum=1e-4, maximum=0.01, read_only=True),
            height_tolerance=declare(self, "grasp_height_tolerance", defaults.height_tolerance, "... and this close "
                                     "to the grasp height (m)", minimum=1e-4, maximum=0.01, read_only=True),
            yaw_tolerance=declare(self, "grasp_yaw_tolerance", defaults.yaw_tolerance, "... and to its yaw (rad)",
                                  minimum=1e-4, maximum=0.2, read_only=True),
            yaw_blend=declare(self, "grasp_yaw_blend", defaults.yaw_blend, "how much each measured part yaw moves the "
                              "estimate (0: keep the converged flange's yaw; > 0 follows a spinning part)",
                              minimum=0.0, maximum=1.0, read_only=True))

    def _servo_settings(self) -> ServoSettings:
        return ServoSettings(**{name: self.get_parameter(name).value for name in SERVO_PARAMETERS})

    def _on_parameters(self, parameters) -> SetParametersResult:
        named = {p.name: p.value for p in parameters}
        if "feedforward" in named:
            self.feedforward = bool(named["feedforward"])
        if "actuation_horizon_s" in named:
            self.horizon_setting = float(named["actuation_horizon_s"])
        if {"integral_gain", "integral_limit"} & set(named):
            self.integral = ErrorIntegral(named.get("integral_gain", self.integral.gain),
                                          named.get("integral_limit", self.integral.limit))
        changed = {p.name: p.value for p in parameters if p.name in SERVO_PARAMETERS}
        if not changed:
            return SetParametersResult(successful=True)
        values = {name: self.get_parameter(name).value for name in SERVO_PARAMETERS} | changed
        try:
            self.servo = ServoSettings(**values)
        except IbvsInputError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _on_joints(self, msg: JointState) -> None:
        try:
            self.q, qdot = reorder_joint_state(msg.name, msg.position, msg.velocity, self.kinematics.joint_names)
        except InvalidJointStateError as exc:
            self._count_fault(str(exc))
            return
        self.joint_history.add(stamp_to_seconds(msg.header.stamp), self.q, np.zeros(4) if qdot is None else qdot)
        self._frames.flush()

    def _on_features(self, data: bytes) -> None:
        """Both inputs come serialized: only the one ``feedforward`` selects is converted."""
        if not self.feedforward:
            self._queue(deserialize_message(data, PointCloud2), from_cloud)

    def _on_prediction(self, data: bytes) -> None:
        if self.feedforward:
            self._queue(deserialize_message(data, PointCloud2), from_prediction_cloud)

    def _queue(self, msg: PointCloud2, unpack) -> None:
        self._frames.add(stamp_to_seconds(msg.header.stamp), (msg, unpack))

    def _answer(self, msg: PointCloud2, unpack) -> None:
        """One frame's command. A frame seen again (a lockstep resend) gets the same answer, not a second step
        of the task; an older frame than the last one (stale) gets none."""
        started = time.perf_counter()
        stamp = msg.header.stamp
        now = stamp_to_seconds(stamp)
        if self.last_stamp is not None and now <= self.last_stamp:
            if now == self.last_stamp and self.last_answer is not None:
                self._publish_command(self.last_answer, stamp)
            else:
                self.counters["stale_frames"] += 1
            return
        self.latency.add(age_s(self.get_clock(), now))
        period = 1.0 / 30.0 if self.last_stamp is None else now - self.last_stamp
        self.last_stamp = now
        velocity, servoed = np.zeros(4), None
        try:
            received = unpack(msg)
            prediction = received if isinstance(received, TargetPrediction) else None
            features = received.features if prediction is not None else received
            self.last_features = features
            velocity, servoed = self._step(features, now, min(period, 0.2), prediction)
        except IbvsInputError as exc:
            self._count_fault(str(exc))
            self.task.on_bad_input()
            self.get_logger().warn(f"zero command: {exc}", throttle_duration_sec=2.0)
        self.last_answer = velocity
        self._publish_command(velocity, stamp, started)
        if servoed is not None:
            self._report_step(servoed, stamp)
        self._status_pub.publish(String(data=self.task.status))

    def _step(self, features: StereoFeatures, now: float, period: float,
              prediction: TargetPrediction | None) -> tuple[np.ndarray, ServoStep | None]:
        """One step of the task, with the servo law evaluated on this frame's features: the command, and the
        servo step to report on ``ibvs/step`` (published after the command, which is on the loop's path)."""
        ready = set(self.infos) == {"left", "right"}
        if ready and self.task.servoing:
            self._check_pair()

        def servo(setpoint: SetPoint) -> ServoStep:
            camera, baseline = rectified_pair(self.infos["left"], self.infos["right"])
            feed_forward = None if prediction is None else \
                stack_features(prediction.velocity_left, prediction.velocity_right, self.servo.mode)
            size = stack_features(features.left, features.right, self.servo.mode).size
            step = servo_step(features, setpoint, self.q, self.servo, self.kinematics, camera, baseline,
                              flange_to_rectified_left(self.rig, self.infos["left"]), period,
                              target_feature_velocity=feed_forward, integral_term=self.integral.term(size),
                              horizon=self.horizon(), previous_velocity=self.task.last_command,
                              max_gain=delay_gain_cap(self.horizon()))
            self.integral.add(step.error, period, step.command.limited_by != "none")
            return step

        part = None
        q_then = self.joint_history.at(now)  # the camera as it was at the image (realtime: ~100 ms ago)
        if ready and self.q is not None and self.task.observes_part:
            camera, _ = rectified_pair(self.infos["left"], self.infos["right"])
            base_t_camera = self.kinematics.forward(self.q if q_then is None else q_then) @ \
                flange_to_rectified_left(self.rig, self.infos["left"])
            observed = features
            if prediction is not None:
                # the predictor's tracked features stand in for the measured ones while the part is out of view
                observed = replace(features, valid=prediction.tracked & np.isfinite(features.points).all(axis=1))
            part = observe_part(now, observed, base_t_camera, camera,
                                None if prediction is None else prediction.velocity_left)
        inputs = TaskInputs(now=now, q=self.q, features_usable=bool(features_usable(features, self.servo).all()),
                            ready=ready, period=period, part=part, max_gain=delay_gain_cap(self.horizon()),
                            q_image=q_then)
        step = self.task.step(inputs, servo)
        if not step.servo_active:
            self.integral.reset()
        if step.lost:
            self.counters["lost"] += 1
        if step.servo is not None:
            self.counters["steps"] += 1
        if step.request is not None:
            self._call(step.request, now)
        return step.command, step.servo

    def horizon(self) -> float:
        """The actuation horizon of this step (s): the parameter, or the measured latency + the driver's delay."""
        if self.horizon_setting >= 0.0:
            return self.horizon_setting
        return self.latency.value + self.driver_delay

    def _call(self, request: ServiceRequest, now: float) -> None:
        """Send the task's service request (one call at a time) and hand the answer back to the task."""
        if self._pending is None:
            client = self._tracker_parameters if isinstance(request, SwitchTarget) else self._gripper
            if not client.service_is_ready():
                return
            if isinstance(request, SwitchTarget):
                value = ParameterValue(type=ParameterType.PARAMETER_STRING,
                                       string_value="fixture" if request.fixture else "part")
                future = client.call_async(SetParameters.Request(parameters=[Parameter(name="track", value=value)]))
            else:
                future = client.call_async(SetBool.Request(data=request.on))
            self._pending = (request, future)
            return
        pending_request, future = self._pending
        if not future.done():
            return
        self._pending = None
        result = future.result()
        if isinstance(pending_request, SwitchTarget):
            success = bool(result.results) and result.results[0].successful
            if not success:
                self._count_fault(f"the tracker refused to follow the {'fixture' if pending_request.fixture else 'part'}")
        else:
            success = bool(result.success)
        self.task.answer(pending_request, success, now, self.q)

    def _count_fault(self, message: str) -> None:
        self.counters["faults"] += 1
        self.counters["last_fault"] = message

    def _report_step(self, step: ServoStep, stamp) -> None:
        command = step.command
        self.last_step = {"error_norm_px": f"{command.error_norm:.3f}", "max_point_error_px":
                          f"{step.max_point_error_px:.3f}", "mean_point_error_px": f"{step.mean_point_error_px:.3f}",
                          "condition_number": f"{command.condition_number:.2f}",
                          "gain": f"{step.gain:.3f}", "qdot": " ".join(f"{v:.5f}" for v in command.velocity),
                          "limited_by": command.limited_by, "velocity_scale": f"{command.velocity_scale:.3f}",
                          "position_limited": ",".join(command.position_limited),
                          "feedforward": str(self.feedforward).lower(), "integral_gain": f"{self.integral.gain:g}",
                          "image_to_command_ms": f"{1e3 * self.latency.value:.2f}",
                          "actuation_horizon_ms": f"{1e3 * self.horizon():.2f}"}
        status = DiagnosticStatus(name="ibvs_controller: step", level=DiagnosticStatus.OK, message=self.task.state.value,
                                  values=[KeyValue(key=k, value=v) for k, v in self.last_step.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = stamp
        self._step_pub.publish(array)

    def _publish_command(self, velocity: np.ndarray, stamp, started: float | None = None) -> None:
        msg = JointState(name=list(self.kinematics.joint_names), velocity=[float(v) for v in velocity])
        msg.header.stamp = stamp
        self._command_pub.publish(msg)
        self.stage.add(age_s(self.get_clock(), stamp_to_seconds(stamp)), started)

    def _load_setpoint(self, path: str) -> SetPoint:
        setpoint = load_setpoint(path)
        if setpoint.target_model and setpoint.target_model != self.target_model:
            raise SetPointError(f"{path}: set-point of target model {setpoint.target_model!r}, "
                                f"the controller expects {self.target_model!r}")
        return setpoint

    def _check_pair(self) -> None:
        """Refuse set-points taught with another rectified pair than the one the cameras describe now."""
        pair = rectified_pair_id(self.infos["left"].p, self.infos["right"].p)
        for name, setpoint in (("set-point", self.task.pick_setpoint), ("place set-point", self.task.place_setpoint)):
            if setpoint is not None and setpoint.calibration_id and setpoint.calibration_id != pair:
                raise SetPointError(f"{name} taught with rectified pair {setpoint.calibration_id}, "
                                    f"the cameras are pair {pair}: teach it again")

    def _on_enable(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        if request.data and set(self.infos) == {"left", "right"}:
            try:
                self._check_pair()
            except SetPointError as exc:
                response.success, response.message = False, str(exc)
                return response
        response.success, response.message = self.task.enable(request.data)
        return response

    def _on_teach(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        features = self.last_features
        if features is None or not features.valid.all() or set(self.infos) != {"left", "right"}:
            response.success, response.message = False, "the target is not fully seen in both images"
            return response
        setpoint = SetPoint(left=features.left.copy(), right=features.right.copy(), points=features.points.copy(),
                            target_model=self.target_model,
                            calibration_id=rectified_pair_id(self.infos["left"].p, self.infos["right"].p))
        self.task.pick_setpoint = setpoint
        message = "set-point taught"
        if self.setpoint_path:
            try:
                save_setpoint(setpoint, self.setpoint_path)
                message += f" and saved to {self.setpoint_path}"
            except OSError as exc:
                message += f" (not saved: {exc})"
        response.success, response.message = True, message
        return response

    def _report(self) -> None:
        state = self.task.state
        level = "error" if state == TaskState.FAULT else "warn" if state == TaskState.LOST else "ok"
        saved = self.setpoint_path or "(taught, unsaved)"
        error = self.task.placement_error
        task = {"phase": self.task.phase, "placements": self.task.place_attempts_made,
                "placement_error_mm": "none" if error is None else f"{1e3 * error[0]:.2f}",
                "placement_yaw_error_deg": "none" if error is None else f"{np.degrees(error[1]):.2f}",
                "setpoint": saved if self.task.pick_setpoint else "none"}
        self._diagnostics.publish(level, state.value, {**self.counters, **self.last_step, **self.stage.values(),
                                                       "frames_before_joint_state": self._frames.waited,
                                                       "joint_state_waits_expired": self._frames.expired, **task})

    def on_shutdown(self) -> None:
        """The last word to the driver: a zero command."""
        self._publish_command(np.zeros(4), self.get_clock().now().to_msg())


def main(args: Sequence[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM."""
    return run_node(IbvsControllerNode, args)
