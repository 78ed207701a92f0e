"""Lab tools of the stereo IBVS pipeline: inspect, record, bag, fault injector."""
