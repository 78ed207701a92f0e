# The paper's round part (Fig. 10) on the path of circular.yaml.
name: round_part_circular
part: round_part
part_start: [0.265, 0.205, 0.4]
path: {type: circular, speed: 0.02, radius: 0.03, centre: [0.235, 0.205], turn_with_path: false}
fixture_marker: [0.0, -0.07]     # clear of the round part's wider fixture walls
