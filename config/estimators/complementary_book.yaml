# The book's complementary filter exactly as §7.2 uses it: (7.46)-(7.50) ((7.48)/(7.49) as
# intended, docs/estimators.md) on VO position and IMU acceleration only, no ultrasonic. The book
# gives no cutoff: 0.5 Hz as in the tuned complementary.yaml, which differs only by blending the
# ultrasonic into z. docs/estimators.md ("The book's filters as printed"), keys in docs/config.md.
estimator: complementary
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
complementary:
  cutoff_hz: 0.5              # f_c of (7.47), tau = 1 / (2 pi f_c); the book gives no value
  ultrasonic_weight: 0.0      # z output is the VO's (no ultrasonic in §7.2)
