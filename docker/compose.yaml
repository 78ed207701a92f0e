# The hardware pipeline: two USB cameras and the robot controller's serial port passed through.
# Start from the repository root:  docker compose -f docker/compose.yaml up
services:
  stereo_ibvs:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: stereo-ibvs
    network_mode: host          # DDS on the host's loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)
    ipc: host                   # Fast DDS shared memory with other ROS processes on the host
    cap_add: [SYS_NICE]         # lets ibvs_launch --realtime-priority P run the nodes under SCHED_FIFO
    ulimits:
      rtprio: 99
    environment:
      ROS_DOMAIN_ID: "${ROS_DOMAIN_ID:-0}"
      ROS_AUTOMATIC_DISCOVERY_RANGE: LOCALHOST
    devices:
      - /dev/video0:/dev/video0     # left camera (stereo_camera usb_left_device)
      - /dev/video2:/dev/video2     # right camera (usb_right_device)
      - /dev/ttyUSB0:/dev/ttyUSB0   # robot controller (scara_driver port)
      - /dev/cpu_dma_latency:/dev/cpu_dma_latency   # lets ibvs_launch --cpu-latency-us 0 keep idle cores polling
    volumes:
      - ../calib:/opt/stereo_ibvs/calib:ro          # stereo_calibrate output (left/right/extrinsics.yaml)
      - ../setpoints:/opt/stereo_ibvs/setpoints     # taught set-points
      - ../results:/opt/stereo_ibvs/results         # recordings and reports
    working_dir: /opt/stereo_ibvs
    command: ["ros2", "run", "ibvs_bringup", "ibvs_launch", "--profile", "hardware", "--record", "default",
              "--record-file", "results/hardware_run.mcap"]
