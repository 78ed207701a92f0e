name: conveyor
part: round_part
part_start: [0.23, 0.19, 0.0]
path: {type: conveyor, speed: 0.015, direction: 0.6, length: 0.10}
