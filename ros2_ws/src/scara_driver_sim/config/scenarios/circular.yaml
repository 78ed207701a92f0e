name: circular
part: aruco
part_start: [0.298, 0.223, 0.0]
path: {type: circular, speed: 0.02, radius: 0.03, centre: [0.268, 0.223]}
