"""``ibvs_pick_place``: the simulated stereo-IBVS pick and place (or tracking) through the real node graph.

Generates the scenario's set-points (``sim_setpoint``: on the part, and on the fixture's marker), starts
driver, stereo_camera, feature_tracker, target_predictor and ibvs_controller as separate processes (the
launcher's :class:`Pipeline`), enables the servo and watches the task: SERVOING -> CONVERGED -> GRASP ->
PLACE (approach, servo on the fixture's marker, descend, release) -> IDLE:done. Success: the part
ends in the fixture within ``--tolerance-mm`` and ``--tolerance-deg`` (ground truth ``/sim/target_pose``)
and no joint ever left its limits. Also measured: convergence time (sim s, from enable to CONVERGED),
final feature error, and the image -> command latency across processes: the driver's own (wall time from
its publication of a frame's images to its receipt of the command stamped with it) and this runner's (both
received here; under ``--realtime-priority`` it waits behind the nodes and reads low). Exit code 0 on success.

``--task track`` servoes on the (moving) part for ``--duration`` sim seconds without grasping and reports
convergence time and tracking error (:mod:`ibvs_experiments.trial_metrics`) against the proportional lag
``f v / (Z lambda)``; success: converged, no joint-limit violation. On a conveyor the figures cover the
first pass (until the part is put back at the start). ``--estimator`` picks the target
predictor's estimator; with one other than ``none`` the controller servoes on its prediction with the
feed-forward of Eq. 30 (``--no-feedforward`` keeps it off); ``--integral-gain`` sets Eq. 31's mu.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import signal
import sys
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ibvs_bringup.launcher import (
    NodeSpec,
    Pipeline,
    Profile,
    add_scheduling_arguments,
    record_topics,
    with_recorder,
    with_scheduling_arguments,
)
from ibvs_common.paths import package_share
from ibvs_common.ros_env import ros_environment
from ibvs_common.scheduling import SchedulingError, cpu_latency_in_force
from ibvs_common.stamps import stamp_key, stamp_to_seconds
from ibvs_controller.setpoint import load_setpoint, save_setpoint
from ibvs_core.files import write_atomically
from ibvs_experiments.sim_setpoint import GroundTruthView, save_scenario_calibration, scenario_setpoint
from ibvs_experiments.trial_metrics import (
    complete_frames,
    ground_truth_figures,
    json_ready,
    measured_point_errors,
    proportional_lag_px,
    tracking_figures,
)
from scara_description.kinematics import ScaraKinematics
from scara_description.transforms import wrap_angle
from scara_driver_sim.scenario import SMALL_CAMERA, load_scenario
from target_predictor.estimators import ESTIMATORS


def driver_nodes(args: argparse.Namespace, scenario: Path) -> tuple[NodeSpec, ...]:
    """The simulated robot, or (``--backend serial``) the serial driver on the emulator's pty plus the camera
    twin that renders the emulated robot's view."""
    sim = ("-p", f"scenario_file:={scenario}", "-p", f"renderer:={args.renderer}")
    if args.backend == "pybullet":
        hold = ("-p", "hold_until_started:=true") if reproducible(args) else ()
        return (NodeSpec("scara_driver", "scara_driver_sim", "scara_driver_node",
                         ("scara_driver_sim:config/scara_driver.yaml",), 1,
                         (*sim, "-p", f"time_mode:={args.time_mode}", *hold, *joint_limit_parameters(args))),)
    return (NodeSpec("scara_driver", "scara_driver_sim", "scara_driver_node", ("scara_driver_sim:config/scara_driver.yaml",),
                     1, ("-p", "backend:=serial", "-p", f"port:={firmware_link(args)}", *joint_limit_parameters(args))),
            NodeSpec("scara_camera_twin", "scara_driver_sim", "scara_driver_node", (), 2,
                     (*sim, "-p", "time_mode:=realtime", "-p", "follow_joint_states:=true")))


def joint_limit_parameters(args: argparse.Namespace) -> tuple[str, ...]:
    """``--joint-velocity-limits`` and ``--joint-acceleration-limits`` as the parameters of both nodes that
    model the robot's limits (the driver's safety gate and the controller's command shaping)."""
    limits = (("joint_velocity_limits", args.joint_velocity_limits),
              ("joint_acceleration_limits", args.joint_acceleration_limits))
    return tuple(item for name, values in limits if values is not None
                 for item in ("-p", f"{name}:={[float(v) for v in values]}"))


def four_floats(text: str) -> tuple[float, float, float, float]:
    """``a,b,c,d`` as four numbers (one per joint: shoulder, elbow, quill, wrist)."""
    values = tuple(float(v) for v in text.split(","))
    if len(values) != 4 or not all(v > 0.0 for v in values):
        raise argparse.ArgumentTypeError(f"expected four positive numbers a,b,c,d, got {text!r}")
    return values


STAGES = ("raw", "rectified", "features", "prediction", "command")
SERIAL_DRIVER_DELAY_S = 0.05
"""Command -> applied over the serial link (its 100 Hz cycle and pty buffering, docs/hardware.md)."""
FIRMWARES = {"emulator": "scara_driver_sim.firmware_emulator", "avr": "scara_driver_sim.firmware_sim"}
ENABLE_AT_S = 1.0
SERIES_DEPTH = 1000
"""Queue depth of the subscriptions whose every message goes into the report: a runner starved of the CPU
for a few frames must not lose samples (with depth 10 a lockstep rerun could miss a step the first run had)."""
STEP_GRACE_S = 2.0
"""Wall time a tracking trial waits, after its end, for the servo steps up to the end."""


def reproducible(args: argparse.Namespace) -> bool:
    """Lockstep on the simulator: the sim is held at its first frame until the runner has seen the pipeline
    connected, and the controller enables itself at ``ENABLE_AT_S`` sim seconds, so that one seed gives one
    result whatever the discovery and scheduling times."""
    return args.backend == "pybullet" and args.time_mode == "lockstep"


