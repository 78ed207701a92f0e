# The part slides back and forth on a line (reversing every 3 s); the arm stays clear of its stretched-out
# singularity over the whole path (elbow 36-72 deg).
name: linear
part: aruco
part_start: [0.225, 0.20, 0.4]
path: {type: linear, speed: 0.02, direction: 0.5, length: 0.06}
