"""ibvs_jog on the simulated robot: the lab procedure of docs/hardware.md (start the pipeline, jog to the grasp
pose, teach the set-point, jog away, enable: the servo brings the robot back to the taught view), and the
interactive terminal: a held key moves, a released key stops, a lost terminal stops and ends the tool."""
import os
import pty
import select
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from ibvs_common.paths import package_share
from ibvs_common.processes import ManagedProcess
from ibvs_experiments.sim_setpoint import scenario_setpoint
from ibvs_testing import wait_for_nodes, wait_until
from scara_description.kinematics import JOINT_NAMES
from scara_driver_sim.scenario import SMALL_CAMERA

pytestmark = pytest.mark.e2e
NODES = ["/ibvs_controller", "/scara_driver", "/stereo_camera", "/feature_tracker", "/target_predictor"]


def jog(env, *steps):
    result = subprocess.run([sys.executable, "-m", "ibvs_tools.jog", "--speed", "0.5", "--use-sim-time", *steps], env=env,
                            capture_output=True, text=True, timeout=180)
    return result.returncode, result.stdout + result.stderr


@pytest.fixture(scope="module")
def pipeline(ros_env, tmp_path_factory):
    """The sim_static profile with 320x240 images (TinyRenderer): the simulator keeps up with the wall clock."""
    folder = tmp_path_factory.mktemp("jog")
    shipped = package_share("scara_driver_sim") / "config" / "scenarios" / "static_aruco.yaml"
    scenario = yaml.safe_load(shipped.read_text())
    scenario["camera"] = {**scenario.get("camera", {}), **SMALL_CAMERA}
    (folder / "static_small.yaml").write_text(yaml.safe_dump(scenario))
    profile = yaml.safe_load((package_share("ibvs_bringup") / "config" / "sim_static.yaml").read_text())
    for node in profile["nodes"]:
        if node["name"] == "scara_driver":
            node["arguments"] = ["-p", f"scenario_file:={folder / 'static_small.yaml'}", "-p", "renderer:=tiny"]
    (folder / "profile.yaml").write_text(yaml.safe_dump(profile))
    launcher = ManagedProcess("ibvs_launch", [sys.executable, "-m", "ibvs_bringup.launcher", "--profile",
                                              str(folder / "profile.yaml"), "--domain-id", ros_env["ROS_DOMAIN_ID"],
                                              "--log-dir", str(folder / "log")], ros_env)
    try:
        yield launcher
    finally:
        launcher.stop()


def observe(probe):
    joints, status = [], []
    probe.create_subscription(JointState, "/joint_states", joints.append, 10)
    probe.create_subscription(String, "/ibvs/status", lambda m: status.append(m.data), 10)
    return joints, status


def test_jog_to_the_grasp_pose_teach_jog_away_and_the_servo_returns(ros_env, probe, pipeline):
    scenario = package_share("scara_driver_sim") / "config" / "scenarios" / "static_aruco.yaml"
    _, _, _, q_grasp_view = scenario_setpoint(scenario, 0.08)
    joints, status = observe(probe)
    assert not wait_for_nodes(probe, NODES, 90.0), pipeline.lines
    assert wait_until(probe, lambda: len(joints) > 5, 30.0)
    start = np.array(joints[-1].position)
    steps = [f"--move=joint:{name}:{delta:+.5f}" for name, delta in zip(JOINT_NAMES, q_grasp_view - start)
             if abs(delta) > 1e-4]
    code, out = jog(ros_env, *steps, "--teach")
    assert code == 0 and "teach: ok: set-point taught" in out, out
    assert wait_until(probe, lambda: np.abs(np.array(joints[-1].position) - q_grasp_view).max() < 2e-3, 5.0), \
        (joints[-1].position, q_grasp_view)
    code, out = jog(ros_env, "--move=tool:x:0.02", "--move=tool:y:-0.015", "--move=tool:yaw:0.15")
    assert code == 0, out
    assert wait_until(probe, lambda: np.abs(np.array(joints[-1].position) - q_grasp_view).max() > 0.05, 5.0), \
        (joints[-1].position, q_grasp_view)
    code, out = jog(ros_env, "--enable")
    assert code == 0 and "enable: ok" in out, out
    assert wait_until(probe, lambda: "CONVERGED" in status, 60.0), (status[-5:], pipeline.lines[-20:])
    assert np.abs(np.array(joints[-1].position) - q_grasp_view)[[0, 1, 3]].max() < 0.02, \
        "the servo returns to the taught view"
    code, out = jog(ros_env, "--disable")
    assert code == 0 and "disable: ok" in out, out


def read_screen(master, seconds, until=()):
    """What the tool wrote to its terminal within ``seconds``, or as soon as it shows every text of ``until``."""
    text, deadline = b"", time.monotonic() + seconds
    while time.monotonic() < deadline and not (until and all(t.encode() in text for t in until)):
        if select.select([master], [], [], 0.05)[0]:
            try:
                text += os.read(master, 4096)
            except OSError:
                break
    return text.decode(errors="replace")


def hold_key(master, key, seconds, repeat_s=0.04):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        os.write(master, key.encode())
        time.sleep(repeat_s)


def test_keys_move_while_held_stop_on_release_and_a_lost_terminal_stops_the_tool(ros_env, probe, pipeline, tmp_path):
    joints, _ = observe(probe)
    assert not wait_for_nodes(probe, NODES, 90.0), pipeline.lines
    master, slave = pty.openpty()
    errors = open(tmp_path / "jog.err", "w")
    tool = subprocess.Popen([sys.executable, "-m", "ibvs_tools.jog", "--use-sim-time", "--speed", "0.3"], env=ros_env,
                            stdin=slave, stdout=slave, stderr=errors, start_new_session=True)
    os.close(slave)
    try:
        expected = ("joint jog at 30%", "shoulder", "[-2.30, +2.30] rad")
        screen = read_screen(master, 30.0, until=expected)
        assert all(text in screen for text in expected), screen

        def position():
            wait_until(probe, lambda: False, 0.3)
            return np.array(joints[-1].position)

        before = position()
        hold_key(master, "u", 1.5)
        held = position()
        assert held[0] - before[0] > 0.1 and np.abs(held[1:] - before[1:]).max() < 1e-3, (before, held)
        time.sleep(0.5)
        settled = position()
        wait_until(probe, lambda: False, 0.5)
        assert np.abs(position() - settled).max() < 1e-3, "released: the robot stands still"
        os.write(master, b"c")
        hold_key(master, "r", 2.0)
        lifted = position()
        assert lifted[2] < settled[2] - 0.002, "tool mode: r lifts the flange (the quill goes up)"
        hold_key(master, "w", 0.3)
    finally:
        os.close(master)
    code = tool.wait(15.0)
    errors.close()
    assert code == 0, "the tool ends when its terminal is lost:\n" + (tmp_path / "jog.err").read_text()
    stopped = position()
    wait_until(probe, lambda: False, 0.5)
    assert np.abs(position() - stopped).max() < 1e-3