def firmware_link(args: argparse.Namespace) -> Path:
    """Where the firmware emulator links its pty (``--backend serial``)."""
    return (Path(args.out) / "scara_tty").resolve()


def build_profile(args: argparse.Namespace, scenario: Path, controller_params: Path) -> Profile:
    """The pipeline's nodes with this run's parameters."""
    controller = ["-p", f"mode:={args.mode}", "-p", f"interaction_at:={args.interaction_at}",
                  "-p", f"auto_grasp:={str(args.task == 'pick_place').lower()}",
                  "-p", "enabled:=false", "-p", f"feedforward:={str(feedforward(args)).lower()}",
                  "-p", f"enable_at_s:={ENABLE_AT_S if reproducible(args) else -1.0}",
                  "-p", f"integral_gain:={args.integral_gain}"]
    if args.gain is not None:
        controller += ["-p", "adaptive_gain:=false", "-p", f"gain:={args.gain}"]
    spec = load_scenario(scenario)
    target = spec.part
    rig = ("-p", f"rig_baseline:={spec.camera.baseline}", "-p", f"rig_verge_angle:={spec.camera.verge_angle}")
    camera = ()
    if spec.camera.verge_angle > 0.0:
        calibration = save_scenario_calibration(spec, Path(args.out))
        camera = tuple(item for name, path in calibration.items() for item in ("-p", f"{name}:={path}"))
    controller += list(rig) + list(joint_limit_parameters(args))
    # lockstep applies the answer to a frame at the frame's time + the scenario's latency: the exact horizon,
    # where the measured one would depend on when /clock reached the controller
    lookahead = ()
    if args.backend == "serial":
        # the camera twin cannot carry the part: nothing is placed to look at
        controller += ["-p", f"driver_delay_s:={SERIAL_DRIVER_DELAY_S}", "-p", "place_check_tolerance:=0.0"]
    if not args.latency_compensation:
        controller += ["-p", "actuation_horizon_s:=0.0"]
        lookahead = ("-p", "lookahead_s:=0.0")
    elif reproducible(args):
        controller += ["-p", f"actuation_horizon_s:={spec.latency}"]
        lookahead = ("-p", f"lookahead_s:={spec.latency}")
    for parameter in args.controller_param or ():
        controller += ["-p", parameter]
    predictor = tuple(item for parameter in args.predictor_param or () for item in ("-p", parameter))
    tracker = tuple(item for parameter in args.tracker_param or () for item in ("-p", parameter))
    return Profile(name="pick_and_place", description=f"{args.mode} IBVS {args.task}, {args.backend}, {args.time_mode}",
                   use_sim_time=args.backend == "pybullet", nodes=(
        NodeSpec("ibvs_controller", "ibvs_controller", "ibvs_controller_node", (str(controller_params),), 0,
                 tuple(controller)),
        *(dataclasses.replace(spec, compose=args.composed != "pipeline") for spec in driver_nodes(args, scenario)),
        NodeSpec("stereo_camera", "stereo_camera", "stereo_camera_node", ("stereo_camera:config/stereo_camera.yaml",), 2,
                 camera + fault_remaps(args)),
        *fault_nodes(args),
        NodeSpec("feature_tracker", "feature_tracker", "feature_tracker_node",
                 ("feature_tracker:config/feature_tracker.yaml",), 2,
                 ("-p", f"target_model:={target}", "-p", f"input_images:={args.tracker_input}") +
                 (("-p", f"row_tolerance:={args.row_tolerance}") if args.row_tolerance else ()) +
                 (fault_remaps(args) if args.tracker_input == "raw" else ()) + tracker),
        NodeSpec("target_predictor", "target_predictor", "target_predictor_node",
                 ("target_predictor:config/target_predictor.yaml",), 2, ("-p", f"estimator:={args.estimator}", *rig,
                                                                   *lookahead, *predictor))),
                   composed=args.composed is not None)


def fault_remaps(args: argparse.Namespace) -> tuple[str, ...]:
    """With ``--fault``: stereo_camera (and a tracker on the raw pair) reads the fault injector's output instead
    of the driver's images."""
    if not args.fault:
        return ()
    return tuple(item for side in ("left", "right") for name in ("image_raw", "camera_info")
                 for item in ("-r", f"/stereo/{side}/{name}:=/faults/{side}/{name}"))


def fault_nodes(args: argparse.Namespace) -> tuple[NodeSpec, ...]:
    """The fault injector with the ``--fault NAME=VALUE`` parameters, active from ``--fault-start`` (image
    time) for ``--fault-duration`` s."""
    if not args.fault:
        return ()
    parameters = [item for fault in args.fault for item in ("-p", fault.replace("=", ":=", 1))]
    parameters += ["-p", f"start_s:={args.fault_start}", "-p", f"duration_s:={args.fault_duration}"]
    return (NodeSpec("fault_injector", "ibvs_tools", "ibvs_fault_injector", (), 2, tuple(parameters)),)


def feedforward(args: argparse.Namespace) -> bool:
    """Whether the controller servoes on the predictor's output (Eq. 30 feed-forward)."""
    return args.estimator != "none" and args.feedforward


