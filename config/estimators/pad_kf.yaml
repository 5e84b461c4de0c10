# The landing-pad estimator, Kalman mode: per axis of W a (p, v, accelerometer bias) filter
# predicted at the IMU rate, corrected by the pad position, the flow velocity and the ultrasonic
# height (PX4's landing-target estimator design; docs/estimators.md, "pad"). Keys in docs/config.md.
estimator: pad
pad:
  mode: kalman                # per-axis (p, v, b_a) filter predicted on the IMU (PX4 design)
  gravity_m_s2: 9.81
  attitude_max_age_s: 0.1     # pad/flow/range/IMU samples need an attitude sample this recent
  altitude_source: ultrasonic # ultrasonic or pad (the homography's height)
  use_predicted: true         # use pad positions predicted by the flow ((6.9)-(6.10))
  use_degraded: true          # use pad observations with status degraded
  degraded_after_s: 0.5       # no pad position for this long: status degraded
  lost_after_s: 2.0           # ... for this long: lost (PX4's landing-target timeout)
  flow_max_age_s: 0.3         # older flow: degraded; direct: not used; kalman: ends the dead reckoning
  altitude_rate_baseline_s: 0.2  # direct, no fresh flow: v_z = altitude difference over >= this
  ultrasonic:                 # as the book filters' `inputs.ultrasonic` (docs/config.md)
    enabled: true
    t_B_U_m: [0.0, 0.0, -0.05]
    floor_z_W_m: 0.0
    min_range_m: 0.15
    max_range_m: 4.0
    max_tilt_deg: 30.0
    max_innovation_m: 0.5
    relock_after_samples: 10
    relock_consistency_m: 0.1
    max_age_s: 0.2
  kalman:
    accel_noise_m_s2: 0.3
    accel_bias_walk_m_s3: 0.01
    pad_position_min_std_m: 0.01
    flow_velocity_min_std_m_s: 0.05
    ultrasonic_std_m: 0.02
    initial_position_std_m: 0.05   # prior on the take-off pose
    initial_velocity_std_m_s: 0.5
    initial_bias_std_m_s2: 0.2
    gate_sigma: 5.0
    dead_reckoning_max_std_m: 0.1  # past lost_after_s: degraded while the flow is fresh and the x/y std <= this (0: lost then)
