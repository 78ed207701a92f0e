"""The launcher: a node that exits during start-up ends the launch at once, namespaced cells do not mix, and
a composed profile runs the pipeline in one process."""
import dataclasses
import json
import os
import subprocess
import sys
import time

import pytest

from ibvs_bringup.composed import CompositionError, node_makers, parse_nodes
from ibvs_bringup.launcher import Pipeline, load_profile, with_recorder
from ibvs_common.processes import ManagedProcess
from ibvs_testing import wait_for_nodes, wait_until

NODES = ("ibvs_controller", "scara_driver", "stereo_camera", "feature_tracker", "target_predictor")


def test_the_hardware_profile_without_calibration_stops_at_once_with_the_nodes_error(ros_env, tmp_path):
    started = time.monotonic()
    result = subprocess.run([sys.executable, "-m", "ibvs_bringup.launcher", "--profile", "hardware",
                             "--wait-timeout", "30", "--log-dir", str(tmp_path / "log")], env=ros_env, cwd=tmp_path,
                            capture_output=True, text=True, timeout=60)
    elapsed = time.monotonic() - started
    output = result.stdout + result.stderr
    assert result.returncode == 1, output
    assert "calib/left.yaml" in output and "exited during start-up" in output, output
    assert "not in the graph after" not in output
    assert elapsed < 25.0, f"the launch waited {elapsed:.1f} s for a node that had already exited"


