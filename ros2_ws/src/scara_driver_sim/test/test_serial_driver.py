"""The driver node's serial backend on a pty, with link faults: against the Python firmware emulator and
against the reference firmware's AVR build running in simavr (scara_firmware_sim)."""
import sys

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from ibvs_common.graph import call_service
from ibvs_common.processes import ManagedProcess
from ibvs_testing import node_process, wait_until

JOINTS = ["shoulder_joint", "elbow_joint", "quill_joint", "wrist_joint"]


FIRMWARES = {"python": ("scara_driver_sim.firmware_emulator", "0x0102"),
             "avr": ("scara_driver_sim.firmware_sim", "0x0200")}


@pytest.fixture(params=sorted(FIRMWARES))
def firmware_kind(request):
    return request.param


def emulator(tmp_path, env, kind, *args):
    link = tmp_path / "scara_tty"
    process = ManagedProcess("firmware", [sys.executable, "-m", FIRMWARES[kind][0], "--link", str(link), *args], env)
    return process, link


class Observer:
    def __init__(self, probe):
        self.probe = probe
        self.joints, self.diagnostics = [], []
        probe.create_subscription(JointState, "/joint_states", self.joints.append, 50)
        probe.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 50)
        self.commands = probe.create_publisher(JointState, "/scara/joint_velocity_cmd", 10)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.startswith("scara_driver"):
                level = status.level if isinstance(status.level, int) else ord(status.level)
                self.diagnostics.append((level, status.message, {kv.key: kv.value for kv in status.values}))

    def command(self, velocity, seconds):
        """Stream a velocity command at 50 Hz for ``seconds`` (wall)."""
        import time

        end = time.monotonic() + seconds
        while time.monotonic() < end:
            msg = JointState(name=JOINTS, velocity=[float(v) for v in velocity])
            msg.header.stamp = self.probe.get_clock().now().to_msg()
            self.commands.publish(msg)
            wait_until(self.probe, lambda: False, 0.02)

    def position(self):
        return np.array(self.joints[-1].position)

    def drive_and_check(self, velocity, seconds):
        """Stream ``velocity``; the firmware must report it as its joints' speed, and the joints must move along
        it. The AVR build runs in simavr paced to the wall clock, and on a loaded machine it slips behind (its
        real-time factor, printed at exit, was 0.5 with four busy processes on the two cores): the distance in
        wall time is checked for its direction and proportion, and for at least 30 % of its length."""
        velocity = np.asarray(velocity, dtype=float)
        start, first = self.position(), len(self.joints)
        self.command(velocity, seconds)
        moving = velocity != 0.0
        fastest = np.max([np.abs(np.array(m.velocity)) for m in self.joints[first:]], axis=0)
        np.testing.assert_allclose(fastest[moving], np.abs(velocity[moving]), rtol=0.05)
        scale = (self.position() - start)[moving] / (velocity[moving] * seconds)
        assert np.all((0.3 < scale) & (scale < 1.3)) and np.ptp(scale) < 0.15, scale

    def saw(self, predicate):
        return any(predicate(level, message, values) for level, message, values in self.diagnostics)


def test_serial_driver_moves_the_emulated_robot_and_stops_on_watchdog_and_estop(ros_env, probe, tmp_path,
                                                                                firmware_kind):
    firmware, link = emulator(tmp_path, ros_env, firmware_kind)
    observer = Observer(probe)
    try:
        with node_process("scara_driver_sim", "scara_driver_node", ros_env,
                          ["-p", "backend:=serial", "-p", f"port:={link}"]) as driver:
            assert wait_until(probe, lambda: len(observer.joints) > 10, 30.0), driver.lines + firmware.lines
            assert wait_until(probe, lambda: observer.commands.get_subscription_count() > 0, 10.0)
            observer.drive_and_check([0.2, -0.1, 0.0, 0.3], 1.0)
            wait_until(probe, lambda: False, 0.5)
            held = observer.position()
            wait_until(probe, lambda: False, 0.5)
            assert np.abs(observer.position() - held).max() < 1e-3, "the watchdog stops the robot"
            response = call_service(probe, probe.create_client(Trigger, "/scara/estop"), Trigger.Request(), 20.0)
            assert response is not None and response.success
            before = observer.position()
            observer.command([0.3, 0.3, 0.0, 0.3], 0.6)
            assert np.abs(observer.position() - before).max() < 1e-3, "e-stop: no motion"
            assert wait_until(probe, lambda: observer.saw(lambda level, m, v: v.get("link") == "READY"
                                                          and v.get("firmware_version") == FIRMWARES[firmware_kind][1]
                                                          and "E-STOP" in m and level == 2), 5.0)
        assert driver.poll() == 0, driver.lines
    finally:
        firmware.stop()


def test_corrupted_and_lost_bytes_are_counted_and_motion_goes_on(ros_env, probe, tmp_path, firmware_kind):
    firmware, link = emulator(tmp_path, ros_env, firmware_kind, "--corrupt-rate", "0.1", "--drop-rate", "0.002",
                              "--seed", "3")
    observer = Observer(probe)
    try:
        with node_process("scara_driver_sim", "scara_driver_node", ros_env,
                          ["-p", "backend:=serial", "-p", f"port:={link}"]) as driver:
            assert wait_until(probe, lambda: len(observer.joints) > 10, 30.0), driver.lines + firmware.lines
            observer.drive_and_check([0.2, 0.0, 0.0, 0.0], 1.0)
            assert wait_until(probe, lambda: observer.saw(lambda level, m, v: int(v.get("crc_errors", 0)) > 3
                                                          and int(v.get("dropped_bytes", 0)) > 0), 5.0)
    finally:
        firmware.stop()


def test_unplug_replug_and_a_stalled_firmware_are_reported_and_recovered(ros_env, probe, tmp_path, firmware_kind):
    firmware, link = emulator(tmp_path, ros_env, firmware_kind, "--unplug-after", "4", "--unplug-for", "1.5",
                              "--stall-after", "9", "--stall-for", "1.5")
    observer = Observer(probe)
    try:
        with node_process("scara_driver_sim", "scara_driver_node", ros_env,
                          ["-p", "backend:=serial", "-p", f"port:={link}"]) as driver:
            assert wait_until(probe, lambda: len(observer.joints) > 10, 30.0), driver.lines + firmware.lines
            assert wait_until(probe, lambda: observer.saw(lambda level, m, v: v.get("link") == "DISCONNECTED"
                                                          and level == 2), 15.0), firmware.lines
            assert wait_until(probe, lambda: observer.saw(lambda level, m, v: v.get("link") == "READY"
                                                          and int(v["reconnects"]) >= 2), 10.0)
            assert wait_until(probe, lambda: observer.saw(lambda level, m, v: v.get("link") == "STALLED"
                                                          and level == 2), 15.0)
            recovered = len(observer.diagnostics)
            assert wait_until(probe, lambda: any(v.get("link") == "READY" and int(v["stalls"]) >= 1
                                                 for _, _, v in observer.diagnostics[recovered:]), 10.0)
            count = len(observer.joints)
            assert wait_until(probe, lambda: len(observer.joints) > count + 20, 5.0), "joint states flow again"
        assert driver.poll() == 0
    finally:
        firmware.stop()
