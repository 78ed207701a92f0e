"""Recording and inspection against one live simulated pipeline (the launcher's sim_static profile).

The pipeline runs once for the module; each test asks one thing of the tools. The bag tests come last: they
stop the pipeline (so the recording is finished) and read the file.
"""
import re
import subprocess
import sys

import pytest
import yaml

from ibvs_common.processes import ManagedProcess, find_executable
from ibvs_testing import ros_probe_node, wait_for_nodes, wait_until

pytestmark = pytest.mark.e2e
NODES = ["/ibvs_controller", "/scara_driver", "/stereo_camera", "/feature_tracker", "/target_predictor",
         "/ibvs_recorder"]
RECORDED = ["/features/stereo", "/joint_states", "/ibvs/status", "/stereo/left/image_rect", "/diagnostics"]


def tool(env, executable, *args, timeout=60.0):
    result = subprocess.run([find_executable("ibvs_tools", executable), *args], env=env, capture_output=True,
                            text=True, timeout=timeout)
    return result.returncode, result.stdout + result.stderr


def first_message(out):
    return yaml.safe_load(out.split("\n---")[0])


@pytest.fixture(scope="module")
def pipeline(ros_env, tmp_path_factory):
    folder = tmp_path_factory.mktemp("live")
    recording = folder / "trial.mcap"
    launcher = ManagedProcess("ibvs_launch", [
        sys.executable, "-m", "ibvs_bringup.launcher", "--profile", "sim_static", "--domain-id",
        ros_env["ROS_DOMAIN_ID"], "--log-dir", str(folder / "log"), "--record", ",".join(RECORDED),
        "--record-file", str(recording)], ros_env)
    try:
        with ros_probe_node("ibvs_test_pipeline_probe") as probe:
            assert not wait_for_nodes(probe, NODES, 90.0), launcher.lines
            assert wait_until(probe, lambda: probe.count_publishers("/features/stereo") > 0, 30.0)
        yield {"launcher": launcher, "recording": recording, "folder": folder}
    finally:
        launcher.stop()


@pytest.fixture(scope="module")
def recording(pipeline):
    """The finished recording: the pipeline is stopped first (cleanly)."""
    assert pipeline["launcher"].stop() == 0, pipeline["launcher"].lines
    return pipeline["recording"]


def test_nodes_and_topics_are_listed(ros_env, pipeline):
    code, out = tool(ros_env, "ibvs_inspect", "nodes")
    assert code == 0 and set(NODES) <= set(out.split()), out
    code, out = tool(ros_env, "ibvs_inspect", "topics")
    line = next(line for line in out.splitlines() if line.startswith("/features/stereo "))
    assert code == 0 and re.fullmatch(r"/features/stereo \[sensor_msgs/msg/PointCloud2\] publishers 1, "
                                      r"subscribers [2-9]", line), line


def test_echo_shows_the_feature_table(ros_env, pipeline):
    code, out = tool(ros_env, "ibvs_inspect", "echo", "/features/stereo", "--timeout", "30")
    lines = out.splitlines()
    assert code == 0 and lines[1].split() == ["id", "valid", "u_l", "v_l", "u_r", "v_r", "x", "y", "z"], out
    assert [int(row.split()[0]) for row in lines[2:6]] == [0, 1, 2, 3], out


def test_echo_of_joint_states_and_camera_info_is_yaml(ros_env, pipeline):
    code, out = tool(ros_env, "ibvs_inspect", "echo", "/joint_states", "--timeout", "30")
    joints = first_message(out)
    assert code == 0 and joints["name"] == ["shoulder_joint", "elbow_joint", "quill_joint", "wrist_joint"], out
    assert len(joints["position"]) == 4 and all(isinstance(v, float) for v in joints["position"])
    code, out = tool(ros_env, "ibvs_inspect", "echo", "/stereo/right/camera_info_rect", "--timeout", "30")
    assert code == 0 and "Traceback" not in out, out
    info = first_message(out)
    assert info["width"] == 640 and info["k"][0] > 100.0 and info["p"][3] < 0.0, out