class Monitor:
    """What the runner observes of the running pipeline. With ``rectified_images`` false (a tracker on the raw
    pair) it leaves the rectified images alone: stereo_camera renders them only while someone subscribes."""

    def __init__(self, node, executor=None, rectified_images: bool = True) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import Image, JointState, PointCloud2
        from std_msgs.msg import String

        self.node = node
        self.executor = executor
        self.status: list[tuple[float, str]] = []
        self.sim_time = 0.0
        self.positions: list[np.ndarray] = []
        self.target_pose = None
        self.last_step: dict[str, str] = {}
        self.converged_step: dict[str, str] = {}
        self.image_wall: dict[tuple[int, int], float] = {}
        self.latencies: list[float] = []
        self.arrivals: dict[str, dict[tuple[int, int], float]] = {stage: {} for stage in STAGES}
        self.stage_reports: dict[str, dict[str, str]] = {}
        self.real_time_factor: float | None = None
        self.features = 0
        self.depths: list[float] = []
        self.steps: list[tuple[float, float, float, float]] = []
        self.limited: list[str] = []
        self.joint_stamps: list[float] = []
        self.step_velocities: list[list[float]] = []
        self.pixels_by_stamp: dict[float, np.ndarray] = {}
        self.predictor_status: list[dict[str, str]] = []
        self.target_poses: dict[float, tuple[float, float, float]] = {}
        self.command_stamp: float | None = None
        node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, SERIES_DEPTH)
        # before /ibvs/status: of the two ready at once, rclpy's Python executor takes the first made (the
        # controller publishes a frame's command, then its status; the EventsExecutor takes them as they came)
        node.create_subscription(JointState, "/scara/joint_velocity_cmd", self._on_command, SERIES_DEPTH)
        node.create_subscription(String, "/ibvs/status", self._on_status, SERIES_DEPTH)
        node.create_subscription(JointState, "/joint_states", self._on_joints, SERIES_DEPTH)
        node.create_subscription(PoseStamped, "/sim/target_pose", self._on_target_pose, SERIES_DEPTH)
        node.create_subscription(DiagnosticArray, "/ibvs/step", self._on_step, SERIES_DEPTH)
        node.create_subscription(Image, "/stereo/left/image_raw", self._on_image, qos_profile_sensor_data)
        node.create_subscription(PointCloud2, "/features/stereo", self._on_features, SERIES_DEPTH)
        if rectified_images:
            node.create_subscription(Image, "/stereo/left/image_rect", lambda m: self._arrived("rectified", m),
                                     qos_profile_sensor_data)
        node.create_subscription(PointCloud2, "/target/prediction", lambda m: self._arrived("prediction", m), 10)

    def wait(self, condition, timeout: float) -> bool:
        """Spin the runner's node until ``condition()`` holds or ``timeout`` seconds pass."""
        from ibvs_common.graph import wait_until

        return wait_until(self.node, condition, timeout, executor=self.executor)

    def _on_status(self, msg) -> None:
        """A state change, timed by the stamp of the command just before it (the frame that made it), not by
        the last joint state received, which in lockstep may be one the driver published after that frame."""
        if not self.status or self.status[-1][1] != msg.data:
            self.status.append((self.sim_time if self.command_stamp is None else self.command_stamp, msg.data))
            if msg.data == "CONVERGED":
                self.converged_step = dict(self.last_step)

    def _on_target_pose(self, msg) -> None:
        self.target_pose = msg
        p = msg.pose.position
        self.target_poses[stamp_to_seconds(msg.header.stamp)] = (p.x, p.y, yaw_of(msg))

    def grasp_misalignment(self, stamp: float) -> tuple[float, float] | None:
        """Ground truth at ``stamp``: the planar distance (mm) between the suction tool's tip (forward kinematics of
        the joints then) and the part's centre (its pose in the last frame at or before then), and the tool's
        yaw relative to the part's (deg; the set-points align the flange's x axis with the part's)."""
        from scara_description.urdf import TOOL_LENGTH

        pose, q = self.target_pose_at(stamp), self.joints_at(stamp)
        if pose is None or not np.isfinite(q).all():
            return None
        x, y, yaw = pose
        flange = ScaraKinematics().forward(q)
        tip = flange @ np.array([0.0, 0.0, TOOL_LENGTH, 1.0])
        relative_yaw = wrap_angle(math.atan2(flange[1, 0], flange[0, 0]) - yaw)
        return 1e3 * math.hypot(tip[0] - x, tip[1] - y), math.degrees(relative_yaw)

    def target_pose_at(self, stamp: float) -> tuple[float, float, float] | None:
        """The part's ground-truth table pose ``(x, y, yaw)`` in the last frame stamped at or before ``stamp``."""
        earlier = [t for t in self.target_poses if t <= stamp + 1e-9]
        return self.target_poses[max(earlier)] if earlier else None

    def _on_joints(self, msg) -> None:
        self.sim_time = stamp_to_seconds(msg.header.stamp)
        self.positions.append(np.array(msg.position))
        self.joint_stamps.append(self.sim_time)

    def joints_at(self, stamp: float) -> np.ndarray:
        """The joints of the last joint state stamped at or before ``stamp`` (by stamp, not by arrival, so
        that a lockstep trial's figures do not depend on message timing)."""
        stamps = np.array(self.joint_stamps)
        earlier = np.flatnonzero(stamps <= stamp + 1e-9)
        if not earlier.size:
            return np.full(4, np.nan)
        return self.positions[int(earlier[np.argmax(stamps[earlier])])]

    def pixels_at(self, stamp: float) -> np.ndarray | None:
        """The measured feature pixels (u_l, v_l, u_r, v_r per feature) of the frame stamped ``stamp``."""
        return self.pixels_by_stamp.get(round(stamp, 6))

    def _on_step(self, msg) -> None:
        self.last_step = {kv.key: kv.value for kv in msg.status[0].values}
        self.steps.append((stamp_to_seconds(msg.header.stamp),
                           float(self.last_step["max_point_error_px"]), float(self.last_step["mean_point_error_px"]),
                           float(self.last_step["gain"])))
        self.limited.append(self.last_step["limited_by"] + ":" + self.last_step["position_limited"])
        self.step_velocities.append([float(v) for v in self.last_step["qdot"].split()])

    def _arrived(self, stage: str, msg) -> None:
        self.arrivals[stage][stamp_key(msg.header.stamp)] = time.monotonic()

    def stage_latencies(self) -> dict:
        """Per frame, the wall time between the arrivals here of consecutive stages' messages of that frame
        (every stage crosses one DDS hop to this node, so the differences are the stages' own times plus their
        input hop): median, p99 and max in ms, and the frames that reached each stage."""
        result = {}
        chain = [stage for stage in STAGES if self.arrivals[stage]]
        for earlier, later in zip(chain, chain[1:]):
            deltas = [self.arrivals[later][k] - t for k, t in self.arrivals[earlier].items() if k in self.arrivals[later]]
            if deltas:
                result[f"{earlier} -> {later}"] = latency_figures(deltas) | {"max": 1e3 * max(deltas)}
        first, last = self.arrivals["raw"], self.arrivals["command"]
        totals = [last[k] - t for k, t in first.items() if k in last]
        if totals:
            result["raw -> command"] = latency_figures(totals) | {"max": 1e3 * max(totals)}
        result["frames"] = {stage: len(self.arrivals[stage]) for stage in STAGES}
        return result

    def _on_diagnostics(self, msg) -> None:
        for status in msg.status:
            timing = {kv.key: kv.value for kv in status.values
                      if "_age_ms_" in kv.key or "_processing_ms_" in kv.key or kv.key == "frames_unanswered"}
            if timing:
                self.stage_reports[status.name] = timing
            factor = next((kv.value for kv in status.values if kv.key == "real_time_factor"), None)
            if factor is not None and status.name.startswith("scara_driver"):
                self.real_time_factor = float(factor)
            if status.name.startswith("target_predictor"):
                self.predictor_status.append({"t": f"{self.sim_time:.2f}", "message": status.message,
                                              **{kv.key: kv.value for kv in status.values}})

    def _on_image(self, msg) -> None:
        self.image_wall[stamp_key(msg.header.stamp)] = time.monotonic()
        self._arrived("raw", msg)

    def _on_command(self, msg) -> None:
        self.command_stamp = stamp_to_seconds(msg.header.stamp)
        self._arrived("command", msg)
        sent = self.image_wall.pop(stamp_key(msg.header.stamp), None)
        if sent is not None:
            self.latencies.append(time.monotonic() - sent)

    def _on_features(self, msg) -> None:
        from ibvs_common.feature_cloud import from_cloud

        self._arrived("features", msg)
        self.features += 1
        features = from_cloud(msg)
        self.pixels_by_stamp[round(stamp_to_seconds(msg.header.stamp), 6)] = np.hstack([features.left, features.right])
        if features.valid.any():
            self.depths.append(float(np.mean(features.points[features.valid, 2])))

    def joint_limit_violations(self) -> int:
        """Joint samples beyond a limit (by more than 1e-4) in every /joint_states received."""
        kinematics = ScaraKinematics()
        positions = np.array(self.positions).reshape(-1, len(kinematics.joint_names))
        return int(np.sum((positions < kinematics.lower - 1e-4) | (positions > kinematics.upper + 1e-4)))

    @property
    def state(self) -> str:
        """The controller's last state."""
        return self.status[-1][1] if self.status else ""

    def last_time_of(self, prefix: str, before: float | None = None) -> float | None:
        """Sim time at which the controller last entered a state (at or before ``before``, if given)."""
        return next((t for t, s in reversed(self.status) if s.startswith(prefix) and (before is None or t <= before)),
                    None)

    def time_of(self, prefix: str) -> float | None:
        """Sim time at which the controller first entered a state."""
        return next((t for t, s in self.status if s.startswith(prefix)), None)


