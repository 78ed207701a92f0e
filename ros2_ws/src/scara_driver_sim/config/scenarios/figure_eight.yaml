# A figure-eight (Lissajous 1:2) at a mean 2 cm/s; elbow 44-83 deg over the path.
name: figure_eight
part: aruco
part_start: [0.235, 0.205, 0.4]
path: {type: figure_eight, speed: 0.02, radius: 0.04, centre: [0.235, 0.205]}
