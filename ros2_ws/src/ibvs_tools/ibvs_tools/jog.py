"""``ibvs_jog``: jog the SCARA from a terminal and teach set-points, through the driver's normal command topic.

Keys (hold to move; the motion stops when the key's auto-repeat stops, on space, and when the terminal is
lost): ``c`` switches joint / tool mode. Joint mode: ``u/j`` shoulder +/-, ``i/k`` elbow, ``o/l`` quill (down
/ up), ``p/;`` wrist. Tool mode (flange frame, z down): ``w/s`` x, ``a/d`` y, ``f/r`` z (down / up), ``q/e``
yaw. ``+``/``-`` speed (fraction of the joint velocity limits), ``t`` teach the set-point
(``ibvs/teach_setpoint``), ``n`` enable the servo, ``m`` disable it (``ibvs/enable``), ``x`` quit. The joint
positions and limits are shown live.

Without a terminal, ``--move joint:NAME:DELTA`` / ``--move tool:AXIS:DELTA``, ``--teach``, ``--enable`` and
``--disable`` run in the order given, then the tool exits (exit code 1 when a step or a call fails). Commands
go to ``scara/joint_velocity_cmd`` (stamped, 50 Hz; ``--use-sim-time`` against a simulated pipeline), so the
driver's safety gate and watchdog apply.
"""
from __future__ import annotations

import argparse
import os
import select
import signal
import sys
import termios
import time
import tty
from collections.abc import Sequence

import numpy as np

from ibvs_core.errors import IbvsInputError
from ibvs_tools.jogging import (
    JOINT_KEYS,
    TOOL_KEYS,
    JogError,
    KeyHold,
    MoveStep,
    held_at_limits,
    joint_velocity,
    status_line,
    tool_velocity,
    toward,
)
from scara_description.kinematics import InvalidJointStateError, ScaraKinematics, reorder_joint_state

PERIOD_S = 0.02


class Jogger:
    """The ROS side: joint states in, stamped velocity commands out, the controller's services."""

    def __init__(self, node) -> None:
        from sensor_msgs.msg import JointState
        from std_srvs.srv import SetBool, Trigger

        self.node = node
        self.kinematics = ScaraKinematics()
        self.q: np.ndarray | None = None
        self._joint_state = JointState
        self._commands = node.create_publisher(JointState, "scara/joint_velocity_cmd", 10)
        node.create_subscription(JointState, "joint_states", self._on_joints, 10)
        self._teach = node.create_client(Trigger, "ibvs/teach_setpoint")
        self._enable = node.create_client(SetBool, "ibvs/enable")
        self._trigger, self._set_bool = Trigger, SetBool

    def _on_joints(self, msg) -> None:
        try:
            self.q, _ = reorder_joint_state(msg.name, msg.position, msg.velocity, self.kinematics.joint_names)
        except InvalidJointStateError:
            pass

    def spin(self, seconds: float) -> None:
        """Handle callbacks for ``seconds``."""
        import rclpy

        deadline = time.monotonic() + seconds
        while True:
            rclpy.spin_once(self.node, timeout_sec=max(0.0, min(0.01, deadline - time.monotonic())))
            if time.monotonic() >= deadline:
                return

    def wait_for_driver(self, timeout: float = 20.0) -> bool:
        """True once a joint state has arrived and the driver's subscription has matched the commands (discovery
        matches the two directions separately: keys pressed before the second would move nothing)."""
        from ibvs_common.graph import wait_until

        return wait_until(self.node, self._driver_ready, timeout)

    def _driver_ready(self) -> bool:
        return self.q is not None and self._commands.get_subscription_count() > 0

    def command(self, velocity: np.ndarray) -> None:
        """One stamped command, held back at position limits."""
        if self.q is not None:
            velocity = held_at_limits(velocity, self.q, self.kinematics)
        msg = self._joint_state(name=list(self.kinematics.joint_names), velocity=[float(v) for v in velocity])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self._commands.publish(msg)

    def call(self, which: str) -> tuple[bool, str]:
        """``teach``, ``enable`` or ``disable``: the controller's answer."""
        from ibvs_common.graph import call_service

        client = self._teach if which == "teach" else self._enable
        request = self._trigger.Request() if which == "teach" else self._set_bool.Request(data=which == "enable")
        response = call_service(self.node, client, request, 20.0)
        if response is None:
            return False, f"{client.srv_name} is not available or did not answer"
        return bool(response.success), response.message

    def move(self, step: MoveStep, speed: float, timeout: float = 60.0) -> None:
        """Drive one step to its target (closed loop on the joint states), then stop."""
        target = step.target(self.q, self.kinematics)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            velocity, reached = toward(target, self.q, speed, self.kinematics)
            self.command(velocity)
            if reached:
                return
            self.spin(PERIOD_S)
        self.command(np.zeros(4))
        raise JogError(f"{step} not reached in {timeout:.0f} s (at {np.round(self.q, 4).tolist()})")


