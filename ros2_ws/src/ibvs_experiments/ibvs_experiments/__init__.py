"""Experiment runners of the stereo IBVS pipeline: pick and place, Table 1, fault suite, safety trials."""