def latency_figures(latencies: list[float]) -> dict:
    """Median and p99 (ms) of image -> command latencies (s)."""
    return {"median": 1e3 * float(np.median(latencies)), "p99": 1e3 * float(np.percentile(latencies, 99)),
            "samples": len(latencies)}


def loop_timing(monitor: Monitor) -> dict:
    """The loop's timing: the driver's own image -> command (``driver_image_to_command_ms``, measured inside the
    loop's processes, valid under ``SCHED_FIFO`` too) and the frames it got no command for
    (``driver_frames_unanswered``, -1 without a driver report), this observer's (``latency_ms``, and per
    stage), the nodes' reports and the simulator's real-time factor."""
    driver = next((values for name, values in monitor.stage_reports.items() if name.startswith("scara_driver")), {})
    timing = {"driver_image_to_command_ms": {key.rsplit("_", 1)[1]: float(value) for key, value in driver.items()
                                             if key.startswith("image_to_command_age_ms_")},
              "driver_frames_unanswered": int(driver.get("frames_unanswered", -1)),
              "stage_latency_ms": monitor.stage_latencies(), "stage_reports": monitor.stage_reports,
              "real_time_factor": monitor.real_time_factor}
    if monitor.latencies:
        timing["latency_ms"] = latency_figures(monitor.latencies)
    return timing


