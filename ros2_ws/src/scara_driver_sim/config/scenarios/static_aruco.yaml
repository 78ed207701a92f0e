# Static part with an ArUco marker (DICT_4X4_50, id 0) in view of both cameras.
name: static_aruco
robot_start: [0.2, 1.5, 0.05, 0.3]     # shoulder rad, elbow rad, quill m (down), wrist rad
part: aruco
part_start: [0.268, 0.223, 0.4]          # x m, y m, yaw rad on the table (base frame)
path: {type: static}
fixture: [0.05, 0.33, 0.0]
camera: {width: 640, height: 480, fx: 622.0, fy: 622.0, cx: 320.0, cy: 241.0, baseline: 0.06,
         verge_angle: 0.0, noise_std: 0.0, fps: 30.0}
latency: 0.0
seed: 0
