name: figure_eight
part: aruco
part_start: [0.268, 0.223, 0.0]
path: {type: figure_eight, speed: 0.02, radius: 0.04, centre: [0.268, 0.223]}
