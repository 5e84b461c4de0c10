# The book's Kalman filter exactly as §7.2 uses it: the model (7.27)-(7.32)/(7.44)-(7.45) with
# z[k] = [x a_x y a_y z a_z] once per VO step (VO position and the step's mean IMU acceleration),
# no ultrasonic, w = 0.150, v = 0.100 (§7.2.4). The tuned kalman.yaml adds the ultrasonic and
# updates with every IMU sample. docs/estimators.md ("The book's filters as printed"), keys in
# docs/config.md.
estimator: kalman
inputs:                      # shared by the three book filters (docs/config.md)
  gravity_m_s2: 9.81
  attitude_max_age_s: 0.1     # IMU/range samples need an attitude sample at most this old
  vo_use_degraded: true       # use VO poses with status degraded
  vo_degraded_after_s: 0.5    # no usable VO for this long: estimate status degraded
  vo_lost_after_s: 2.0        # ... for this long: lost (Luenberger/complementary restart on the next VO)
  ultrasonic:                 # range along -z_B, converted to height with the attitude
    enabled: false            # §7.2's model (7.30) has no ultrasonic
    t_B_U_m: [0.0, 0.0, -0.05]   # sensor position in B (config/sensors/book.yaml)
    floor_z_W_m: 0.0          # floor height in W (sim: 0)
    min_range_m: 0.15
    max_range_m: 4.0
    max_tilt_deg: 30.0
    max_innovation_m: 0.5     # heights farther than this from the estimate are outliers; 0 = off
    relock_after_samples: 10  # ... unless this many in a row agree with each other (0 = never)
    relock_consistency_m: 0.1 # "agree": each within this of the previous one
    max_age_s: 0.2            # Luenberger/complementary: latest height used if not older
  imu_gate:                   # IMU spikes dropped before the accelerometer is used (docs/backend.md, "IMU gate")
    enabled: true
    past_samples: 8
    max_spike_samples: 2
    threshold_mad: 8.0
    min_gyro_jump_rad_s: 1.0
    min_accel_jump_m_s2: 10.0
    gyro_range_rad_s: 5.23599  # config/sensors/book.yaml: +-300 deg/s
    accel_range_m_s2: 49.0     # +-5 g
    saturation_margin: 0.01
kalman:
  reference_rate_hz: 13.0     # the book's rate: w is a covariance per 1/13 s step, Q(dt) scales with dt
  w_position_m2: 0.150        # Q of x, y, z per reference step [m^2]
  w_velocity_m2_s2: 0.150     # [m^2/s^2]
  w_acceleration_m2_s4: 0.150 # [m^2/s^4]
  v_vo_m2: 0.100              # R of each VO position coordinate [m^2]
  v_accel_m2_s4: 0.100        # R of each IMU acceleration coordinate, per sample [m^2/s^4]
  v_ultrasonic_m2: 0.100      # R of the ultrasonic height [m^2]
  p0_position_m2: 0.100       # P at the first VO
  p0_velocity_m2_s2: 1.0
  p0_acceleration_m2_s4: 1.0
  attitude_std_deg: 0.5       # rotation block of the output covariance (attitude not estimated)
  accel_update: per_vo        # one mean IMU acceleration per VO step, as z[k] of (7.45)