def run_steps(jogger: Jogger, actions: Sequence[tuple[str, str]], speed: float) -> int:
    """The ``--move`` / ``--teach`` / ``--enable`` / ``--disable`` actions in order; 0 when all succeeded."""
    for kind, value in actions:
        if kind == "move":
            jogger.move(MoveStep.parse(value), speed)
            jogger.command(np.zeros(4))
            print(f"ibvs_jog: {value} done, joints {np.round(jogger.q, 4).tolist()}", flush=True)
        else:
            ok, message = jogger.call(kind)
            print(f"ibvs_jog: {kind}: {'ok' if ok else 'FAILED'}: {message}", flush=True)
            if not ok:
                return 1
    jogger.command(np.zeros(4))
    return 0


def run_keys(jogger: Jogger, speed: float) -> int:
    """The interactive terminal session."""
    stdin = sys.stdin.fileno()
    saved = termios.tcgetattr(stdin)
    signal.signal(signal.SIGHUP, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    hold, mode, shown = KeyHold(), "joint", 0.0
    tty.setcbreak(stdin)
    try:
        while True:
            now = time.monotonic()
            readable, _, _ = select.select([stdin], [], [], PERIOD_S)
            if readable:
                data = os.read(stdin, 32)
                if not data:
                    break
                for key in data.decode(errors="ignore"):
                    if key == "x":
                        return 0
                    if key == " ":
                        hold.release()
                    elif key == "c":
                        mode = "tool" if mode == "joint" else "joint"
                        hold.release()
                    elif key in "+-":
                        speed = float(np.clip(speed * (1.25 if key == "+" else 0.8), 0.02, 1.0))
                    elif key in "tnm":
                        ok, message = jogger.call({"t": "teach", "n": "enable", "m": "disable"}[key])
                        print(f"\r\033[K{'ok' if ok else 'FAILED'}: {message}", flush=True)
                    elif key in (JOINT_KEYS if mode == "joint" else TOOL_KEYS):
                        hold.press(key, now)
            key = hold.active(time.monotonic())
            velocity = np.zeros(4)
            if key and jogger.q is not None:
                index, direction = (JOINT_KEYS if mode == "joint" else TOOL_KEYS)[key]
                velocity = joint_velocity(index, direction, speed, jogger.kinematics) if mode == "joint" else \
                    tool_velocity(index, direction, speed, jogger.q, jogger.kinematics)
            jogger.command(velocity)
            jogger.spin(0.0)
            if jogger.q is not None and now - shown > 0.2:
                shown = now
                print("\r\033[K" + status_line(jogger.q, jogger.kinematics, mode, speed), end="", flush=True)
    except (OSError, termios.error, KeyboardInterrupt):
        pass
    finally:
        jogger.command(np.zeros(4))
        try:
            termios.tcsetattr(stdin, termios.TCSADRAIN, saved)
            print()
        except (OSError, termios.error):
            pass  # the terminal is gone: nothing to restore
    return 0


class _Ordered(argparse.Action):
    def __call__(self, parser, namespace, values, option_string=None):
        namespace.actions = [*getattr(namespace, "actions", []), (self.dest, values)]


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog="ibvs_jog", description=__doc__.splitlines()[0])
    parser.add_argument("--speed", type=float, default=0.2, help="fraction of the joint velocity limits")
    parser.add_argument("--namespace", default="", help="the cell's namespace (e.g. cell1)")
    parser.add_argument("--use-sim-time", action="store_true",
                        help="stamp commands with /clock (a simulated pipeline, use_sim_time: true)")
    parser.add_argument("--move", action=_Ordered, metavar="STEP", help="joint:NAME:DELTA or tool:AXIS:DELTA")
    for name in ("teach", "enable", "disable"):
        parser.add_argument(f"--{name}", action=_Ordered, nargs=0, help=f"call the controller: {name}")
    parser.set_defaults(actions=[])
    args = parser.parse_args(argv)
    if not 0.0 < args.speed <= 1.0:
        parser.error("--speed is a fraction of the velocity limits, in (0, 1]")
    import rclpy

    from ibvs_common.ros_env import apply_ros_environment

    apply_ros_environment()
    rclpy.init()
    from rclpy.parameter import Parameter

    node = rclpy.create_node("ibvs_jog", namespace=args.namespace or None,
                             parameter_overrides=[Parameter("use_sim_time", value=args.use_sim_time)])
    jogger = Jogger(node)
    try:
        if not jogger.wait_for_driver():
            print("ibvs_jog: no joint_states from the driver, or it does not take the commands", file=sys.stderr)
            return 1
        if args.actions:
            return run_steps(jogger, args.actions, args.speed)
        if not sys.stdin.isatty():
            print("ibvs_jog: no terminal: give --move / --teach / --enable steps", file=sys.stderr)
            return 2
        return run_keys(jogger, args.speed)
    except IbvsInputError as exc:
        print(f"ibvs_jog: {exc}", file=sys.stderr)
        return 1
    finally:
        jogger.command(np.zeros(4))
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
