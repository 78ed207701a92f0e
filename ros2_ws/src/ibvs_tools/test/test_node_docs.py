"""The package READMEs' node sections are what the nodes declare (generated; stale text is found)."""
import shutil
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[2]
PACKAGES = ("stereo_camera", "feature_tracker", "target_predictor", "ibvs_controller", "scara_driver_sim", "ibvs_tools")


def node_docs(ros_env, *args):
    return subprocess.run([sys.executable, "-m", "ibvs_tools.node_docs", *args], env=ros_env, capture_output=True,
                          text=True, timeout=120)


def test_the_package_readmes_are_current(ros_env):
    result = node_docs(ros_env, "--check")
    assert result.returncode == 0, result.stdout + result.stderr


def test_a_stale_parameter_line_is_found_and_rewritten(ros_env, tmp_path):
    for package in PACKAGES:
        (tmp_path / package).mkdir()
        shutil.copy(SRC / package / "README.md", tmp_path / package / "README.md")
    readme = tmp_path / "ibvs_controller" / "README.md"
    readme.write_text(readme.read_text().replace("| `gain` | `0.8` |", "| `gain` | `0.5` |"))
    stale = node_docs(ros_env, "--check", "--src", str(tmp_path))
    assert stale.returncode == 1 and "ibvs_controller/README.md" in stale.stderr
    assert node_docs(ros_env, "--src", str(tmp_path)).returncode == 0
    assert "| `gain` | `0.8` |" in readme.read_text()
    assert readme.read_text().startswith("# ibvs_controller\n"), "the hand-written head is kept"
