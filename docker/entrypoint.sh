#!/bin/bash
# ROS 2 Jazzy and the workspace, the product's Fast DDS profile, then the command (default: the launcher).
set -e
source /opt/ros/jazzy/setup.bash
source /opt/stereo_ibvs/ros2_ws/install/setup.bash
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$(python3 -c 'import ibvs_common.ros_env as e; print(e.fastdds_profile_path())')}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-0}"
exec "$@"
