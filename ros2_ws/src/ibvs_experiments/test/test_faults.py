"""Faults in the running pipeline: the short fault suite, and a controller killed mid-motion and restarted."""
import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest
import yaml
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool

from ibvs_common.graph import call_service
from ibvs_common.paths import package_share
from ibvs_controller.setpoint import save_setpoint
from ibvs_experiments.sim_setpoint import scenario_setpoint
from ibvs_testing import fastdds_files, node_process, remove_orphaned_fastdds_files, wait_for_nodes, wait_until
from scara_description.kinematics import ScaraKinematics
from scara_driver_sim.safety import SafetyGate
from scara_driver_sim.scenario import SMALL_CAMERA


def test_short_fault_suite_recovers_from_drops_delay_and_a_target_that_leaves_the_view(ros_env, tmp_path):
    arguments = ["--short", "--duration", "7", "--fault-start", "2", "--fault-duration", "1.5", "--out", str(tmp_path)]
    result = subprocess.run([sys.executable, "-m", "ibvs_experiments.fault_suite", *arguments], env=ros_env,
                            capture_output=True, text=True, timeout=900)
    rows = {row["case"]: row for row in json.loads((tmp_path / "fault_suite.json").read_text())}
    assert result.returncode == 0, result.stdout[-3000:]
    assert all(row["ok"] and row["joint_limit_violations"] == 0 for row in rows.values()), rows
    assert rows["target_leaves_view"]["went_lost"], "a target out of view is reported LOST"
    assert (tmp_path / "fault_suite.md").read_text().count("| yes |") == 3


# Sim seconds from a command's last arrival to rest: the watchdog, then braking from the velocity limits at the
# acceleration limits (0.25 s); 30 joint states (0.3 s) once caught a joint still braking at 0.47 rad/s.
ARM = ScaraKinematics()
STOP_S = SafetyGate.watchdog_timeout + float(np.max(ARM.velocity_limits / ARM.acceleration_limits))
STOP_WAIT_S = 4.0 * STOP_S  # wall seconds: realtime runs at 0.5-1.0 of real time here


def stops(probe, speed):
    """The robot comes to rest (every joint under 0.01 rad/s or m/s) within ``STOP_WAIT_S``; a watchdog that
    never trips holds the last command, so the robot keeps moving."""
    return wait_until(probe, lambda: speed() < 0.01, STOP_WAIT_S)


def enable(probe, value):
    response = call_service(probe, probe.create_client(SetBool, "/ibvs/enable"), SetBool.Request(data=value), 40.0)
    assert response is not None
    return response.success


def small_static_setup(tmp_path):
    """The static scenario at 320x240, its set-point and the controller's parameter arguments."""
    shipped = package_share("scara_driver_sim") / "config" / "scenarios" / "static_aruco.yaml"
    data = yaml.safe_load(shipped.read_text())
    data["camera"] = {**data["camera"], **SMALL_CAMERA}
    scenario = tmp_path / "static_small.yaml"
    scenario.write_text(yaml.safe_dump(data))
    setpoint, _, parameters, _ = scenario_setpoint(scenario, 0.12)
    save_setpoint(setpoint, tmp_path / "setpoint.yaml")
    params = tmp_path / "controller.yaml"
    params.write_text(yaml.safe_dump({"ibvs_controller": {"ros__parameters": {
        "setpoint_file": str(tmp_path / "setpoint.yaml"), "target_model": "aruco", **parameters}}}))
    return scenario, ["--params-file", str(params)]


def observe(probe):
    joints, status = [], []
    probe.create_subscription(JointState, "/joint_states", joints.append, 50)
    probe.create_subscription(String, "/ibvs/status", lambda m: status.append(m.data), 50)
    return joints, status


@pytest.fixture
def killed_node_cleanup(ros_env):
    """Removes what a SIGKILLed node leaves in /dev/shm, after the probe (torn down first) has let go of it."""
    before = fastdds_files()
    yield
    remove_orphaned_fastdds_files(before)


