"""rclpy entry point of the feature_tracker node (a placeholder until its issue implements it)."""
from __future__ import annotations

from typing import Sequence

from ibvs_common.node_runner import run_node
from ibvs_common.placeholder import PlaceholderNode


def main(args: Sequence[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM."""
    return run_node(lambda: PlaceholderNode("feature_tracker", "feature detection, epipolar matching and triangulation"), args)
