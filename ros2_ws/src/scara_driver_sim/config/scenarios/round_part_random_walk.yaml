# The paper's round part (Fig. 10) on the path of random_walk.yaml.
name: round_part_random_walk
part: round_part
part_start: [0.235, 0.205, 0.4]
path: {type: random_walk, speed: 0.015, bounds: [0.20, 0.17, 0.27, 0.24]}
seed: 7
fixture_marker: [0.0, -0.07]     # clear of the round part's wider fixture walls
