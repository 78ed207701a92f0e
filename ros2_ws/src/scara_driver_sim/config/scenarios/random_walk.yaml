name: random_walk
part: aruco
part_start: [0.31, 0.235, 0.0]
path: {type: random_walk, speed: 0.015, bounds: [0.26, 0.19, 0.36, 0.28]}
seed: 7
