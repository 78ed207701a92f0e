# Stereo IBVS for the SCARA on a real ROS 2 Jazzy install (the official image, apt ROS packages).
# Build from the repository root:  docker build -f docker/Dockerfile -t stereo-ibvs .
# Not built on the development machine (it has no Docker engine): see docker/README.md.
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-c"]
RUN apt-get update && apt-get install -y --no-install-recommends \
        python3-pip python3-numpy python3-yaml python3-serial python3-matplotlib \
        ros-jazzy-rmw-fastrtps-cpp ros-jazzy-diagnostic-msgs ros-jazzy-stereo-msgs ros-jazzy-std-srvs \
        libegl1 libgl1 v4l-utils \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/stereo_ibvs
COPY docker/requirements-docker.txt docker/requirements-docker.txt
# What Ubuntu 24.04 does not package (filterpy, pybullet, PyWavelets, mcap); ROS itself comes from apt.
RUN pip3 install --break-system-packages --no-cache-dir -r docker/requirements-docker.txt

COPY ros2_ws/src ros2_ws/src
RUN source /opt/ros/jazzy/setup.bash && cd ros2_ws && colcon build --symlink-install \
        --event-handlers console_cohesion-

COPY docker/entrypoint.sh /entrypoint.sh
ENV RMW_IMPLEMENTATION=rmw_fastrtps_cpp \
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
    ROS_LOG_DIR=/tmp/ros_log
ENTRYPOINT ["/entrypoint.sh"]
CMD ["ros2", "run", "ibvs_bringup", "ibvs_launch", "--profile", "hardware"]
