name: figure_eight
part: aruco
part_start: [0.31, 0.235, 0.0]
path: {type: figure_eight, speed: 0.02, radius: 0.04, centre: [0.31, 0.235]}
