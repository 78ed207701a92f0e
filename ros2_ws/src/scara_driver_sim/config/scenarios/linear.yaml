name: linear
part: aruco
part_start: [0.28, 0.22, 0.0]
path: {type: linear, speed: 0.02, direction: 0.5, length: 0.06}
