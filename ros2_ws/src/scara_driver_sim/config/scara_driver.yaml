scara_driver:
  ros__parameters:
    backend: pybullet            # pybullet (simulator) | serial (robot controller, docs/serial_protocol.md)
    port: /dev/ttyUSB0           # serial: device of the robot controller (the emulator: its --link path)
    baud: 115200                 # serial
    control_rate: 100.0          # serial: command / joint state rate (Hz)
    heartbeat_period: 0.1        # serial: host heartbeat (s); the firmware stops the robot after 0.25 s of silence
    firmware_timeout: 0.3        # serial: s without firmware frames before the link is STALLED
    scenario_file: ""            # empty: config/scenarios/static_aruco.yaml of scara_driver_sim
    time_mode: realtime          # realtime (paced to the wall clock) | lockstep (waits for the pipeline)
    renderer: tiny               # tiny | egl
    physics_rate: 240.0          # Hz
    joint_state_rate: 100.0      # Hz
    watchdog_timeout: 0.1        # s without a valid command -> zero velocity
    max_command_age: 0.5         # s; older (or this far in the future) stamped commands are rejected
    lockstep_timeout: 2.0        # wall s to wait for the answer to a frame in lockstep mode
    publish_images: true