def yaw_of(pose) -> float:
    """Yaw (rad) of a PoseStamped's orientation."""
    q = pose.pose.orientation
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def run_trial(args: argparse.Namespace) -> dict:
    """One pick and place; returns the report."""
    import os

    import rclpy

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    scenario = Path(args.scenario) if Path(args.scenario).is_file() else \
        package_share("scara_driver_sim") / "config" / "scenarios" / f"{args.scenario}.yaml"
    if args.small or args.supersampling:
        import yaml

        data = yaml.safe_load(scenario.read_text()) or {}
        camera = {**data.get("camera", {}), **(SMALL_CAMERA if args.small else {})}
        data["camera"] = camera | ({"supersampling": args.supersampling} if args.supersampling else {})
        scenario = out / (scenario.stem + ("_small" if args.small else "") +
                          (f"_ss{args.supersampling}" if args.supersampling else "") + ".yaml")
        write_atomically(scenario, yaml.safe_dump(data))
    setpoint, place_setpoint, task_parameters, _ = scenario_setpoint(scenario, args.clearance)
    save_setpoint(setpoint, out / "setpoint.yaml")
    save_setpoint(place_setpoint, out / "setpoint_place.yaml")
    controller_params = out / "ibvs_controller.yaml"
    import yaml

    write_atomically(controller_params, yaml.safe_dump({"ibvs_controller": {"ros__parameters": {
        "setpoint_file": str((out / "setpoint.yaml").resolve()),
        "place_setpoint_file": str((out / "setpoint_place.yaml").resolve()), "target_model": setpoint.target_model,
        **task_parameters}}}))
    env = ros_environment(domain_id=args.domain_id, log_dir=out / "ros_log")
    os.environ.update(env)
    profile = with_scheduling_arguments(build_profile(args, scenario, controller_params), args)
    if args.record:
        profile = with_recorder(profile, record_topics(args.record), out / "recording.mcap")
    log = open(out / "nodes.log", "w")
    report: dict = {"scenario": scenario.name, "task": args.task, "backend": args.backend, "mode": args.mode,
                    "faults": args.fault or [], "fault_window_s": [args.fault_start, args.fault_duration],
                    "estimator": args.estimator, "firmware": args.firmware if args.backend == "serial" else None,
                    "feedforward": feedforward(args), "integral_gain": args.integral_gain,
                    "gain_setting": "adaptive" if args.gain is None else args.gain,
                    "latency_compensation": args.latency_compensation,
                    "time_mode": args.time_mode, "composed": args.composed, "tracker_input": args.tracker_input,
                    "realtime_priority": args.realtime_priority, "cpus": args.cpus,
                    "cpu_latency_us": args.cpu_latency_us, "ros_domain_id": int(env["ROS_DOMAIN_ID"]), "success": False}
    started = time.monotonic()
    firmware = None
    if args.backend == "serial":
        from ibvs_common.processes import ManagedProcess

        report["time_mode"] = "realtime"
        firmware = ManagedProcess("firmware", [sys.executable, "-m", FIRMWARES[args.firmware], "--link",
                                               str(firmware_link(args)), "--start",
                                               *(str(v) for v in load_scenario(scenario).robot_start)], env, output=log)
    with Pipeline(profile, env, output=log) as pipeline:
        from rclpy.signals import SignalHandlerOptions

        from ibvs_common.node_runner import make_executor

        report["cpu_latency_in_force_us"] = cpu_latency_in_force()

        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node("ibvs_pick_place")
        executor = make_executor(node.context)
        executor.add_node(node)
        try:
            monitor = Monitor(node, executor, rectified_images=args.tracker_input == "rectified")
            _run_task(args, node, monitor, pipeline, scenario, report)
        except RuntimeError as exc:
            report["error"] = str(exc)
        finally:
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown()
        report["unclean_stops"] = pipeline.stop()
    if firmware is not None:
        firmware.stop()
    log.close()
    report["wall_time_s"] = time.monotonic() - started
    return report


def _run_task(args: argparse.Namespace, node, monitor: Monitor, pipeline: Pipeline, scenario: Path,
              report: dict) -> None:
    """Enable the servo, watch the task to its end, fill in the report (RuntimeError if it cannot start)."""
    from ibvs_common.graph import call_service, wait_for_nodes

    missing = wait_for_nodes(node, pipeline.node_names, 60.0, executor=monitor.executor)
    if missing:
        raise RuntimeError(f"nodes not in the graph: {sorted(missing)}")
    if not monitor.wait(lambda: (monitor.features > 2 and monitor.positions) or bool(pipeline.dead()), 120.0):
        raise RuntimeError("no features from the tracker, or no joint states from the driver")
    from std_srvs.srv import SetBool, Trigger

    if not monitor.wait(lambda: predictor_ready(monitor), 60.0):
        raise RuntimeError("the target predictor has not taken in the first frame")
    if reproducible(args):
        name, request = "/sim/start", Trigger.Request()
        client = node.create_client(Trigger, name)
    else:
        name, request = "/ibvs/enable", SetBool.Request(data=True)
        client = node.create_client(SetBool, name)
    if not monitor.wait(client.service_is_ready, 60.0):
        raise RuntimeError(f"the {name} service did not appear")
    # sim/start is idempotent, so it is sent again if its answer is lost; an enable restarts the task: sent once
    response = call_service(node, client, request, 30.0, resend_after=2.0 if reproducible(args) else None,
                            executor=monitor.executor)
    if response is None or not response.success:
        raise RuntimeError(f"{name} refused: {'no answer' if response is None else response.message}")
    if reproducible(args):
        enabled = lambda: monitor.time_of("SERVOING") is not None or monitor.time_of("LOST") is not None
        if not monitor.wait(lambda: enabled() or bool(pipeline.dead()), 120.0):
            raise RuntimeError(f"the controller did not enable itself at {ENABLE_AT_S} s")
        enabled_at = ENABLE_AT_S
    else:
        enabled_at = monitor.sim_time
    if args.task == "track":
        _track(args, node, monitor, pipeline, scenario, enabled_at, report)
        return
    done = lambda: (monitor.state.startswith("IDLE:done") or monitor.state.startswith("FAULT") or
                    monitor.sim_time - enabled_at > args.timeout or bool(pipeline.dead()))
    monitor.wait(done, args.wall_timeout)
    settle = monitor.sim_time
    monitor.wait(lambda: monitor.sim_time - settle > 0.5 or bool(pipeline.dead()), 60.0)
    converged_at, held_at, done_at = (monitor.time_of(s) for s in ("CONVERGED", "GRASP:lift", "IDLE:done"))
    gripped_at = monitor.last_time_of("GRASP:grip", before=held_at)
    report |= {"enabled_at_sim_s": enabled_at, "states": [s for _, s in monitor.status],
               "final_state": monitor.state, "dead_nodes": pipeline.dead(),
               "convergence_time_s": None if converged_at is None else converged_at - enabled_at,
               "grasp_time_s": None if held_at is None else held_at - enabled_at,
               "cycle_time_s": None if done_at is None else done_at - enabled_at,
               "grasp_attempts": sum(s == "GRASP:descend" for t, s in monitor.status if held_at is None or t <= held_at),
               "placements": sum(s == "PLACE:release" for _, s in monitor.status),
               "grasp_misalignment_mm": None, "grasp_yaw_misalignment_deg": None,
               "final_error_px": float(monitor.converged_step.get("max_point_error_px", "nan")),
               "final_error_norm_px": float(monitor.converged_step.get("error_norm_px", "nan")),
               "place_final_error_px": float(monitor.last_step.get("max_point_error_px", "nan"))}
    grips = [(t, monitor.grasp_misalignment(t)) for t, s in monitor.status if s == "GRASP:grip"]
    report["grip_misalignments_mm"] = [None if m is None else round(m[0], 3) for _, m in grips]
    misalignment = next((m for t, m in grips if t == gripped_at), None)
    if misalignment is not None:
        report["grasp_misalignment_mm"], report["grasp_yaw_misalignment_deg"] = misalignment
    steps = np.array(monitor.steps).reshape(-1, 4)
    report["series"] = {"t": (steps[:, 0] - enabled_at).round(4).tolist(),
                        "max_point_error_px": steps[:, 1].round(3).tolist(),
                        "mean_point_error_px": steps[:, 2].round(3).tolist(),
                        "states": [[round(t - enabled_at, 4), s] for t, s in monitor.status]}
    report["joint_limit_violations"] = monitor.joint_limit_violations()
    report |= loop_timing(monitor)
    fixture = load_scenario(scenario).fixture
    if monitor.target_pose is not None:
        p = monitor.target_pose.pose.position
        report["placement_error_mm"] = 1e3 * math.hypot(p.x - fixture[0], p.y - fixture[1])
        report["placement_yaw_error_deg"] = abs(math.degrees(
            wrap_angle(yaw_of(monitor.target_pose) - fixture[2])))
    looked_at = monitor.time_of("PLACE:look")
    first = None if looked_at is None else monitor.target_pose_at(looked_at)
    if first is not None:
        report["first_placement_error_mm"] = 1e3 * math.hypot(first[0] - fixture[0], first[1] - fixture[1])
    report["placement_checked"] = args.backend == "pybullet"
    placed = not report["placement_checked"] or (report.get("placement_error_mm", 1e9) <= args.tolerance_mm
                                                 and report.get("placement_yaw_error_deg", 1e9) <= args.tolerance_deg)
    report["placement_unchecked"] = monitor.state == "IDLE:done, unchecked"
    report["success"] = bool(monitor.state.startswith("IDLE:done") and report["joint_limit_violations"] == 0 and placed)


