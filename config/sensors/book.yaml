# The book's sensor suite (§7.1.3): uEye stereo pair at 13 Hz, an IMU (EuRoC's ADIS16448 noise
# values stand in for the 3DM-GX3, whose densities the book does not give), the autopilot's
# attitude estimate and an ultrasonic range finder looking down. Units in the key names.
imu:
  rate_hz: 200
  gyroscope_noise_density: 1.6968e-04      # rad/s/sqrt(Hz)
  gyroscope_random_walk: 1.9393e-05        # rad/s^2/sqrt(Hz)
  accelerometer_noise_density: 2.0e-3      # m/s^2/sqrt(Hz)
  accelerometer_random_walk: 3.0e-3        # m/s^3/sqrt(Hz)
  initial_bias_gyro_rad_s: [0.002, -0.003, 0.001]
  initial_bias_accel_m_s2: [0.03, -0.02, 0.05]
  # A sample is the rate and specific force at its stamp (DESIGN.md). The book does not give the
  # 3DM-GX3's filter setting: no extra low-pass here (0); f_c > 0 adds a first-order filter at the
  # physics rate whose group delay 1/(2 pi f_c) the estimators do not know.
  lowpass_bandwidth_hz: 0
  gyroscope_range_deg_s: 300      # 3DM-GX3-25 standard range
  accelerometer_range_m_s2: 49.0  # +-5 g
attitude:
  rate_hz: 100
  angle_noise_deg: 0.2
  angle_bias_deg: 0.3       # constant per-axis bias, drawn uniformly in +-0.3 deg per seed
  rate_noise_rad_s: 0.005
ultrasonic:
  rate_hz: 20
  noise_m: 0.01
  min_range_m: 0.15
  max_range_m: 4.0
  dropout_prob: 0.02
  outlier_prob: 0.01
  T_B_U:                    # 5 cm under the IMU, beam (z_U) pointing down
    translation_m: [0.0, 0.0, -0.05]
    rpy_deg: [180.0, 0.0, 0.0]
camera:
  rate_hz: 13
  rig: ../rigs/book_uEye_stereo.yaml
  pixel_noise_px: 0.5
# The monocular camera of chapter 6 (§5.4: Sony CTDM-5351, 640 x 480, under the vehicle pointing
# down; §6.1: vision feedback at 15 Hz). K of (5.19), calibrated by the book at 752 x 582 and used
# unchanged at 640 x 480, so the principal point is off-centre; the book gives no distortion.
# Off by default (the chapter-7 stereo platform does not carry it); `quadvio sim --down-camera`
# turns it on.
down_camera:
  enabled: false
  rate_hz: 15
  resolution: [640, 480]
  intrinsics: [615.33303, 614.07367, 377.68498, 289.88436]  # fx, fy, cx, cy (pixels), (5.19)
  distortion: [0, 0, 0, 0, 0]                              # k1, k2, p1, p2, k3
  T_B_C:                    # 8 cm under the IMU; z_C down, x_C to the body's right, y_C backwards
    translation_m: [0.0, 0.0, -0.08]
    rpy_deg: [180.0, 0.0, -90.0]
