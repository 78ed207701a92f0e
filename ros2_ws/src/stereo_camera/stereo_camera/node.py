"""rclpy entry point of the stereo_camera node (a placeholder until its issue implements it)."""
from __future__ import annotations

from typing import Sequence

from ibvs_common.node_runner import run_node
from ibvs_common.placeholder import PlaceholderNode


def main(args: Sequence[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM."""
    return run_node(lambda: PlaceholderNode("stereo_camera", "stereo capture, calibration and rectification"), args)
