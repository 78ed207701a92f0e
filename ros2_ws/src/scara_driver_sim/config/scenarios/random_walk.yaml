name: random_walk
part: aruco
part_start: [0.268, 0.223, 0.0]
path: {type: random_walk, speed: 0.015, bounds: [0.23, 0.19, 0.30, 0.25]}
seed: 7
