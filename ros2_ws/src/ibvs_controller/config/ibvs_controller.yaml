ibvs_controller:
  ros__parameters:
    mode: stereo                 # stereo | mono (changeable at run time)
    mono_depth: desired          # mono: desired (set-point depth, the paper's case) | constant | stereo
    constant_depth: 0.25         # m
    interaction_at: current      # current | desired | mean
    gain: 0.8                    # constant lambda (1/s) when adaptive_gain is off (the old, slow behaviour)
    adaptive_gain: true          # ViSP: lambda(x) = (l0 - linf) exp(-l0' x / (l0 - linf)) + linf, x = ||e||_inf (px)
    gain_at_zero: 8.0            # l0 (1/s): inside the delay's stability limit, docs/servo_tuning.md
    gain_at_infinity: 6.0        # linf (1/s): far from the goal the velocity limits act anyway
    gain_slope: 0.3              # l0' (1/(s px))
    damping: 0.0                 # damped least squares of J_T
    feedforward: false           # servo on /target/prediction: predicted features and their de/dt (Eq. 30)
    integral_gain: 0.0           # mu of the integral term, Eq. 31 (1/s^2); 0 = off
    integral_limit: 60.0         # anti-windup clamp of the integral term (px/s)
    target_model: aruco          # the tracker's target model (recorded in set-points)
    setpoint_file: ""            # loaded at start-up; /ibvs/teach_setpoint saves to it
    enabled: false               # servo from start-up (needs a set-point)
    converge_px: 1.5             # largest point error of convergence (px): ArUco corners are good to ~0.3-0.7 px
    converge_hold_s: 0.3
    auto_grasp: false            # after convergence: descend, grasp, place, release
    grasp_attempts: 3            # a grip that holds nothing: lift, servo on the part again, try again (in all)
    grasp_offset: [0.0, 0.06, 0.0]  # tool move from the servo pose to the grasp, flange frame (m; z = descent);
                                 # the tool follows the part there (moving or not), ibvs_controller/grasp.py
    place_joints: [0.0, 0.0, 0.0, 0.0]   # taught joints above the fixture
    place_check_tolerance: 0.001 # after placing, look again: a part further than this (m) from where the tool
                                 # released it is picked and placed again (0: no check)
    place_check_yaw_tolerance: 0.0175  # rad (1 deg)
    place_attempts: 2            # placements in all while the check finds the part off; then FAULT
    place_check_timeout_s: 5.0   # not converged on the part this long after the switch: IDLE:done, unchecked
    place_stall_s: 0.5           # a place descent stalled this long above the place height releases there
    rig_offset: [0.0, 0.06, 0.0] # rig centre in the flange frame (m)
    rig_baseline: 0.06
    rig_verge_angle: 0.0
