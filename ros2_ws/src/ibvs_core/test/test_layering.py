"""The core modules import no rclpy and no message package, directly or through another module of the product.

Nodes, tools, experiment runners and the ROS helper package (ibvs_common) may; the cores may not.
"""
import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2]
ROS = ("rclpy", "rcl_interfaces", "builtin_interfaces", "rosgraph_msgs", "ament_index_python", "ibvs_common")
CORES = [
    "ibvs_core/ibvs_core/errors.py", "ibvs_core/ibvs_core/validation.py", "ibvs_core/ibvs_core/files.py",
    "ibvs_core/ibvs_core/features.py", "ibvs_core/ibvs_core/image_encoding.py",
    *[f"scara_description/scara_description/{name}.py" for name in
      ("kinematics", "camera", "stereo_rig", "triangulation", "transforms", "urdf")],
    *[f"ibvs_controller/ibvs_controller/{name}.py" for name in
      ("interaction", "total_jacobian", "control_law", "kinematic_loop", "servo", "setpoint", "task")],
    "feature_tracker/feature_tracker/targets.py", "feature_tracker/feature_tracker/matching.py",
    "feature_tracker/feature_tracker/preprocessing.py",
    "target_predictor/target_predictor/estimators.py", "target_predictor/target_predictor/table_tracker.py",
    *[f"scara_driver_sim/scara_driver_sim/{name}.py" for name in
      ("safety", "protocol", "scenario", "world", "rendering", "firmware_emulator")],
    *[f"stereo_camera/stereo_camera/{name}.py" for name in
      ("sources", "rectification", "stereo_calibration", "calibration_io")],
]
FIRST_PARTY = {path.parent.name for path in SRC.glob("*/package.xml")}


def imported_modules(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def module_path(module: str) -> Path | None:
    package = module.split(".")[0]
    path = SRC / package / Path(*module.split(".")).with_suffix(".py")
    return path if package in FIRST_PARTY and path.is_file() else None


def ros_imports(path: Path, seen: set[Path]) -> list[str]:
    """ROS modules reached from ``path`` through the product's own modules, as import chains."""
    found = []
    for module in sorted(imported_modules(path)):
        top = module.split(".")[0]
        if top in ROS or top.endswith(("_msgs", "_srvs")):
            found.append(f"{path.relative_to(SRC)} imports {module}")
            continue
        target = module_path(module)
        if target is not None and target not in seen:
            seen.add(target)
            found += ros_imports(target, seen)
    return found


@pytest.mark.parametrize("core", CORES)
def test_a_core_module_reaches_no_ros_import(core):
    assert (SRC / core).is_file(), core
    assert ros_imports(SRC / core, set()) == []


def test_the_check_finds_a_ros_import_through_another_module():
    assert ros_imports(SRC / "ibvs_controller/ibvs_controller/node.py", set())


@pytest.mark.parametrize("package", sorted(FIRST_PARTY))
def test_a_package_declares_the_first_party_packages_it_imports(package):
    """colcon orders the build, and rosdep the install, by package.xml: an import of another of the product's
    packages that only works through a third one's dependency breaks when that one drops it."""
    import xml.etree.ElementTree as ElementTree

    manifest = ElementTree.parse(SRC / package / "package.xml").getroot()
    declared = {element.text for tag in ("depend", "exec_depend", "build_depend") for element in manifest.iter(tag)}
    imported = {module.split(".")[0] for path in (SRC / package / package).rglob("*.py")
                for module in imported_modules(path)}
    missing = sorted((imported & FIRST_PARTY) - declared - {package})
    assert not missing, f"{package}/package.xml does not declare {missing}"
