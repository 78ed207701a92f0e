# The paper's assembly part (Fig. 10): a round piece, centre hole and four holes (the big one gives yaw).
name: static_round_part
part: round_part
part_start: [0.268, 0.223, 0.4]
path: {type: static}
fixture_marker: [0.0, -0.07]     # clear of the round part's wider fixture walls
