# The paper's round part (Fig. 10) on the path of linear.yaml.
name: round_part_linear
part: round_part
part_start: [0.225, 0.20, 0.4]
path: {type: linear, speed: 0.02, direction: 0.5, length: 0.06}
fixture_marker: [0.0, -0.07]     # clear of the round part's wider fixture walls