def test_a_killed_controller_stops_the_robot_and_a_restarted_one_waits_to_be_enabled(killed_node_cleanup, ros_env,
                                                                                      probe, tmp_path):
    """Realtime, 320x240: the frames (and so the commands) must come faster than the 0.1 s watchdog."""
    scenario, controller_args = small_static_setup(tmp_path)
    joints, status = observe(probe)
    speed = lambda: float(np.abs(joints[-1].velocity).max()) if joints else 0.0
    with node_process("scara_driver_sim", "scara_driver_node", ros_env, ["-p", f"scenario_file:={scenario}"]), \
            node_process("stereo_camera", "stereo_camera_node", ros_env), \
            node_process("feature_tracker", "feature_tracker_node", ros_env):
        with node_process("ibvs_controller", "ibvs_controller_node", ros_env, controller_args) as controller:
            assert not wait_for_nodes(probe, ["/scara_driver", "/stereo_camera", "/feature_tracker",
                                              "/ibvs_controller"], 60.0)
            assert wait_until(probe, lambda: bool(status), 60.0), controller.lines
            assert enable(probe, True)
            assert wait_until(probe, lambda: speed() > 0.05, 30.0), "the servo moves the robot"
            os.killpg(controller.pid, signal.SIGKILL)
            assert stops(probe, speed), "the driver's watchdog stopped the robot after the controller died"
        with node_process("ibvs_controller", "ibvs_controller_node", ros_env, controller_args) as restarted:
            count = len(status)
            assert wait_until(probe, lambda: len(status) > count + 5, 60.0), restarted.lines
            assert set(status[count:]) == {"IDLE"}, "a restarted controller does not resume by itself"
            assert speed() < 0.01
            assert enable(probe, True)
            assert wait_until(probe, lambda: speed() > 0.05, 30.0), "it resumes when enabled again"


@pytest.mark.parametrize("victim", ["feature_tracker", "target_predictor"])
def test_a_killed_vision_node_stops_the_robot_and_servoing_resumes_when_it_is_back(killed_node_cleanup, ros_env,
                                                                                  probe, tmp_path, victim):
    """Without features (tracker) or predictions (predictor, with the feed-forward on) the controller sends
    nothing and the watchdog stops the robot; the servo stays enabled, so motion resumes on restart."""
    scenario, controller_args = small_static_setup(tmp_path)
    joints, status = observe(probe)
    speed = lambda: float(np.abs(joints[-1].velocity).max()) if joints else 0.0
    victim_args = {"feature_tracker": [], "target_predictor": ["-p", "estimator:=kf"]}[victim]
    with node_process("scara_driver_sim", "scara_driver_node", ros_env, ["-p", f"scenario_file:={scenario}"]), \
            node_process("stereo_camera", "stereo_camera_node", ros_env), \
            node_process("ibvs_controller", "ibvs_controller_node", ros_env,
                         controller_args + ["-p", f"feedforward:={str(victim == 'target_predictor').lower()}"]), \
            node_process(*(("target_predictor", "target_predictor_node") if victim == "feature_tracker" else
                           ("feature_tracker", "feature_tracker_node")), ros_env):
        package, executable = victim, f"{victim}_node"
        with node_process(package, executable, ros_env, victim_args) as process:
            assert not wait_for_nodes(probe, ["/scara_driver", "/stereo_camera", "/feature_tracker",
                                              "/target_predictor", "/ibvs_controller"], 60.0)
            assert wait_until(probe, lambda: bool(status), 60.0)
            assert enable(probe, True)
            assert wait_until(probe, lambda: speed() > 0.05, 30.0), "the servo moves the robot"
            os.killpg(process.pid, signal.SIGKILL)
            assert stops(probe, speed), f"the watchdog stopped the robot after {victim} died"
        with node_process(package, executable, ros_env, victim_args):
            assert wait_until(probe, lambda: speed() > 0.05, 60.0), "servoing resumes with the node back"
