"""The command side every driver backend shares: velocity topics and e-stop services into the safety gate.

A node using :class:`DriverCommands` has ``self.gate`` (a :class:`SafetyGate`), ``self.kinematics`` and an
``_accept(velocities, stamp)`` that hands a validated command to its backend's timing.
"""
from __future__ import annotations

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from ibvs_common.parameters import declare
from scara_description.kinematics import JointLimits, ScaraKinematics
from scara_driver_sim.safety import CommandRejected, SafetyGate, velocities_from_array, velocities_from_named


def declare_safety_gate(node, kinematics: ScaraKinematics) -> SafetyGate:
    """The safety gate of a driver node, with its ``watchdog_timeout`` and ``max_command_age`` parameters."""
    return SafetyGate(JointLimits.from_kinematics(kinematics),
                      watchdog_timeout=declare(node, "watchdog_timeout", 0.1, "s without a valid command before "
                                               "zero velocity", minimum=0.01, maximum=5.0),
                      max_command_age=declare(node, "max_command_age", 0.5, "reject stamped commands older (or "
                                              "further in the future) than this (s)", minimum=0.01, maximum=60.0))


class DriverCommands:
    """Mixin for rclpy driver nodes: ``/scara/joint_velocity_cmd`` (JointState, stamped),
    ``/scara/velocity_controller/commands`` (Float64MultiArray, ros2_control style), ``/scara/estop`` and
    ``/scara/release_estop`` (Trigger)."""

    def create_command_interfaces(self) -> None:
        """Subscriptions and services (call once from the node's constructor)."""
        self._command_sub = self.create_subscription(JointState, "scara/joint_velocity_cmd",
                                                     self._on_joint_command, 10)
        self.create_subscription(Float64MultiArray, "scara/velocity_controller/commands", self._on_array_command, 10)
        self.create_service(Trigger, "scara/estop", self._on_estop)
        self.create_service(Trigger, "scara/release_estop", self._on_release)

    def _reject(self, exc: CommandRejected) -> None:
        self.gate.reject(str(exc))
        self.get_logger().warn(f"command rejected: {exc}", throttle_duration_sec=1.0)

    def _on_joint_command(self, msg: JointState) -> None:
        try:
            velocities = velocities_from_named(list(msg.name), list(msg.velocity), self.kinematics.joint_names)
        except CommandRejected as exc:
            self._reject(exc)
            return
        self._accept(velocities, msg.header.stamp)

    def _on_array_command(self, msg: Float64MultiArray) -> None:
        try:
            velocities = velocities_from_array(list(msg.data), len(self.kinematics.joint_names))
        except CommandRejected as exc:
            self._reject(exc)
            return
        self._accept(velocities, None)

    def _on_estop(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.gate.estop()
        self.on_estop_changed(True)
        self.get_logger().warn("E-STOP latched")
        response.success, response.message = True, "e-stop latched: zero velocity until released"
        return response

    def _on_release(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.gate.release_estop()
        self.on_estop_changed(False)
        response.success, response.message = True, "e-stop released; motion resumes with the next command"
        return response

    def on_estop_changed(self, engaged: bool) -> None:
        """Hook for a backend with its own e-stop (the firmware's); the gate has already latched."""
