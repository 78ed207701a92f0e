"""Recording and inspection against a live simulated pipeline (the launcher's sim_static profile)."""
import subprocess
import sys

from ibvs_common.processes import ManagedProcess, find_executable
from ibvs_testing import wait_for_nodes, wait_until

NODES = ["/ibvs_controller", "/scara_driver", "/stereo_camera", "/feature_tracker", "/target_predictor",
         "/ibvs_recorder"]


def tool(env, executable, *args, timeout=60.0):
    result = subprocess.run([find_executable("ibvs_bringup", executable), *args], env=env, capture_output=True,
                            text=True, timeout=timeout)
    return result.returncode, result.stdout + result.stderr


def test_inspector_and_recorder_on_a_live_pipeline(ros_env, probe, tmp_path):
    recording = tmp_path / "trial.mcap"
    launcher = ManagedProcess("ibvs_launch", [
        sys.executable, "-m", "ibvs_bringup.launcher", "--profile", "sim_static", "--domain-id",
        ros_env["ROS_DOMAIN_ID"], "--log-dir", str(tmp_path / "log"), "--record",
        "/features/stereo,/joint_states,/ibvs/status,/stereo/left/image_rect", "--record-file", str(recording)],
        ros_env)
    try:
        assert not wait_for_nodes(probe, NODES, 90.0), launcher.lines
        assert wait_until(probe, lambda: probe.count_publishers("/features/stereo") > 0, 30.0)

        code, out = tool(ros_env, "ibvs_inspect", "nodes")
        assert code == 0 and all(n in out.split() for n in NODES[:5]), out
        code, out = tool(ros_env, "ibvs_inspect", "topics")
        assert code == 0 and "/features/stereo [sensor_msgs/msg/PointCloud2]" in out, out
        code, out = tool(ros_env, "ibvs_inspect", "echo", "/features/stereo", "--timeout", "30")
        assert code == 0 and "u_l" in out and "valid" in out, out
        code, out = tool(ros_env, "ibvs_inspect", "echo", "/joint_states", "--timeout", "30")
        assert code == 0 and "shoulder_joint" in out and "position:" in out, out
        code, out = tool(ros_env, "ibvs_inspect", "hz", "/stereo/left/image_rect", "--window", "4")
        assert code == 0 and "Hz" in out, out
        code, out = tool(ros_env, "ibvs_inspect", "bw", "/stereo/left/image_rect", "--window", "4")
        assert code == 0 and "MB/s" in out and "mean size 921.7 kB" in out, out
        code, out = tool(ros_env, "ibvs_inspect", "set", "/target_predictor", "estimator", "rls")
        assert code == 0 and "ok" in out, out
        code, out = tool(ros_env, "ibvs_inspect", "set", "/target_predictor", "estimator", "particle")
        assert code == 1 and "refused" in out, out
        code, out = tool(ros_env, "ibvs_inspect", "call", "/ibvs/teach_setpoint")
        assert code == 0 and "set-point taught" in out, out
        code, out = tool(ros_env, "ibvs_inspect", "call", "/ibvs/enable", "maybe")
        assert code == 1 and "SetBool" in out, out
        code, out = tool(ros_env, "ibvs_inspect", "params", "target_predictor")
        assert code == 0 and "estimator: 'rls'" in out and "# none, kf, ekf or rls" in out, out
    finally:
        code = launcher.stop()
    assert code == 0, launcher.lines

    code, out = tool(ros_env, "ibvs_bag", "info", str(recording))
    assert code == 0, out
    for topic in ("/features/stereo", "/joint_states", "/ibvs/status", "/stereo/left/image_rect"):
        line = next(line for line in out.splitlines() if line.strip().startswith(topic))
        assert "ros2msg/cdr" in line and int(line.split(": ")[1].split()[0]) > 3, out
    code, out = tool(ros_env, "ibvs_bag", "echo", str(recording), "/stereo/left/image_rect")
    assert code == 0 and "640x480 rgb8  921600 bytes" in out, out
    code, out = tool(ros_env, "ibvs_bag", "extract", str(recording), "/joint_states", "--csv",
                     str(tmp_path / "joints.csv"))
    assert code == 0, out
    header = (tmp_path / "joints.csv").read_text().splitlines()[0]
    assert "position.0" in header and "header.stamp.sec" in header
    code, out = tool(ros_env, "ibvs_bag", "plot", str(recording), "--topic", "/joint_states", "--key", "position.1",
                     "--out", str(tmp_path / "elbow.png"))
    assert code == 0 and (tmp_path / "elbow.png").stat().st_size > 10_000, out
