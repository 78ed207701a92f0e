"""The lab procedure of docs/hardware.md on the simulated robot: start the pipeline, jog to the grasp pose,
teach the set-point, jog away, enable: the servo brings the robot back to the taught view."""
import subprocess
import sys

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from ibvs_common.paths import package_share
from ibvs_common.processes import ManagedProcess
from ibvs_experiments.sim_setpoint import scenario_setpoint
from ibvs_testing import wait_for_nodes, wait_until
from scara_description.kinematics import JOINT_NAMES

pytestmark = pytest.mark.e2e
NODES = ["/ibvs_controller", "/scara_driver", "/stereo_camera", "/feature_tracker", "/target_predictor"]


def jog(env, *steps):
    result = subprocess.run([sys.executable, "-m", "ibvs_tools.jog", "--speed", "0.5", "--use-sim-time", *steps], env=env,
                            capture_output=True, text=True, timeout=180)
    return result.returncode, result.stdout + result.stderr


def test_jog_to_the_grasp_pose_teach_jog_away_and_the_servo_returns(ros_env, probe, tmp_path):
    scenario = package_share("scara_driver_sim") / "config" / "scenarios" / "static_aruco.yaml"
    _, _, _, q_grasp_view = scenario_setpoint(scenario, 0.08)
    joints, status = [], []
    probe.create_subscription(JointState, "/joint_states", joints.append, 10)
    probe.create_subscription(String, "/ibvs/status", lambda m: status.append(m.data), 10)
    launcher = ManagedProcess("ibvs_launch", [sys.executable, "-m", "ibvs_bringup.launcher", "--profile", "sim_static",
                                              "--domain-id", ros_env["ROS_DOMAIN_ID"], "--log-dir", str(tmp_path)],
                              ros_env)
    try:
        assert not wait_for_nodes(probe, NODES, 90.0), launcher.lines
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
        assert wait_until(probe, lambda: "CONVERGED" in status, 60.0), (status[-5:], launcher.lines[-20:])
        assert np.abs(np.array(joints[-1].position) - q_grasp_view)[[0, 1, 3]].max() < 0.02, \
            "the servo returns to the taught view"
    finally:
        launcher.stop()