def predictor_ready(monitor: Monitor) -> bool:
    """The predictor's last status reports a frame taken in with its joint state and camera_info.

    Every run waits for it before enabling. In lockstep the filters then start from the first frame in every
    run. In realtime the servo's first step then follows the enable within a frame or two, where it came up to
    0.8 s later (the predictor's joint-state subscription still being matched), time that the convergence and
    grasp times counted. A part that frame does not show (a moving part whose drawn phase puts it out of view)
    is taken up when it comes into view: the controller waits in LOST.
    """
    return bool(monitor.predictor_status) and int(monitor.predictor_status[-1].get("frames", 0)) > 0


def _track(args: argparse.Namespace, node, monitor: Monitor, pipeline: Pipeline, scenario: Path, enabled_at: float,
           report: dict) -> None:
    """Servo on the part for ``--duration`` sim seconds; convergence and tracking figures into ``report``."""
    end = enabled_at + args.duration
    monitor.wait(lambda: monitor.sim_time > end or monitor.state.startswith("FAULT")
               or bool(pipeline.dead()), args.wall_timeout)
    # the joint state past the end can come before the last steps (another publisher): wait for a step past it
    monitor.wait(lambda: bool(monitor.steps) and monitor.steps[-1][0] >= end, STEP_GRACE_S)
    spec = load_scenario(scenario)
    window_end = spec.path.length / spec.path.speed if spec.path.type == "conveyor" and spec.path.speed > 0 \
        else float("inf")
    selected = [k for k, step in enumerate(monitor.steps) if enabled_at <= step[0] < min(window_end, end)]
    steps = np.array([monitor.steps[k] for k in selected]).reshape(-1, 4)
    setpoint = load_setpoint(Path(args.out) / "setpoint.yaml")
    pixels = measured_pixels(monitor, selected, setpoint.count)
    measured_max, measured_mean = measured_point_errors(pixels, setpoint.left, setpoint.right, args.mode)
    figures = tracking_figures(*complete_frames(steps[:, 0] - enabled_at, measured_max, measured_mean), args.converge_px)
    view = GroundTruthView(spec)
    true_pixels = true_feature_pixels(monitor, view, selected, setpoint.count)
    truth = ground_truth_figures(steps[:, 0] - enabled_at, true_pixels, pixels, setpoint.left, setpoint.right,
                                 args.mode, figures.convergence_time_s)
    depth = float(np.median(monitor.depths[-100:])) if monitor.depths else float("nan")
    gain = float(np.median(steps[:, 3])) if len(steps) else float("nan")
    report |= figures.as_dict() | truth | {
        "enabled_at_sim_s": enabled_at, "states": [s for _, s in monitor.status], "final_state": monitor.state,
        "dead_nodes": pipeline.dead(), "steps": len(steps), "duration_s": args.duration,
        "first_step_s": float(steps[0, 0] - enabled_at) if len(steps) else None,
        "metric_window_end_s": None if not np.isfinite(window_end) else window_end - enabled_at,
        "part_speed_m_s": spec.path.speed,
        "feature_depth_m": depth, "gain": gain,
        "proportional_lag_px": proportional_lag_px(spec.camera.fx, spec.path.speed, depth, gain),
        "joint_limit_violations": monitor.joint_limit_violations(),
        "predictor_status": monitor.predictor_status,
        "limited_steps": dict(Counter(limit for limit in monitor.limited if not limit.startswith("none"))),
        "series": {"t": (steps[:, 0] - enabled_at).round(4).tolist(), "max_point_error_px": measured_max.round(3).tolist(),
                   "mean_point_error_px": measured_mean.round(3).tolist(),
                   "servoed_max_point_error_px": steps[:, 1].round(3).tolist(),
                   "servoed_mean_point_error_px": steps[:, 2].round(3).tolist(),
                   "true_feature_pixels": true_pixels.round(3).tolist(),
                   **_step_series(monitor, selected, pixels, view.flange_to_rectified_left)}}
    report |= loop_timing(monitor)
    report["success"] = bool(figures.convergence_time_s is not None and report["joint_limit_violations"] == 0
                             and not pipeline.dead() and not monitor.state.startswith("FAULT"))


