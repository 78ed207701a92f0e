# The paper's round part on a conveyor at 1.2 cm/s toward the robot's base; after 12 cm (10 s) it is put
# back at the start (a jump: tracking figures are taken over the first pass); elbow 41-100 deg.
name: conveyor
part: round_part
part_start: [0.26, 0.235, 0.4]
path: {type: conveyor, speed: 0.012, direction: -2.5, length: 0.12}
fixture_marker: [0.0, -0.07]     # clear of the round part's wider fixture walls
