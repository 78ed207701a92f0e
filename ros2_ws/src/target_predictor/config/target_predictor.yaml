target_predictor:
  ros__parameters:
    estimator: ekf               # none | kf | ekf | rls | ca | imm | ou (changeable at run time; the tracks restart)
    jerk_std: 0.002              # m/s^3, the ca model's white-noise jerk (the imm's smooth model)
    manoeuvre_jerk_std: 0.03     # m/s^3, the imm's manoeuvre model (curves, speed changes)
    jump_acceleration_std: 1.0   # m/s^2, the imm's velocity-jump model (reversals, stops)
    mode_switch_probability: 0.08  # imm: chance of leaving a model per update, split between the other two
    velocity_std: 0.008          # m/s, the ou model's velocity spread per axis (the shipped random walk's)
    velocity_correlation_time: 0.06  # s, the ou model's velocity memory (the random walk's autocorrelation)
    lookahead_s: -1.0            # the part predicted this long after the image (s); < 0: the measured latency
    pixel_std: 0.45              # px, a matched feature's image noise, propagated through the triangulation
    measurement_std: 0.0005      # m, a feature's table-position noise, used when pixel_std is 0
    acceleration_std: 0.05       # KF/EKF white-noise acceleration (m/s^2)
    turn_acceleration_std: 5.0   # EKF turn-rate noise (rad/s^2): 2.0 lagged the figure-eight's turns
    gate: 60.0                   # NIS above which a measurement is an outlier (11.62 is chi-square's 99.7 %;
                                 # a manoeuvre's innovations exceed the noise's, and that gate dropped them)
    loss_timeout: 0.5            # s without an accepted measurement before a track restarts
    forgetting: 0.8              # RLS forgetting factor per sample
    max_rejections: 3            # outliers in a row after which a track restarts (a manoeuvre)
    rig_offset: [0.0, 0.06, 0.0] # rig centre in the flange frame (m)
    rig_baseline: 0.06
    rig_verge_angle: 0.0
