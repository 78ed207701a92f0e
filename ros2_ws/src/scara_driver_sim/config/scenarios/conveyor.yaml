# The paper's round part on a conveyor at 1.5 cm/s; every 7 cm it is put back at the start (a jump the
# predictor must recover from).
name: conveyor
part: round_part
part_start: [0.215, 0.195, 0.4]
path: {type: conveyor, speed: 0.015, direction: 0.6, length: 0.07}
