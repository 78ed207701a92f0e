"""The driver node's serial backend: the same topics, safety gate and e-stop as the PyBullet backend, on hardware.

``scara_driver_node --ros-args -p backend:=serial -p port:=/dev/ttyUSB0``. Every ``control_rate`` period:
read the link (:class:`SerialBridge`), publish the firmware's joint state on ``/joint_states`` (stamped
with the ROS clock: wall time on hardware), and send the gate's output (:class:`SafetyGate`: watchdog,
velocity and position limits, e-stop) as the velocity set-point. The firmware side stops the robot when
it stops hearing the host (protocol heartbeat); the driver reports it, and reports a stalled or
unplugged link as ERROR on ``/diagnostics`` and keeps reconnecting.
"""
from __future__ import annotations

import time
from typing import Any

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from ibvs_common.diagnostics import DiagnosticsPublisher
from ibvs_common.parameters import declare, declare_kinematics
from ibvs_common.stamps import age_s, stamp_to_seconds
from scara_driver_sim import protocol as p
from scara_driver_sim.commands import DriverCommands, declare_safety_gate
from scara_driver_sim.safety import CommandRejected
from scara_driver_sim.serial_bridge import READY, SerialBridge


class SerialDriverNode(DriverCommands, Node):
    """The SCARA driver on a serial link to the robot controller's firmware."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__("scara_driver", **node_options)
        self.kinematics = declare_kinematics(self)
        declare(self, "backend", "serial", "robot backend", choices=("pybullet", "serial"), read_only=True)
        self.bridge = SerialBridge(
            port=declare(self, "port", "/dev/ttyUSB0", "serial device of the robot controller", read_only=True),
            baud=declare(self, "baud", 115200, "baud rate", minimum=1200, maximum=4_000_000, read_only=True),
            heartbeat_period=declare(self, "heartbeat_period", 0.1, "host heartbeat period (s)", minimum=0.01,
                                     maximum=1.0, read_only=True),
            firmware_timeout=declare(self, "firmware_timeout", 0.3, "s without firmware frames: link STALLED",
                                     minimum=0.05, maximum=5.0, read_only=True))
        self.period = 1.0 / declare(self, "control_rate", 100.0, "command and joint state rate (Hz)", minimum=10.0,
                                    maximum=1000.0, read_only=True)
        self.gate = declare_safety_gate(self, self.kinematics)
        self.create_command_interfaces()
        self._joint_pub = self.create_publisher(JointState, "joint_states", 10)
        self.create_service(SetBool, "scara/gripper", self._on_gripper)
        self._diagnostics = DiagnosticsPublisher(self, "driver", hardware_id=f"serial:{self.bridge.port}")
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(self.period, self._control, clock=steady)
        self.create_timer(0.5, self._report, clock=steady)
        self.get_logger().info(f"serial backend on {self.bridge.port} at {self.bridge.baud} baud")

    def _accept(self, velocities: np.ndarray, stamp) -> None:
        stamp_s = None if stamp is None else stamp_to_seconds(stamp)
        age = None if not stamp_s else age_s(self.get_clock(), stamp_s)
        try:
            self.gate.submit(velocities, time.monotonic(), stamp_age=age, stamp=stamp_s or None)
        except CommandRejected as exc:
            self.get_logger().warn(f"command rejected: {exc}", throttle_duration_sec=1.0)

    def on_estop_changed(self, engaged: bool) -> None:
        """Mirror the gate's e-stop on the firmware."""
        self.bridge.send_estop(engaged)

    def _control(self) -> None:
        now = time.monotonic()
        states = self.bridge.poll(now)
        if states:
            latest = states[-1]
            msg = JointState(name=list(self.kinematics.joint_names), position=latest.position.tolist(),
                             velocity=latest.velocity.tolist())
            msg.header.stamp = self.get_clock().now().to_msg()
            self._joint_pub.publish(msg)
        if self.bridge.latest is not None and self.bridge.state == READY:
            self.bridge.send_velocity(self.gate.output(self.bridge.latest.position, now, self.period))

    def _on_gripper(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        if self.bridge.state != READY:
            response.success, response.message = False, f"link {self.bridge.state}"
            return response
        self.bridge.send_gripper(request.data)
        response.success, response.message = True, "suction on" if request.data else "released"
        return response

    def _report(self) -> None:
        bridge, c, stats = self.bridge, self.bridge.counters, self.bridge.decoder.stats
        latest = bridge.latest
        heartbeat_lost = latest is not None and latest.flag(p.FLAG_HEARTBEAT_LOST)
        level = "error" if bridge.state != READY or self.gate.estopped else "warn" if heartbeat_lost or \
            self.gate.watchdog_tripped else "ok"
        message = f"link {bridge.state}" + (": firmware stopped the robot (host heartbeat lost)" if heartbeat_lost
                                            else "") + ("; E-STOP latched" if self.gate.estopped else "")
        g = self.gate.counters
        self._diagnostics.publish(level, message, {
            "backend": "serial", "port": bridge.port, "link": bridge.state,
            "firmware_version": "n/a" if bridge.firmware_version is None else f"0x{bridge.firmware_version:04x}",
            "reconnects": c.reconnects, "disconnects": c.disconnects, "stalls": c.stalls,
            "firmware_heartbeat_losses": c.firmware_heartbeat_losses, "firmware_errors": c.firmware_errors,
            "malformed_frames": c.malformed, "crc_errors": stats.crc_errors, "bad_headers": stats.bad_headers,
            "dropped_bytes": stats.dropped_bytes, "frames": stats.frames, "sent_commands": c.sent_commands,
            "last_error": c.last_error, "estop": self.gate.estopped, "commands_accepted": g.accepted,
            "commands_rejected": g.rejected, "watchdog_trips": g.watchdog_trips, "velocity_clamps": g.velocity_clamps,
            "acceleration_violations": g.acceleration_violations, "out_of_order_commands": g.out_of_order,
            "position_clamps": g.position_clamps,
            "firmware_flags": "n/a" if latest is None else f"0x{latest.flags:02x}"})

    def on_shutdown(self) -> None:
        """Zero velocity to the firmware, then close the port."""
        self.bridge.close()
