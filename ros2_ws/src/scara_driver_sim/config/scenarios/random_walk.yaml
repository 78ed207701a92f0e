# A smooth random walk (seeded) of scale 1.5 cm/s inside a 7 x 7 cm box.
name: random_walk
part: aruco
part_start: [0.235, 0.205, 0.4]
path: {type: random_walk, speed: 0.015, bounds: [0.20, 0.17, 0.27, 0.24]}
seed: 7