def test_a_missing_profile_is_one_line_and_exit_code_2(ros_env, tmp_path):
    result = subprocess.run([sys.executable, "-m", "ibvs_bringup.launcher", "--profile", str(tmp_path / "none.yaml")],
                            env=ros_env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip().startswith("ibvs_launch: profile") and "not found" in result.stderr


def test_a_composed_profile_is_one_process_of_the_components_in_stop_order_and_the_tools_alone(tmp_path):
    profile = with_recorder(dataclasses.replace(load_profile("sim_moving"), composed=True), ["/joint_states"],
                            tmp_path / "r.mcap")
    commands = Pipeline(profile, {}, namespace="cell1").commands()
    assert [spec.name for spec, _ in commands] == ["composed", "ibvs_recorder"]
    composed_spec, command = commands[0]
    assert composed_spec.stop_rank == 0 and command[0].endswith("ibvs_composed")
    nodes = parse_nodes(command[1])
    assert [executable for executable, _ in nodes] == ["ibvs_controller_node", "scara_driver_node",
                                                       "stereo_camera_node", "feature_tracker_node",
                                                       "target_predictor_node"]
    controller_arguments = nodes[0][1]
    assert controller_arguments[:3] == ["--ros-args", "-r", "__node:=ibvs_controller"]
    assert "__ns:=/cell1" in controller_arguments and "feedforward:=true" in controller_arguments
    driver_alone = dataclasses.replace(profile, nodes=tuple(
        dataclasses.replace(spec, compose=spec.name != "scara_driver") for spec in profile.nodes))
    commands = Pipeline(driver_alone, {}).commands()
    assert [spec.name for spec, _ in commands] == ["composed", "scara_driver", "ibvs_recorder"]
    assert "scara_driver_node" not in [executable for executable, _ in parse_nodes(commands[0][1][1])]
    profile_file = tmp_path / "driver_alone.yaml"
    profile_file.write_text("description: d\nuse_sim_time: true\ncomposed: true\nnodes:\n"
                            "  - {name: scara_driver, package: scara_driver_sim, executable: scara_driver_node,"
                            " compose: false}\n")
    assert not load_profile(str(profile_file)).nodes[0].compose
    separate = Pipeline(load_profile("sim_moving"), {}).commands()
    assert [spec.name for spec, _ in separate] == [spec.name for spec in load_profile("sim_moving").nodes]
    with pytest.raises(CompositionError):
        node_makers([("ibvs_record", [])])
    with pytest.raises(CompositionError):
        parse_nodes(json.dumps({"not": "a list"}))


def launch(ros_env, tmp_path, namespace, *extra):
    return ManagedProcess(namespace, [sys.executable, "-m", "ibvs_bringup.launcher", "--profile", "sim_static",
                                      "--namespace", namespace, "--log-dir", str(tmp_path / namespace), *extra],
                          ros_env)


@pytest.mark.e2e
def test_two_namespaced_cells_share_a_domain_without_crosstalk(ros_env, probe, tmp_path):
    from sensor_msgs.msg import PointCloud2

    cells = [launch(ros_env, tmp_path, "cell1"), launch(ros_env, tmp_path, "cell2", "--composed")]
    features = {"cell1": [], "cell2": []}
    for name, received in features.items():
        probe.create_subscription(PointCloud2, f"/{name}/features/stereo", received.append, 10)
    try:
        wanted = [f"/{cell}/{node}" for cell in features for node in NODES]
        assert not wait_for_nodes(probe, wanted, 120.0), [c.lines[-20:] for c in cells]
        assert wait_until(probe, lambda: all(len(r) >= 3 for r in features.values()), 120.0), \
            [c.lines[-20:] for c in cells]
        topics = dict(probe.get_topic_names_and_types())
        for cell in features:
            for topic in ("joint_states", "clock", "features/stereo", "scara/joint_velocity_cmd",
                          "stereo/left/image_rect"):
                assert probe.count_publishers(f"/{cell}/{topic}") == 1, (cell, topic)
            assert probe.count_subscribers(f"/{cell}/clock") >= len(NODES) - 1, "every sim-time node follows its cell"
        for topic in ("/joint_states", "/clock", "/features/stereo", "/scara/joint_velocity_cmd"):
            assert probe.count_publishers(topic) == 0 and probe.count_subscribers(topic) == 0, topic
        assert "/diagnostics" in topics, "diagnostics stay global"
        assert any("one process per node" in line for line in cells[0].lines)
        assert any("namespace /cell2, composed" in line for line in cells[1].lines)
        prefixes = [{line.split("]")[0] + "]" for line in cell.lines if line.startswith("[")} for cell in cells]
        assert "[composed]" not in prefixes[0] and "[scara_driver]" in prefixes[0]
        assert "[composed]" in prefixes[1] and not prefixes[1] & {f"[{n}]" for n in NODES}, prefixes[1]
    finally:
        for cell in cells:
            cell.stop()
    assert all(cell.poll() == 0 for cell in cells), [c.lines[-20:] for c in cells]


def test_profile_nodes_carry_their_cores_and_priority_into_the_composed_process(tmp_path):
    from ibvs_common.scheduling import Scheduling

    profile_file = tmp_path / "pinned.yaml"
    profile_file.write_text(
        "description: pinned\nuse_sim_time: true\ncomposed: true\nnodes:\n"
        "  - {name: ibvs_controller, package: ibvs_controller, executable: ibvs_controller_node, stop_rank: 0,\n"
        "     cpus: [1], realtime_priority: 20}\n"
        "  - {name: feature_tracker, package: feature_tracker, executable: feature_tracker_node, cpus: [0],\n"
        "     realtime_priority: 10}\n")
    profile = load_profile(str(profile_file))
    assert profile.composed and profile.nodes[0].scheduling == Scheduling((1,), 20)
    (composed, _), = Pipeline(profile, {}).commands()
    assert composed.scheduling == Scheduling((0, 1), 20)


def test_a_cpu_latency_request_of_the_profile_or_the_command_line_is_held_while_the_pipeline_runs(tmp_path):
    import argparse

    from ibvs_bringup.launcher import Profile, add_scheduling_arguments, with_scheduling_arguments
    from ibvs_common.scheduling import PM_QOS_CPU_LATENCY, cpu_latency_in_force

    profile_file = tmp_path / "low_latency.yaml"
    profile_file.write_text("description: low latency\nuse_sim_time: true\ncpu_latency_us: 0\nnodes: []\n")
    assert load_profile(str(profile_file)).cpu_latency_us == 0
    parser = argparse.ArgumentParser()
    add_scheduling_arguments(parser)
    plain = Profile("plain", "", True)
    assert with_scheduling_arguments(plain, parser.parse_args([])).cpu_latency_us is None
    assert with_scheduling_arguments(plain, parser.parse_args(["--cpu-latency-us", "5"])).cpu_latency_us == 5
    if not os.access(PM_QOS_CPU_LATENCY, os.W_OK):
        pytest.skip("no write access to /dev/cpu_dma_latency")
    before = cpu_latency_in_force()
    with Pipeline(load_profile(str(profile_file)), {}) as pipeline:
        assert pipeline.cpu_latency.held and cpu_latency_in_force() == 0
    assert cpu_latency_in_force() == before
