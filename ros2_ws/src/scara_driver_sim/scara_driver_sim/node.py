"""rclpy face of the SCARA driver: commands in, joint states / clock / images / diagnostics out.

The safety layer (:mod:`scara_driver_sim.safety`) sits between every command and the backend. The
PyBullet backend runs in a simulation thread owned by this node; service requests that touch the world
(gripper, reset) are executed by that thread between physics steps.

With ``follow_joint_states`` the node is a *camera twin* of a real or emulated robot (hardware in the
loop): it takes no commands and publishes no joint states; the simulated robot follows ``/joint_states``
(published by the serial backend) and the node renders the stereo images of that pose at the scenario's frame
rate (one world step a frame), stamped with that joint state's stamp: the time the robot was where the
images show it. Run it renamed (``-r __node:=scara_camera_twin``).
"""
from __future__ import annotations

import queue
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Header
from std_srvs.srv import SetBool, Trigger

from ibvs_common.diagnostics import DiagnosticsPublisher
from ibvs_common.image_conversion import to_image_msg
from ibvs_common.node_runner import run_node
from ibvs_common.parameters import declare, declare_kinematics
from ibvs_common.paths import package_share
from ibvs_common.stamps import StageLatency, seconds_to_stamp, stamp_to_seconds
from ibvs_core.errors import IbvsInputError
from scara_description.kinematics import InvalidJointStateError, reorder_joint_state
from scara_description.transforms import quaternion_from_matrix
from scara_driver_sim.commands import DriverCommands, declare_safety_gate
from scara_driver_sim.safety import CommandRejected
from scara_driver_sim.scenario import load_scenario
from scara_driver_sim.world import RENDERERS, SimWorld

FRAME_EPSILON = 1e-9
REST_STEPS = 240
LOCKSTEP_RESEND_S = 0.25
REST_VELOCITY = 1e-4
LOOP_WINDOW = 1200
"""Frames over which the loop's image -> command latency is reported (40 s at 30 fps)."""
MAX_CATCH_UP_S = 0.1
"""Realtime: the most the simulation runs behind the wall clock and then makes up (faster than real time);
a longer lag is dropped (sim time slips), so clients stamping with sim time never see it rush ahead."""
LOOP_FORGET_S = 1.0
"""Sim seconds after which a frame whose command never came is forgotten and counted as unanswered."""


def frame_key(stamp_s: float) -> float:
    """A frame's stamp (s) as the key its answer and its publication time are filed under (to the microsecond:
    the stamp's nanoseconds round-trip through float seconds)."""
    return round(stamp_s, 6)


def pose_msg(pose: np.ndarray, stamp: Time, frame_id: str = "world") -> PoseStamped:
    """PoseStamped of a 4x4 transform."""
    msg = PoseStamped()
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in pose[:3, 3])
    qx, qy, qz, qw = quaternion_from_matrix(pose[:3, :3])
    msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z, msg.pose.orientation.w = qx, qy, qz, qw
    return msg