def measured_pixels(monitor: Monitor, selected: list[int], count: int) -> np.ndarray:
    """The tracker's feature pixels (u_l, v_l, u_r, v_r per feature) of the frames of the ``selected`` servo
    steps; NaN where a frame's features did not reach the runner."""
    pixels = [monitor.pixels_at(monitor.steps[k][0]) for k in selected]
    return np.array([np.full((count, 4), np.nan) if p is None else p for p in pixels]).reshape(-1, count, 4)


def true_feature_pixels(monitor: Monitor, view: GroundTruthView, selected: list[int], count: int) -> np.ndarray:
    """The true (ground-truth) feature pixels of the frames of the ``selected`` servo steps, from the part's
    pose and the joints of each frame's stamp; NaN where either did not reach the runner."""
    stamps = [monitor.steps[k][0] for k in selected]
    poses = [(monitor.target_pose_at(t), monitor.joints_at(t)) for t in stamps]
    return np.array([view.part_pixels(q, pose) if pose is not None and np.isfinite(q).all()
                     else np.full((count, 4), np.nan) for pose, q in poses]).reshape(-1, count, 4)


def _step_series(monitor: Monitor, selected: list[int], pixels: np.ndarray, mount: np.ndarray) -> dict:
    """Joint positions and velocities, measured feature pixels (u_l, v_l, u_r, v_r per feature) and the camera
    twist (left rectified camera at ``mount`` on the flange, from forward kinematics) at the ``selected`` servo steps."""
    if not selected:
        return {}
    from ibvs_controller.total_jacobian import flange_to_camera_twist
    kinematics = ScaraKinematics()
    joints = np.array([monitor.joints_at(monitor.steps[k][0]) for k in selected])
    velocities = np.array([monitor.step_velocities[k] for k in selected])
    twists = np.array([flange_to_camera_twist(kinematics.forward(q), mount) @ kinematics.jacobian(q) @ qdot
                       if np.isfinite(q).all() else np.full(6, np.nan) for q, qdot in zip(joints, velocities)])
    return {"joint_positions": joints.round(5).tolist(), "joint_velocities": velocities.round(5).tolist(),
            "camera_twist": twists.round(5).tolist(), "feature_pixels": pixels.round(2).tolist()}


def print_track(report: dict) -> None:
    """The tracking figures on stdout."""
    rms = report.get("tracking_rms_px")
    print(f"  convergence {report.get('convergence_time_s')} s (band {report.get('band_px', float('nan')):.2f} px), "
          f"tracking RMS {'n/a' if rms is None else f'{rms:.2f}'} px, max {report.get('tracking_max_px')} px "
          f"(ground truth: RMS {_px(report.get('tracking_rms_true_px'))} px, measurement error "
          f"{_px(report.get('measurement_error_rms_px'))} px RMS); "
          f"proportional lag f v/(Z lambda) = {report.get('proportional_lag_px', float('nan')):.1f} px "
          f"(Z {report.get('feature_depth_m', float('nan')):.3f} m)")


def _px(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.2f}"


def build_parser() -> argparse.ArgumentParser:
    """The runner's options (the Table 1 benchmark builds its trials from them too)."""
    parser = argparse.ArgumentParser(prog="ibvs_pick_place", description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="static_aruco", help="scenario name or YAML file")
    parser.add_argument("--mode", choices=("stereo", "mono"), default="stereo")
    parser.add_argument("--interaction-at", choices=("current", "desired", "mean"), default="current",
                        help="where the interaction matrix is evaluated (desired: the paper's mono, never updated)")
    parser.add_argument("--task", choices=("pick_place", "track"), default="pick_place")
    parser.add_argument("--estimator", choices=ESTIMATORS, default="none", help="the target predictor's estimator")
    parser.add_argument("--no-feedforward", dest="feedforward", action="store_false",
                        help="do not servo on the prediction (the estimator still runs)")
    parser.add_argument("--integral-gain", type=float, default=0.0, help="mu of Eq. 31 (1/s^2)")
    parser.add_argument("--controller-param", action="append", metavar="NAME:=VALUE",
                        help="an ibvs_controller parameter for this trial (repeatable, given last: it wins), e.g. "
                             "grasp_descent_gain:=20")
    parser.add_argument("--predictor-param", action="append", metavar="NAME:=VALUE",
                        help="a target_predictor parameter for this trial (repeatable, given last), e.g. lookahead_s:=0")
    parser.add_argument("--tracker-param", action="append", metavar="NAME:=VALUE",
                        help="a feature_tracker parameter for this trial (repeatable, given last), e.g. "
                             "roi_search:=false")
    parser.add_argument("--joint-velocity-limits", type=four_floats, default=None, metavar="S,E,Q,W",
                        help="the robot's joint speed limits for this trial (rad/s; quill m/s), driver and controller")
    parser.add_argument("--joint-acceleration-limits", type=four_floats, default=None, metavar="S,E,Q,W",
                        help="the robot's joint acceleration limits (rad/s^2; quill m/s^2), driver and controller")
    parser.add_argument("--no-latency-compensation", dest="latency_compensation", action="store_false",
                        help="the law on the image's error, the part predicted to the image time (horizon 0)")
    parser.add_argument("--gain", type=float, default=None,
                        help="a constant lambda (1/s) instead of the adaptive gain (the old default was 0.8)")
    parser.add_argument("--duration", type=float, default=15.0, help="track: sim seconds of servoing")
    parser.add_argument("--converge-px", type=float, default=1.5, help="track: convergence threshold (px)")
    parser.add_argument("--backend", choices=("pybullet", "serial"), default="pybullet",
                        help="serial: the driver on the firmware emulator's pty, images from a camera twin "
                             "(realtime; the part's placement cannot be checked: the twin has no gripper)")
    parser.add_argument("--firmware", choices=tuple(FIRMWARES), default="emulator",
                        help="serial: the Python firmware emulator, or the reference firmware's AVR build in simavr")
    parser.add_argument("--time-mode", choices=("lockstep", "realtime"), default="lockstep")
    parser.add_argument("--renderer", choices=("tiny", "egl"), default="tiny")
    parser.add_argument("--small", action="store_true", help="320x240 images (fast; for tests)")
    parser.add_argument("--supersampling", type=int, choices=(1, 2, 3, 4), default=None,
                        help="render each pixel as the mean of K x K samples (K^2 times the render time)")
    parser.add_argument("--clearance", type=float, default=0.12, help="servo height above the grasp (m)")
    parser.add_argument("--row-tolerance", type=float, default=None,
                        help="the tracker's epipolar row tolerance (px; default: its config)")
    parser.add_argument("--tracker-input", choices=("raw", "rectified"), default="raw",
                        help="the tracker detects on the raw pair and rectifies only the feature points (one image "
                             "hop less), or on stereo_camera's rectified pair")
    parser.add_argument("--timeout", type=float, default=60.0, help="sim seconds for the whole task")
    parser.add_argument("--wall-timeout", type=float, default=900.0, help="wall seconds for the whole task")
    parser.add_argument("--tolerance-mm", type=float, default=2.0)
    parser.add_argument("--tolerance-deg", type=float, default=2.0)
    parser.add_argument("--fault", action="append", metavar="NAME=VALUE",
                        help="inject a fault into the image stream (ibvs_fault_injector parameter; repeatable)")
    parser.add_argument("--fault-start", type=float, default=3.0, help="image time at which the faults start (s)")
    parser.add_argument("--fault-duration", type=float, default=2.0, help="how long they last (s; < 0: to the end)")
    parser.add_argument("--domain-id", type=int, default=None)
    parser.add_argument("--composed", nargs="?", const="all", choices=("all", "pipeline"), default=None,
                        help="the nodes in one process (ibvs_composed): all of them, or the pipeline's without the "
                             "driver, which keeps its own process (the simulator's physics holds the GIL)")
    add_scheduling_arguments(parser)
    parser.add_argument("--record", default=None, metavar="TOPICS",
                        help="record to OUT/recording.mcap: 'default' or comma-separated topics")
    parser.add_argument("--out", default="results/pick_and_place", help="folder for set-point, logs, report")
    return parser


