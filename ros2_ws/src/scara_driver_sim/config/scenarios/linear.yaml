name: linear
part: aruco
part_start: [0.245, 0.21, 0.0]
path: {type: linear, speed: 0.02, direction: 0.5, length: 0.06}