class ScaraDriverNode(DriverCommands, Node):
    """The driver node with its PyBullet backend."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__("scara_driver", **node_options)
        self.kinematics = declare_kinematics(self)
        backend = declare(self, "backend", "pybullet", "robot backend", choices=("pybullet", "serial"),
                          read_only=True)
        if backend != "pybullet":
            raise IbvsInputError(f"ScaraDriverNode is the pybullet backend, not {backend!r}")
        scenario_file = declare(self, "scenario_file", "", "scenario YAML path, or the name of a shipped one "
                                "(empty: static_aruco)", read_only=True)
        self.time_mode = declare(self, "time_mode", "realtime", "realtime or lockstep",
                                 choices=("realtime", "lockstep"), read_only=True)
        renderer = declare(self, "renderer", "tiny", "PyBullet renderer: tiny (TinyRenderer, the faster one here "
                           "at every size) or egl (the EGL plugin, on Mesa's llvmpipe without a GPU)",
                           choices=RENDERERS, read_only=True)
        parallel_render = declare(self, "parallel_render", True, "TinyRenderer: render the right camera in a "
                                  "second process while this one renders the left (the same images, sooner)",
                                  read_only=True)
        physics_rate = declare(self, "physics_rate", 240.0, "physics steps per second (Hz)", minimum=60.0,
                               maximum=2000.0, read_only=True)
        self.joint_state_period = 1.0 / declare(self, "joint_state_rate", 100.0, "joint state rate (Hz)",
                                                minimum=1.0, maximum=1000.0)
        self.lockstep_timeout = declare(self, "lockstep_timeout", 2.0, "wall s to wait for a frame's answer",
                                        minimum=0.05, maximum=60.0)
        self.publish_images = declare(self, "publish_images", True, "render and publish the stereo images")
        self.hold_until_started = declare(self, "hold_until_started", False, "lockstep: hold at frame 0 (resent) until "
                                          "sim/start is called, so that a trial starts from a connected pipeline",
                                          read_only=True)
        self._started = threading.Event()
        self.twin = declare(self, "follow_joint_states", False, "camera twin: follow /joint_states of the serial "
                            "backend, render its view, take no commands", read_only=True)
        if self.twin and self.time_mode != "realtime":
            raise IbvsInputError("follow_joint_states needs time_mode realtime (the robot sets the pace)")
        self._twin_state: tuple[np.ndarray, Any] | None = None
        shipped = package_share("scara_driver_sim") / "config" / "scenarios"
        path = shipped / "static_aruco.yaml" if not scenario_file else \
            shipped / f"{scenario_file}.yaml" if "/" not in scenario_file and not scenario_file.endswith(".yaml") \
            else Path(scenario_file)
        self.scenario = load_scenario(path)
        self.gate = declare_safety_gate(self, self.kinematics)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._requests: queue.Queue[tuple[Callable[[], object], queue.Queue]] = queue.Queue()
        self._answers: dict[float, np.ndarray] = {}
        self._answer_ready = threading.Condition()
        self._running = threading.Event()
        self._lockstep_timeouts = 0
        self.command_age = StageLatency("applied")
        self.loop_latency = StageLatency("image_to_command", window=LOOP_WINDOW)
        self._published_at: dict[float, float] = {}
        self._published_lock = threading.Lock()
        self._last_frame_time: float | None = None
        self._frames_unanswered = 0
        self._frames = 0
        self._last_frame: list[tuple[object, object]] = []
        self._rtf = 0.0
        self._time_slipped = 0.0
        self._rng = np.random.default_rng(self.scenario.seed)
        self._create_interfaces()
        self._diagnostics = DiagnosticsPublisher(self, "driver", hardware_id="pybullet")
        self.create_timer(0.5, self._report, clock=self._steady)
        self._running.set()
        self._world_ready: queue.Queue[SimWorld | BaseException] = queue.Queue(maxsize=1)
        self._thread = threading.Thread(target=self._run_world, args=(renderer, physics_rate, parallel_render),
                                        name="scara_sim",
                                        daemon=True)
        self._thread.start()
        self._scenario_path = path

    def on_start(self) -> None:
        """Wait for the simulation thread's world (PyBullet and the render worker take a second or more); the
        node runner calls it after the process's nodes exist, outside its participant-creation lock."""
        world = self._world_ready.get()
        if isinstance(world, BaseException):
            raise world
        self.world = world
        self.get_logger().info(f"scenario {self.scenario.name} ({self._scenario_path}), {self.time_mode}, "
                               f"renderer {self.world.renderer}")

    def _create_interfaces(self) -> None:
        if self.twin:
            self.create_subscription(JointState, "joint_states", self._on_robot_joints, 10)
        else:
            self.create_command_interfaces()
            self._joint_pub = self.create_publisher(JointState, "joint_states", 10)
            self._clock_pub = self.create_publisher(ClockMsg, "/clock", 10)
        self._image_pubs = [self.create_publisher(type_, f"stereo/{side}/{name}", qos_profile_sensor_data)
                            for side in ("left", "right")
                            for name, type_ in (("image_raw", Image), ("camera_info", CameraInfo))]
        self._target_pub = self.create_publisher(PoseStamped, "sim/target_pose", 10)
        self._camera_pose_pubs = [self.create_publisher(PoseStamped, f"sim/{side}_camera_pose", 10)
                                  for side in ("left", "right")]
        if not self.twin:
            self.create_service(SetBool, "scara/gripper", self._on_gripper)
        self.create_service(Trigger, "sim/reset", self._on_reset)
        self.create_service(Trigger, "sim/start", self._on_start)

    def _on_robot_joints(self, msg: JointState) -> None:
        try:
            q, _ = reorder_joint_state(msg.name, msg.position, msg.velocity, self.kinematics.joint_names)
            self._twin_state = (q, msg.header.stamp)
        except InvalidJointStateError:
            self.get_logger().warn("joint_states without the SCARA's joints", throttle_duration_sec=2.0)

    def _watchdog_now(self) -> float:
        return self.world.time if self.time_mode == "lockstep" else time.monotonic()

    def _accept(self, velocities: np.ndarray, stamp: Time | None) -> None:
        """Hand a validated command to the gate (realtime) or file it as the answer to a frame (lockstep).

        In lockstep a JointState answers the frame whose stamp it carries (frame 0 has stamp 0); in realtime
        a zero stamp means "unstamped" and skips the age check. Array commands carry no stamp at all.
        """
        stamp_s = None if stamp is None else stamp_to_seconds(stamp)
        with self._published_lock:
            published = None if stamp_s is None else self._published_at.pop(frame_key(stamp_s), None)
        if published is not None:
            self.loop_latency.add(time.monotonic() - published)
        try:
            if self.time_mode == "lockstep" and stamp_s is not None:
                self.gate.check_stamp_age(self.world.time - stamp_s)
                with self._answer_ready:
                    self._answers[frame_key(stamp_s)] = velocities
                    self._answer_ready.notify_all()
            else:
                age = None if not stamp_s else self.world.time - stamp_s
                self.gate.submit(velocities, self._watchdog_now(), stamp_age=age, stamp=stamp_s or None)
                if age is not None:
                    self.command_age.add(age)
        except CommandRejected as exc:
            self.get_logger().warn(f"command rejected: {exc}", throttle_duration_sec=1.0)

    def _in_sim_thread(self, action: Callable[[], object], timeout: float = 10.0) -> object:
        reply: queue.Queue = queue.Queue(maxsize=1)
        self._requests.put((action, reply))
        return reply.get(timeout=timeout)

    def _on_gripper(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        held = self._in_sim_thread(lambda: self.world.set_suction(request.data))
        response.success = bool(held) == request.data
        response.message = ("part held" if held else "nothing within reach of the suction cup") if request.data \
            else "released"
        return response

    def _on_reset(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        def reset() -> None:
            self.world.reset()
            self.gate.clear_command()
            with self._answer_ready:
                self._answers.clear()
        self._in_sim_thread(reset)
        response.success, response.message = True, "robot and scenario back at their start"
        return response

    def _serve_requests(self) -> None:
        while True:
            try:
                action, reply = self._requests.get_nowait()
            except queue.Empty:
                return
            try:
                reply.put(action())
            except Exception as exc:  # the caller's service reports it; the sim goes on
                reply.put(exc)

    def _run_world(self, renderer: str, physics_rate: float, parallel_render: bool) -> None:
        """The simulation thread: every PyBullet call happens here (EGL contexts are per thread)."""
        try:
            world = SimWorld(self.scenario, renderer=renderer, physics_rate=physics_rate, kinematics=self.kinematics,
                             parallel_render=parallel_render and self.publish_images)
        except BaseException as exc:  # reported to the constructor, which raises it
            self._world_ready.put(exc)
            return
        self.world = world
        self._world_ready.put(world)
        try:
            self._simulate()
        finally:
            self._bring_to_rest(world)
            world.close()

    def _bring_to_rest(self, world: SimWorld) -> None:
        """Latch the gate and command zero until the joints are at rest; publish that final state."""
        self.gate.estop()
        zero = np.zeros(len(self.kinematics.joint_names))
        for _ in range(REST_STEPS):
            world.step(zero)
            if np.abs(world.joint_state()[1]).max() < REST_VELOCITY:
                break
        if not self.twin:
            self._publish_joint_state()

    def _pipeline_connected(self) -> bool:
        images_seen = not self.publish_images or self._image_pubs[0].get_subscription_count() > 0
        return images_seen and self._command_sub.get_publisher_count() > 0

    def _simulate(self) -> None:
        if self.time_mode == "lockstep":
            self.get_logger().info("lockstep: holding sim time at 0 until images are subscribed and "
                                   "commands published")
            while self._running.is_set() and not self._pipeline_connected():
                self._serve_requests()
                time.sleep(0.01)
        frame_period = 1.0 / self.scenario.camera.fps
        dt = frame_period if self.twin else self.world.physics_period
        next_frame = self.world.time
        next_joint_state = self.world.time
        pending_frames: deque[float] = deque()
        wall_start, sim_start = time.monotonic(), self.world.time
        loop_start = wall_start
        while self._running.is_set():
            self._serve_requests()
            now = self.world.time
            self._apply_due_answers(pending_frames, now)
            twin_state = self._twin_state
            if self.twin:
                self.world.follow(self.world.joint_state()[0] if twin_state is None else twin_state[0], dt)
            if now >= next_frame - FRAME_EPSILON:
                self._publish_frame(now, None if twin_state is None else twin_state[1])
                if self.time_mode == "lockstep":
                    pending_frames.append(now)
                next_frame += frame_period
            self._apply_due_answers(pending_frames, now)
            if not self.twin:
                q, _ = self.world.joint_state()
                self.world.step(self.gate.output(q, self._watchdog_now(), dt))
                self._clock_pub.publish(ClockMsg(clock=seconds_to_stamp(self.world.time)))
            if not self.twin and self.world.time >= next_joint_state - FRAME_EPSILON:
                self._publish_joint_state()
                next_joint_state += self.joint_state_period
            elapsed_wall = time.monotonic() - wall_start
            elapsed_sim = self.world.time - sim_start
            if self.time_mode == "realtime" and elapsed_wall - elapsed_sim > MAX_CATCH_UP_S:
                wall_start += elapsed_wall - elapsed_sim - MAX_CATCH_UP_S
                self._time_slipped += elapsed_wall - elapsed_sim - MAX_CATCH_UP_S
                elapsed_wall = elapsed_sim + MAX_CATCH_UP_S
            since_start = time.monotonic() - loop_start
            self._rtf = elapsed_sim / since_start if since_start > 0 else 0.0
            if self.time_mode == "realtime" and elapsed_sim > elapsed_wall:
                time.sleep(elapsed_sim - elapsed_wall)

    def _apply_due_answers(self, pending_frames: deque[float], now: float) -> None:
        """Lockstep: the answers to the frames taken ``latency`` ago or earlier, oldest first. Called before a
        frame is taken (an answer due at that instant, latency = one frame period, acts before the camera sees
        the next frame, as in realtime) and after (latency 0: the answer to the frame just taken)."""
        while pending_frames and now >= pending_frames[0] + self.scenario.latency - FRAME_EPSILON:
            self._apply_answer(pending_frames.popleft())
            self._hold_at_start()

    def _hold_at_start(self) -> None:
        """With ``hold_until_started``: hold after the first frame, resending it and the joint state, until
        ``sim/start``."""
        if not self.hold_until_started or self._started.is_set():
            return
        self.get_logger().info("lockstep: holding at the first frame until sim/start")
        resend_at = time.monotonic() + LOCKSTEP_RESEND_S
        while self._running.is_set() and not self._started.is_set():
            self._serve_requests()
            if time.monotonic() >= resend_at:
                self._resend_frame()
                self._publish_joint_state()
                resend_at += LOCKSTEP_RESEND_S
            time.sleep(0.01)

    def _on_start(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self._started.set()
        response.success, response.message = True, f"sim time runs from {self.world.time:.3f} s"
        return response

    def _apply_answer(self, frame_time: float) -> None:
        key = frame_key(frame_time)
        start = time.monotonic()
        deadline = start + self.lockstep_timeout
        resend_at = start + LOCKSTEP_RESEND_S
        with self._answer_ready:
            while key not in self._answers and self._running.is_set():
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    break
                self._answer_ready.wait(min(remaining, 0.05))
                self._serve_requests()
                if time.monotonic() >= resend_at:
                    self._resend_frame()
                    resend_at += LOCKSTEP_RESEND_S
            answer = self._answers.pop(key, None)
            for stale in [k for k in self._answers if k < key]:
                del self._answers[stale]
        if answer is None:
            self._lockstep_timeouts += 1
            self.gate.submit(np.zeros(len(self.kinematics.joint_names)), self._watchdog_now())
            if self._running.is_set():
                self.get_logger().warn(f"lockstep: no answer to frame {frame_time:.3f} s within "
                                       f"{self.lockstep_timeout} s; going on with zero velocity",
                                       throttle_duration_sec=2.0)
        else:
            self.gate.submit(answer, self._watchdog_now())
            self.command_age.add(self.world.time - frame_time)

    def _publish_frame(self, now: float, twin_stamp=None) -> None:
        """One frame: images, camera_info and the ground-truth poses, stamped with the sim time, or for the twin
        with the stamp of the joint state it shows (the clock's now before the first one)."""
        stamp = seconds_to_stamp(now) if not self.twin else twin_stamp or self.get_clock().now().to_msg()
        self._frames += 1
        if not self.twin:
            self._clock_pub.publish(ClockMsg(clock=stamp))
            self._publish_joint_state()
        left_pose, right_pose = self.world.camera_poses()
        for publisher, pose in zip(self._camera_pose_pubs, (left_pose, right_pose)):
            publisher.publish(pose_msg(pose, stamp))
        self._target_pub.publish(pose_msg(self.world.part_pose(), stamp))
        if not self.publish_images:
            return
        images = self.world.render(self._rng)
        self._last_frame = []
        for index, (side, image) in enumerate(zip(("left", "right"), images)):
            header = Header(stamp=stamp, frame_id=f"{side}_camera_optical_frame")
            self._last_frame += [(self._image_pubs[2 * index], to_image_msg(image, "rgb8", header)),
                                 (self._image_pubs[2 * index + 1], self._camera_info(header, side == "right"))]
        self._last_frame_time = None if self.twin else now
        self._resend_frame()
        if not self.twin:
            self._mark_published(now)

    def _resend_frame(self) -> None:
        """(Re)publish the last frame's images and camera_info (lockstep resends a frame nobody answered); the
        loop latency of the frame counts from its last publication."""
        for publisher, msg in self._last_frame:
            publisher.publish(msg)
        key = None if self._last_frame_time is None else frame_key(self._last_frame_time)
        with self._published_lock:
            if key in self._published_at:
                self._published_at[key] = time.monotonic()

    def _mark_published(self, frame_time: float) -> None:
        """Remember when a frame went out; frames older than ``LOOP_FORGET_S`` whose command never came are
        counted as unanswered."""
        with self._published_lock:
            self._published_at[frame_key(frame_time)] = time.monotonic()
            old = [k for k in self._published_at if k < frame_time - LOOP_FORGET_S]
            for key in old:
                del self._published_at[key]
            self._frames_unanswered += len(old)

    def _camera_info(self, header: Header, right: bool) -> CameraInfo:
        cam, spec = self.world.camera, self.scenario.camera
        tx = -cam.fx * spec.baseline if right and self.world.rig.is_parallel else 0.0
        return CameraInfo(header=header, width=cam.width, height=cam.height, distortion_model="plumb_bob",
                          d=list(spec.distortion), k=cam.matrix.reshape(-1).tolist(),
                          r=np.eye(3).reshape(-1).tolist(),
                          p=[cam.fx, 0.0, cam.cx, tx, 0.0, cam.fy, cam.cy, 0.0, 0.0, 0.0, 1.0, 0.0])

    def _publish_joint_state(self) -> None:
        q, qd = self.world.joint_state()
        msg = JointState(name=list(self.kinematics.joint_names), position=q.tolist(), velocity=qd.tolist())
        msg.header.stamp = seconds_to_stamp(self.world.time)
        self._joint_pub.publish(msg)

    def _report(self) -> None:
        c = self.gate.counters
        level = "error" if self.gate.estopped else "warn" if self.gate.watchdog_tripped else "ok"
        message = "E-STOP latched" if self.gate.estopped else \
            "watchdog: no command, joints held at zero velocity" if self.gate.watchdog_tripped else "running"
        self._diagnostics.publish(level, message, {
            "backend": "pybullet", "time_mode": self.time_mode, "renderer": self.world.renderer,
            "scenario": self.scenario.name, "sim_time_s": f"{self.world.time:.3f}",
            "real_time_factor": f"{self._rtf:.3f}",
            "sim_time_slipped_s": f"{self._time_slipped:.3f}", "frames": self._frames, "estop": self.gate.estopped,
            "commands_accepted": c.accepted, "commands_rejected": c.rejected, "last_rejection": c.last_rejection,
            "watchdog_trips": c.watchdog_trips, "velocity_clamps": c.velocity_clamps,
            "acceleration_violations": c.acceleration_violations, "out_of_order_commands": c.out_of_order,
            **self.command_age.values(), **self.loop_latency.values(), "frames_unanswered": self._frames_unanswered,
            "position_clamps": c.position_clamps, "lockstep_timeouts": self._lockstep_timeouts,
            "suction_holding_part": self.world.suction_on})

    def on_shutdown(self) -> None:
        """Stop the sim thread, bring the robot to rest and publish the final, zero-velocity joint state."""
        self._running.clear()
        with self._answer_ready:
            self._answer_ready.notify_all()
        self._thread.join(timeout=10.0)
        self.get_logger().info("robot stopped")


def requested_backend(**node_options: Any) -> str:
    """The ``backend`` parameter the driver is started with (command line or parameter file)."""
    probe = Node("scara_driver", automatically_declare_parameters_from_overrides=True, **node_options)
    try:
        return str(probe.get_parameter("backend").value) if probe.has_parameter("backend") else "pybullet"
    finally:
        probe.destroy_node()


def make_driver(**node_options: Any) -> Node:
    """The driver node of the requested backend: PyBullet simulation or the serial bridge to hardware."""
    if requested_backend(**node_options) == "serial":
        from scara_driver_sim.serial_node import SerialDriverNode

        return SerialDriverNode(**node_options)
    return ScaraDriverNode(**node_options)


def main(args: Sequence[str] | None = None) -> int:
    """Run the driver until SIGINT/SIGTERM (the robot is stopped before the process exits)."""
    return run_node(make_driver, args)