def _interrupt(_signum, _frame) -> None:
    raise KeyboardInterrupt


def stop_on_sigterm() -> None:
    """SIGTERM stops a trial as Ctrl-C does: the pipeline's nodes are stopped on the way out."""
    signal.signal(signal.SIGTERM, _interrupt)


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point."""
    args = build_parser().parse_args(argv)
    stop_on_sigterm()
    try:
        report = run_trial(args)
    except KeyboardInterrupt:
        print("ibvs_pick_place: interrupted; every node was stopped (controller first, then the driver)")
        return 130
    except SchedulingError as exc:
        print(f"ibvs_pick_place: {exc}", file=sys.stderr)
        return 2
    write_atomically(Path(args.out) / "report.json", json.dumps(json_ready(report), indent=1))
    convergence = report.get("convergence_time_s")
    print(f"{report['mode']} IBVS {report['task']} ({report['scenario']}, {report['time_mode']}, "
          f"estimator {report['estimator']}): "
          f"{'SUCCESS' if report['success'] else 'FAILED'}" + (f" ({report['error']})" if "error" in report else ""))
    print(f"  states: {' -> '.join(report.get('states', []))}")
    if report["task"] == "track":
        print_track(report)
        print_latency(report)
        print(f"  wall time {report['wall_time_s']:.1f} s; report {Path(args.out) / 'report.json'}")
        return 0 if report["success"] else 1
    print(f"  converged on the part in {convergence:.2f} s (sim), final error {report['final_error_px']:.3f} px; "
          f"on the fixture's marker {report['place_final_error_px']:.3f} px"
          if convergence is not None else "  did not converge")
    if report.get("grasp_time_s") is not None:
        misalignment = report.get("grasp_misalignment_mm")
        yaw = report.get("grasp_yaw_misalignment_deg")
        attempts = report.get("grasp_attempts", 1)
        print(f"  part held {report['grasp_time_s']:.2f} s (sim) after enable"
              f"{f' at attempt {attempts}' if attempts > 1 else ''}; tool-to-part misalignment at the grip "
              f"{'n/a' if misalignment is None else f'{misalignment:.2f} mm, {yaw:.2f} deg'}")
    if not report.get("placement_checked", True):
        print("  placement not checked: the camera twin has no gripper (the part stays where it was)")
    elif "placement_error_mm" in report:
        print(f"  placed within {report['placement_error_mm']:.2f} mm and {report['placement_yaw_error_deg']:.2f} deg "
              f"of the fixture; joint-limit violations: {report['joint_limit_violations']}")
        if report.get("placement_unchecked"):
            print("  the place check did not see the part: the placement is unchecked")
        if report.get("placements", 1) > 1:
            print(f"  placed {report['placements']} times: the check found the first placement "
                  f"{report['first_placement_error_mm']:.2f} mm off the fixture")
    print_latency(report)
    print(f"  wall time {report['wall_time_s']:.1f} s; report {Path(args.out) / 'report.json'}")
    return 0 if report["success"] else 1


def print_latency(report: dict) -> None:
    """The loop's image -> command latency, as the driver and as this runner saw it."""
    driver, seen = report.get("driver_image_to_command_ms", {}), report.get("latency_ms", {})
    if driver:
        print(f"  image -> command at the driver: median {driver['median']:.1f} ms, p99 {driver['p99']:.1f} ms")
    if seen:
        caveat = "; not valid under SCHED_FIFO, whose nodes it waits behind" if report.get("realtime_priority") \
            else ""
        print(f"  image -> command seen by this runner: median {seen['median']:.1f} ms, "
              f"p99 {seen['p99']:.1f} ms ({seen['samples']} frames{caveat})")


if __name__ == "__main__":
    sys.exit(main())
