# The paper's round part (Fig. 10) on the path of figure_eight.yaml.
name: round_part_figure_eight
part: round_part
part_start: [0.235, 0.205, 0.4]
path: {type: figure_eight, speed: 0.02, radius: 0.04, centre: [0.235, 0.205]}
fixture_marker: [0.0, -0.07]     # clear of the round part's wider fixture walls
