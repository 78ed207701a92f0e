"""Every node starts on its own, like ``ros2 run`` would, and stops cleanly; the launcher runs them all."""
import subprocess
import sys
from pathlib import Path

import pytest

from ibvs_testing import fastdds_files, node_process, orphaned_fastdds_files, wait_for_nodes

WORKSPACE = Path(__file__).resolve().parents[3]
NODES = [("stereo_camera", "stereo_camera_node", "stereo_camera"),
         ("feature_tracker", "feature_tracker_node", "feature_tracker"),
         ("target_predictor", "target_predictor_node", "target_predictor"),
         ("ibvs_controller", "ibvs_controller_node", "ibvs_controller"),
         ("scara_driver_sim", "scara_driver_node", "scara_driver")]


@pytest.mark.parametrize("package, executable, node_name", NODES)
def test_console_script_starts_joins_the_graph_and_stops(ros_env, probe, package, executable, node_name):
    with node_process(package, executable, ros_env) as process:
        assert not wait_for_nodes(probe, [f"/{node_name}"], timeout=20.0), process.lines
        assert process.poll() is None
    assert process.poll() == 0, process.lines


@pytest.mark.parametrize("package, executable, node_name", NODES)
def test_colcon_installed_executable_takes_ros_args(ros_env, probe, package, executable, node_name):
    installed = WORKSPACE / "install" / package / "lib" / package / executable
    assert installed.is_file(), f"{installed} missing: run colcon build (scripts/setup.sh)"
    renamed = f"{node_name}_renamed"
    process = subprocess.Popen([str(installed), "--ros-args", "-r", f"__node:={renamed}"], env=ros_env,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert not wait_for_nodes(probe, [f"/{renamed}"], timeout=20.0)
    finally:
        process.send_signal(2)
        output, _ = process.communicate(timeout=20.0)
    assert process.returncode == 0, output


def test_installed_stereo_calibrate_calibrates_the_sample_pairs(ros_env, tmp_path):
    installed = WORKSPACE / "install" / "stereo_camera" / "lib" / "stereo_camera" / "stereo_calibrate"
    samples = WORKSPACE / "src" / "stereo_camera" / "test" / "data" / "opencv_stereo_pairs"
    result = subprocess.run([str(installed), "--images", str(samples), "--out", str(tmp_path)], env=ros_env,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert {p.name for p in tmp_path.iterdir()} == {"left.yaml", "right.yaml", "extrinsics.yaml",
                                                     "calibration_report.yaml"}
    missing = subprocess.run([str(installed), "--images", str(tmp_path / "none"), "--out", str(tmp_path / "x")],
                             env=ros_env, capture_output=True, text=True, timeout=60)
    assert missing.returncode == 1 and "not a folder" in missing.stderr


def test_launcher_starts_every_node_and_stops_cleanly(ros_env, tmp_path):
    before = fastdds_files()
    result = subprocess.run([sys.executable, "-m", "ibvs_bringup.launcher", "--profile", "sim_static",
                             "--duration", "1", "--log-dir", str(tmp_path)], env=ros_env,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "all 5 nodes are up" in result.stdout
    # (files another test process creates meanwhile are mapped by it, or younger than a second)
    assert not orphaned_fastdds_files(before, min_age_s=1.0), "a process left Fast DDS shared-memory files behind"


def test_launcher_fails_when_a_node_cannot_start(ros_env, tmp_path):
    profile = tmp_path / "broken.yaml"
    profile.write_text("description: broken\nnodes:\n"
                       "  - {name: ibvs_controller, package: ibvs_controller, executable: ibvs_controller_node}\n"
                       "  - {name: ghost, package: ibvs_controller, executable: ibvs_controller_node,"
                       " parameters: ['ibvs_controller:config/missing.yaml']}\n")
    result = subprocess.run([sys.executable, "-m", "ibvs_bringup.launcher", "--profile", str(profile),
                             "--duration", "1", "--wait-timeout", "5"], env=ros_env,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode != 0
    assert "missing.yaml" in result.stdout + result.stderr
