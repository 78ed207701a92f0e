# The conveyor of conveyor.yaml, watched from 10 cm downstream: the part starts out of view and arrives
# (~3 s at 1.2 cm/s); the controller waits in LOST until its features are all in view, then catches it.
name: conveyor_arrival
robot_start: [-0.1, 2.18, 0.05, 0.3]
part: round_part
part_start: [0.26, 0.235, 0.4]
path: {type: conveyor, speed: 0.012, direction: -2.5, length: 0.16}
fixture_marker: [0.0, -0.07]     # clear of the round part's wider fixture walls
