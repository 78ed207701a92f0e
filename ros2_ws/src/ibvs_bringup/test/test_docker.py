"""docker/ stays consistent with the workspace (no Docker engine here, so this is all that can be checked)."""
import re
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[4]
DOCKER = ROOT / "docker"
SRC = ROOT / "ros2_ws" / "src"
ROS_BASE = {"rclpy", "std_msgs", "sensor_msgs", "geometry_msgs", "rcl_interfaces", "rosgraph_msgs",
            "ament_index_python", "builtin_interfaces"}


def console_scripts(package):
    text = (SRC / package / "setup.py").read_text()
    return set(re.findall(r"'(\w+) = [\w.]+:main'", text))


def ros2_run_commands(command):
    found = [(command[i + 2], command[i + 3]) for i in range(len(command) - 3) if command[i:i + 2] == ["ros2", "run"]]
    assert found, f"no 'ros2 run' in {command}"
    return found


def test_dockerfile_copies_existing_paths_and_runs_an_existing_executable():
    text = (DOCKER / "Dockerfile").read_text()
    assert re.search(r"^FROM ros:jazzy", text, re.M)
    for source in re.findall(r"^COPY (\S+) ", text, re.M):
        assert (ROOT / source).exists(), source
    command = yaml.safe_load(re.search(r"^CMD (.+)$", text, re.M).group(1))
    for package, executable in ros2_run_commands(command):
        assert executable in console_scripts(package), (package, executable)
    apt = set(re.findall(r"ros-jazzy-([\w-]+)", text))
    for xml in SRC.glob("*/package.xml"):
        for dependency in re.findall(r"<(?:depend|exec_depend)>(\w+)</", xml.read_text()):
            if dependency.endswith(("_msgs", "_srvs")) and dependency not in ROS_BASE:
                assert dependency.replace("_", "-") in apt, f"{xml.parent.name} needs ros-jazzy-{dependency}"


def test_compose_devices_profile_and_command_exist_in_the_workspace():
    compose = yaml.safe_load((DOCKER / "compose.yaml").read_text())
    service = compose["services"]["stereo_ibvs"]
    assert (DOCKER / service["build"]["context"] / service["build"]["dockerfile"]).is_file()
    for package, executable in ros2_run_commands(service["command"]):
        assert executable in console_scripts(package)
    profile = service["command"][service["command"].index("--profile") + 1]
    hardware = yaml.safe_load((SRC / "ibvs_bringup" / "config" / f"{profile}.yaml").read_text())
    names = {(n["package"], n["executable"]) for n in hardware["nodes"]}
    for package, executable in names:
        assert executable in console_scripts(package), (package, executable)
    driver = next(n for n in hardware["nodes"] if n["package"] == "scara_driver_sim")
    assert "backend:=serial" in driver["arguments"]
    devices = {d.split(":")[0] for d in service["devices"]}
    camera_config = yaml.safe_load((SRC / "stereo_camera" / "config" / "stereo_camera.yaml").read_text())
    parameters = camera_config["stereo_camera"]["ros__parameters"]
    driver_config = yaml.safe_load((SRC / "scara_driver_sim" / "config" / "scara_driver.yaml").read_text())
    assert {parameters["usb_left_device"], parameters["usb_right_device"],
            driver_config["scara_driver"]["ros__parameters"]["port"]} <= devices


def test_docker_python_pins_match_the_workspace_pins():
    pins = dict(line.split("==") for line in (ROOT / "requirements.txt").read_text().splitlines()
                if "==" in line and not line.startswith("#"))
    for line in (DOCKER / "requirements-docker.txt").read_text().splitlines():
        if "==" in line and not line.startswith("#"):
            name, version = line.split("==")
            assert name in pins, name
            assert version == pins[name] or name == "opencv-python-headless", (name, version, pins[name])
    entrypoint = (DOCKER / "entrypoint.sh").read_text()
    assert "ibvs_common.ros_env" in entrypoint and "fastdds_profile_path" in entrypoint
    from ibvs_common import ros_env
    assert ros_env.fastdds_profile_path().is_file()