def test_echo_of_diagnostics_shows_the_level_as_a_number(ros_env, pipeline):
    code, out = tool(ros_env, "ibvs_inspect", "echo", "/diagnostics", "--timeout", "30")
    status = first_message(out)["status"][0]
    assert code == 0 and status["level"] in (0, 1, 2, 3), out


def test_rate_and_bandwidth_of_the_images(ros_env, pipeline):
    code, out = tool(ros_env, "ibvs_inspect", "hz", "/stereo/left/image_rect", "--window", "4")
    found = re.search(r"average rate ([0-9.]+) Hz", out)
    # 30 fps paced by the wall clock: 3 Hz seen on a starved machine
    assert code == 0 and found and 1.0 < float(found.group(1)) < 40.0, out
    code, out = tool(ros_env, "ibvs_inspect", "bw", "/stereo/left/image_rect", "--window", "4")
    assert code == 0 and re.search(r"mean size 307\.\d kB", out), out  # mono8 640x480: 307200 bytes + header


def test_parameters_are_set_shown_and_refused_out_of_their_choices(ros_env, pipeline):
    code, out = tool(ros_env, "ibvs_inspect", "set", "/target_predictor", "estimator", "rls")
    assert code == 0 and out.strip().endswith("estimator := 'rls': ok"), out
    code, out = tool(ros_env, "ibvs_inspect", "set", "/target_predictor", "estimator", "particle")
    assert code == 1 and "refused" in out, out
    code, out = tool(ros_env, "ibvs_inspect", "params", "target_predictor")
    assert code == 0 and re.search(r"^estimator: 'rls'    # .*none, kf, ekf, rls, ca, imm or ou", out, re.M), out


def test_services_are_called_and_a_bad_argument_is_one_line(ros_env, pipeline):
    code, out = tool(ros_env, "ibvs_inspect", "call", "/ibvs/teach_setpoint")
    assert code == 0 and out.startswith("/ibvs/teach_setpoint: success: set-point taught"), out
    code, out = tool(ros_env, "ibvs_inspect", "call", "/ibvs/enable", "maybe")
    assert code == 1 and out.strip() == "ibvs_inspect: /ibvs/enable is a SetBool service: give true or false", out
    code, out = tool(ros_env, "ibvs_inspect", "echo", "/no_such_topic", "--timeout", "2")
    assert code == 1 and "no topic /no_such_topic" in out and "Traceback" not in out, out


def test_the_recording_lists_every_topic_with_its_schema(ros_env, recording):
    code, out = tool(ros_env, "ibvs_bag", "info", str(recording))
    assert code == 0, out
    for topic in RECORDED:
        line = next(line for line in out.splitlines() if line.strip().startswith(topic + " "))
        assert "ros2msg/cdr" in line and int(line.split(": ")[1].split()[0]) > 3, out


def test_bag_echo_summarises_images_and_shows_byte_fields_as_numbers(ros_env, recording):
    code, out = tool(ros_env, "ibvs_bag", "echo", str(recording), "/stereo/left/image_rect")
    assert code == 0 and "640x480 mono8  307200 bytes" in out, out
    code, out = tool(ros_env, "ibvs_bag", "echo", str(recording), "/diagnostics")
    assert code == 0 and "bytes>" not in out, out
    status = yaml.safe_load(out.split("\n", 1)[1].split("\n---")[0])["status"][0]
    assert status["level"] in (0, 1, 2, 3), out


def test_bag_extract_and_plot(ros_env, recording, tmp_path):
    code, out = tool(ros_env, "ibvs_bag", "extract", str(recording), "/joint_states", "--csv",
                     str(tmp_path / "joints.csv"))
    assert code == 0, out
    header = (tmp_path / "joints.csv").read_text().splitlines()[0].split(",")
    assert {"position.0", "position.3", "header.stamp.sec", "log_time_s"} <= set(header)
    code, out = tool(ros_env, "ibvs_bag", "plot", str(recording), "--topic", "/joint_states", "--key", "position.1",
                     "--out", str(tmp_path / "elbow.png"))
    assert code == 0 and (tmp_path / "elbow.png").stat().st_size > 10_000, out
