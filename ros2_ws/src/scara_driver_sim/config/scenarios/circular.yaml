name: circular
part: aruco
part_start: [0.34, 0.235, 0.0]
path: {type: circular, speed: 0.02, radius: 0.03, centre: [0.31, 0.235]}
