"""What every node and tool of the product shares: the ROS environment, the node runner, helpers."""
