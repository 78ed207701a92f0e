"""The driver node as a real ROS process: commands, watchdog, limits, bad input, e-stop, images, lockstep."""
import hashlib
import math
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from ibvs_common.graph import call_service
from ibvs_testing import node_process, wait_until
from scara_description.kinematics import ScaraKinematics

KIN = ScaraKinematics()
NAMES = list(KIN.joint_names)
SMALL_CAMERA = "camera: {width: 160, height: 120, fx: 155.5, fy: 155.5, cx: 80.0, cy: 60.0, fps: 30.0}\n"


def stamp_seconds(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


def scenario_file(tmp_path, robot_start=(0.2, 1.5, 0.05, 0.3), extra=""):
    path = tmp_path / "scenario.yaml"
    path.write_text(f"name: test\nrobot_start: {[float(v) for v in robot_start]}\npart: aruco\n{SMALL_CAMERA}{extra}")
    return path


class Driver:
    """A running driver process plus the probe's subscriptions to its outputs."""

    def __init__(self, probe, process):
        self.probe, self.process = probe, process
        self.states, self.images, self.infos, self.diagnostics, self.clock = [], [], [], [], []
        probe.create_subscription(JointState, "/joint_states", lambda m: self.states.append((time.monotonic(), m)), 100)
        probe.create_subscription(Image, "/stereo/left/image_raw", self.images.append, qos_profile_sensor_data)
        probe.create_subscription(CameraInfo, "/stereo/right/camera_info", self.infos.append, qos_profile_sensor_data)
        probe.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, 10)
        probe.create_subscription(Clock, "/clock", self.clock.append, 10)
        self.command_pub = probe.create_publisher(JointState, "/scara/joint_velocity_cmd", 10)
        self.array_pub = probe.create_publisher(Float64MultiArray, "/scara/velocity_controller/commands", 10)
        assert wait_until(probe, lambda: self.states or process.poll() is not None, 30.0), process.lines
        assert process.poll() is None, process.lines
        assert wait_until(probe, lambda: self.states and self.command_pub.get_subscription_count() > 0, 30.0), \
            process.lines

    def sim_time(self):
        return stamp_seconds(self.states[-1][1].header.stamp)

    def command(self, velocities, names=NAMES, stamp=None):
        msg = JointState(name=list(names), velocity=[float(v) for v in velocities])
        if stamp is None:
            msg.header.stamp = self.states[-1][1].header.stamp
        else:
            msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp), int(round((stamp % 1) * 1e9))
        self.command_pub.publish(msg)

    def drive(self, velocities, seconds, rate=50.0):
        """Publish the command at ``rate`` for ``seconds`` of wall time."""
        self.drive_until(velocities, lambda: False, seconds, rate)

    def drive_until(self, velocities, condition, timeout, rate=50.0):
        """Publish the command at ``rate`` until ``condition()`` holds (True) or ``timeout`` s pass (False)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.command(velocities)
            if wait_until(self.probe, condition, 1.0 / rate):
                return True
        return False

    def rejected(self):
        """The commands the driver has reported rejected on /diagnostics so far."""
        return int(self.last_diagnostic()[1]["commands_rejected"]) if self.diagnostics else 0

    def spin(self, seconds):
        wait_until(self.probe, lambda: False, seconds)

    def call(self, service_type, name, request):
        response = call_service(self.probe, self.probe.create_client(service_type, name), request, 40.0)
        assert response is not None, name
        return response

    def last_diagnostic(self):
        values = {kv.key: kv.value for kv in self.diagnostics[-1].status[0].values}
        return self.diagnostics[-1].status[0], values


def start_driver(ros_env, probe, scenario, *params):
    args = ["-p", f"scenario_file:={scenario}", "-p", "renderer:=tiny", *sum((["-p", p] for p in params), [])]
    return node_process("scara_driver_sim", "scara_driver_node", ros_env, args)


def test_commands_move_joints_watchdog_stops_and_shutdown_rests(ros_env, probe, tmp_path):
    with start_driver(ros_env, probe, scenario_file(tmp_path)) as process:
        driver = Driver(probe, process)
        velocity = np.array([0.2, -0.3, 0.02, 0.5])
        driver.drive(velocity, 1.5)
        last_command = time.monotonic()
        moving = [(stamp_seconds(m.header.stamp), np.array(m.position)) for t, m in driver.states
                  if t < last_command - 0.2 and np.allclose(m.velocity, velocity, rtol=0.02, atol=1e-3)]
        assert len(moving) > 20
        (t0, q0), (t1, q1) = moving[0], moving[-1]
        # (rtol 5 %: with another test process busy beside it, one end's stamp came a frame (33 ms) off its
        # position over the 1.2 s: 2.8 %)
        np.testing.assert_allclose((q1 - q0) / (t1 - t0), velocity, rtol=0.05)
        driver.spin(0.5)
        stopped = [t for t, m in driver.states if t > last_command and np.abs(m.velocity).max() < 1e-3]
        # the 0.1 s watchdog (wall time), the braking, the next world step and the state's delivery to this probe:
        # 0.21-0.22 s with two busy processes on the two cores, whose frames lag (lockstep braking: test_safety_trials)
        assert stopped and stopped[0] - last_command < 0.1 + 0.2, "watchdog did not stop the robot in time"
        driver.drive(velocity, 0.5)
        count = len(driver.states)
    assert process.poll() == 0
    wait_until(probe, lambda: False, 0.3)
    final = driver.states[-1][1]
    assert len(driver.states) > count and np.abs(final.velocity).max() < 1e-3, "robot not at rest on shutdown"


def test_limits_hold_under_random_commands(ros_env, probe, tmp_path):
    start = (KIN.upper[0] - 0.05, KIN.lower[1] + 0.05, KIN.upper[2] - 0.005, KIN.upper[3] - 0.1)
    rng = np.random.default_rng(1)
    with start_driver(ros_env, probe, scenario_file(tmp_path, start)) as process:
        driver = Driver(probe, process)
        for _ in range(15):
            driver.drive(rng.normal(size=4) * KIN.velocity_limits * 3.0, 0.2)
        positions = np.array([m.position for _, m in driver.states])
        velocities = np.array([m.velocity for _, m in driver.states])
        assert np.all(positions >= KIN.lower - 1e-4) and np.all(positions <= KIN.upper + 1e-4)
        assert np.all(np.abs(velocities) <= KIN.velocity_limits * 1.02)
        assert np.any(np.isclose(positions, KIN.upper, atol=2e-3) | np.isclose(positions, KIN.lower, atol=2e-3))
        wait_until(probe, lambda: int(driver.last_diagnostic()[1]["position_clamps"]) > 0, 3.0)
        assert int(driver.last_diagnostic()[1]["position_clamps"]) > 0


def test_bad_commands_are_rejected_without_motion(ros_env, probe, tmp_path):
    with start_driver(ros_env, probe, scenario_file(tmp_path), "max_command_age:=0.2") as process:
        driver = Driver(probe, process)
        assert wait_until(probe, lambda: driver.sim_time() > 1.0, 20.0)
        q_before = np.array(driver.states[-1][1].position)
        for _ in range(10):
            driver.command([0.3, np.nan, 0.0, 0.0])
            driver.command([0.3, 0.0, 0.0, 0.0], names=["shoulder_joint", "elbow_joint", "quill_joint", "hand"])
            driver.command([0.3, 0.0, 0.0])
            driver.command([0.3, 0.0, 0.0, 0.0], stamp=driver.sim_time() - 0.8)
            driver.command([0.3, 0.0, 0.0, 0.0], stamp=driver.sim_time() + 1000.0)
            driver.array_pub.publish(Float64MultiArray(data=[0.3, 0.0]))
            driver.spin(0.05)
        # 60 bad commands; a busy driver's queue drops some (49 counted with another test process beside it)
        assert wait_until(probe, lambda: driver.rejected() >= 40, 10.0), driver.rejected()
        np.testing.assert_allclose(driver.states[-1][1].position, q_before, atol=1e-6)
        status, values = driver.last_diagnostic()
        assert int(values["commands_accepted"]) == 0
        assert values["last_rejection"]
        driver.array_pub.publish(Float64MultiArray(data=[0.0, 0.0, 0.0, 0.4]))
        assert wait_until(probe, lambda: driver.states[-1][1].velocity[3] > 0.3, 5.0), "array command ignored"
        assert process.poll() is None


def test_estop_latches_until_released(ros_env, probe, tmp_path):
    with start_driver(ros_env, probe, scenario_file(tmp_path)) as process:
        driver = Driver(probe, process)
        driver.drive([0.3, 0.0, 0.0, 0.0], 0.3)
        assert driver.call(Trigger, "/scara/estop", Trigger.Request()).success
        driver.drive([0.3, 0.0, 0.0, 0.0], 0.8)
        latest = [m for t, m in driver.states[-20:]]
        assert all(abs(m.velocity[0]) < 1e-3 for m in latest)
        driver.spin(0.6)
        status, values = driver.last_diagnostic()
        assert values["estop"] == "True" and status.level == status.ERROR
        assert driver.call(Trigger, "/scara/release_estop", Trigger.Request()).success
        assert driver.drive_until([0.3, 0.0, 0.0, 0.0], lambda: abs(driver.states[-1][1].velocity[0] - 0.3) < 0.01,
                                  10.0), "no motion after the release"


def test_images_camera_info_clock_gripper_and_reset(ros_env, probe, tmp_path):
    with start_driver(ros_env, probe, scenario_file(tmp_path)) as process:
        driver = Driver(probe, process)
        assert wait_until(probe, lambda: len(driver.images) > 3 and driver.infos and driver.clock, 20.0)
        image, info = driver.images[-1], driver.infos[-1]
        assert (image.width, image.height, image.encoding) == (160, 120, "rgb8")
        assert image.header.frame_id == "left_camera_optical_frame"
        assert info.p[3] == pytest.approx(-155.5 * 0.06) and info.k[0] == 155.5
        frame_times = [stamp_seconds(i.header.stamp) for i in driver.images[-4:]]
        np.testing.assert_allclose(np.diff(frame_times), 1.0 / 30.0, atol=1e-6)
        assert not driver.call(SetBool, "/scara/gripper", SetBool.Request(data=True)).success
        start = np.array(driver.states[-1][1].position)
        driver.drive([0.3, 0.2, 0.0, 0.0], 0.5)
        assert np.abs(np.array(driver.states[-1][1].position) - start).max() > 0.05
        assert driver.call(Trigger, "/sim/reset", Trigger.Request()).success
        driver.spin(0.3)
        np.testing.assert_allclose(driver.states[-1][1].position, start, atol=1e-6)


def lockstep_run(ros_env, probe, scenario, frames):
    """Answer each frame with a command computed from its index; return joint states and image digests."""
    with start_driver(ros_env, probe, scenario, "time_mode:=lockstep") as process:
        driver = Driver(probe, process)
        answered = set()
        digests = []

        def answer():
            for image in driver.images:
                key = (image.header.stamp.sec, image.header.stamp.nanosec)
                if key in answered:
                    continue
                answered.add(key)
                digests.append(hashlib.sha256(bytes(image.data)).hexdigest())
                k = len(answered)
                msg = JointState(name=NAMES, velocity=[0.3 * math.sin(k / 5.0), 0.2, 0.01 * math.cos(k / 3.0), -0.4])
                msg.header.stamp = image.header.stamp
                driver.command_pub.publish(msg)
            return len(answered) >= frames

        assert wait_until(probe, answer, 120.0), process.lines[-5:]
        driver.spin(0.3)
        status, values = driver.last_diagnostic()
        states = {stamp_seconds(m.header.stamp): tuple(m.position) for _, m in driver.states}
        values["log"] = "\n".join(process.lines)
    return states, digests[:frames], values


def test_lockstep_runs_are_bit_identical(ros_env, probe, tmp_path):
    scenario = scenario_file(tmp_path, extra="camera: {width: 160, height: 120, fx: 155.5, fy: 155.5, cx: 80.0, "
                                             "cy: 60.0, fps: 30.0, noise_std: 3.0}\nseed: 5\n".replace(
                                                 "camera: {width: 160", "camera: {width: 160", 1))
    scenario.write_text(scenario.read_text().replace(SMALL_CAMERA, ""))
    first, first_images, first_values = lockstep_run(ros_env, probe, scenario, 40)
    second, second_images, _ = lockstep_run(ros_env, probe, scenario, 40)
    assert first_values["lockstep_timeouts"] == "0", first_values["log"]
    assert first_images == second_images
    common = sorted(set(first) & set(second))
    assert len(common) > 100
    assert all(first[t] == second[t] for t in common)
    assert max(abs(first[common[-1]][0] - first[common[0]][0]), abs(first[common[-1]][3] - first[common[0]][3])) > 0.05


def test_malformed_scenario_stops_start_up_with_a_clear_error(ros_env, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("path: {type: spiral}\n")
    with node_process("scara_driver_sim", "scara_driver_node", ros_env,
                      ["-p", f"scenario_file:={bad}", "-p", "renderer:=tiny"]) as process:
        assert process.wait(60.0) == 2
    output = "\n".join(process.lines)
    assert str(bad) in output and "path.type" in output and "Traceback" not in output
