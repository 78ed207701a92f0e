# A brisk figure-eight (mean 4 cm/s, half-size 4 cm: up to 8.5 cm/s^2 across the loops) seen by a rig
# toed in by 5 deg; the fast-servo benchmark's hardest tracking case.
name: figure_eight_fast_verged
part: aruco
part_start: [0.235, 0.205, 0.4]
path: {type: figure_eight, speed: 0.04, radius: 0.04, centre: [0.235, 0.205]}
camera: {verge_angle: 0.0873}
