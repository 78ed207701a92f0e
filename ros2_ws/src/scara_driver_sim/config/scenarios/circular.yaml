# The part's centre on a circle (a curve at constant turn rate: the paper's CTRV case), orientation kept
# (a SCARA's wrist cannot follow many turns); elbow 48-81 deg over the path.
name: circular
part: aruco
part_start: [0.265, 0.205, 0.4]
path: {type: circular, speed: 0.02, radius: 0.03, centre: [0.235, 0.205], turn_with_path: false}
