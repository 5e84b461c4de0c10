# The full batch (`quadvio compare --estimators sliding_window,full_batch`): the sliding window's
# factors, options and start with nothing marginalised, every keyframe and every landmark kept,
# solved to convergence each frame: the accuracy limit the window is measured against (issue 23;
# docs/backend.md "Full batch"). Only the four keys marked "batch" differ from sliding_window.yaml
# (tested). Its update grows with the run (0.75 s per frame after 10 s of V1_02): for short runs.
estimator: sliding_window
sliding_window:
  window:
    size: 10                        # keyframes in the window
    keyframe_min_parallax_px: 10.0  # mean left-pixel motion since the last keyframe
    keyframe_min_tracks: 40         # fewer features shared with the last keyframe: keyframe
    keyframe_max_interval_s: 1.0    # a keyframe at least this often
    anchor_min_shared_tracks: 0     # > 0: the oldest keyframe stays while it shares this many landmarks with the newest (0: always the oldest out)
    max_landmarks: 0                # batch: every landmark of the run
    full_batch: true                # batch: nothing marginalised, every keyframe stays
    first_estimate_jacobians: true  # every factor on a state of the prior differentiated at its x_lin
  imu:                              # continuous-time densities (config/sensors/book.yaml values)
    gyroscope_noise_density: 1.6968e-04      # rad/s/sqrt(Hz)
    gyroscope_random_walk: 1.9393e-05        # rad/s^2/sqrt(Hz)
    accelerometer_noise_density: 2.0e-3      # m/s^2/sqrt(Hz)
    accelerometer_random_walk: 3.0e-3        # m/s^3/sqrt(Hz)
    gravity_m_s2: 9.81
    integration: midpoint           # midpoint | euler
  imu_gate:                         # short glitches and impossible readings dropped, saturation flagged (docs/backend.md, "IMU gate")
    enabled: true
    past_samples: 8                 # accepted samples giving the median and MAD per axis
    max_spike_samples: 2            # glitches up to 2 samples dropped (2 samples held back: 10 ms at 200 Hz)
    threshold_mad: 8.0              # spike: > 8 x 1.4826 MAD from the median, a next sample back
    min_gyro_jump_rad_s: 1.0        # smaller deviations are never a spike
    min_accel_jump_m_s2: 10.0
    gyro_range_rad_s: 5.23599       # 3DM-GX3-25: +-300 deg/s (config/sensors/book.yaml); 0: no flag
    accel_range_m_s2: 49.0          # +-5 g (as config/sensors/book.yaml)
    saturation_margin: 0.01         # |x| >= 0.99 range: saturated (kept); > 1.01 range: impossible (dropped)
  health:                           # docs/backend.md, "Health"
    min_tracks: 10                  # fewer features in a frame: camera outage, IMU only (degraded)
    max_imu_only_s: 5.0             # longer: lost, the window restarts from its last estimate
    recent_fault_s: 1.0             # a spike or saturation this recent: degraded
  vision:
    pixel_sigma_px: 0.5
    loss: huber                     # none | huber | cauchy
    loss_scale_sigma: 2.0           # robust loss scale in standard deviations
    min_depth_m: 0.2
    max_depth_m: 30.0
    max_reprojection_error_px: 3.0  # observations beyond are removed after each solve
  ultrasonic:
    enabled: true
    sigma_m: 0.02
    loss: huber
    loss_scale_sigma: 1.0
    min_range_m: 0.15
    max_range_m: 4.0
    max_tilt_deg: 30.0
    gate_chi2: 6.63                 # 99 % of chi-square with 1 dof
    max_propagation_s: 1.0          # readings tied to the state before through <= this much IMU
    T_B_U:                          # as config/sensors/book.yaml: 5 cm under the IMU, beam down
      translation_m: [0.0, 0.0, -0.05]
      rpy_deg: [180.0, 0.0, 0.0]
  standstill:
    zero_velocity: true
    sigma_m_s: 0.002
    window_s: 0.3                   # frames and IMU samples the detector looks at
    max_parallax_px: 1.5            # median left-pixel motion over the window (0.5 px noise: 0.83)
    max_mean_rate_rad_s: 0.02       # |mean gyro - gyro bias| over window_s (vibration averages out)
    max_gravity_error_m_s2: 0.3     # | |mean accel - accel bias| - g | over window_s
    min_features: 10
    max_range_m: 0.3                # a valid ultrasonic range above this: airborne, never at rest (0: off)
    keyframe_interval_s: 5.0        # at rest keyframes only this often (fewer marginalisations)
    pose_sigma_m: 0.0001            # no-motion factor newest frame -> last keyframe at rest (0: off)
    rotation_sigma_deg: 0.005
  initialisation:                   # static: gravity from the mean accel, gyro bias from the mean rate
    window_s: 0.3                   # IMU (0.9 of it covered) and frames looked at
    max_mean_rate_rad_s: 0.15       # |mean gyro| (bias unknown yet: EuRoC's is 0.08 rad/s)
    max_gravity_error_m_s2: 0.5     # | |mean accel| - g |
    max_parallax_px: 1.5            # median left-pixel motion over window_s
    min_features: 10                # shared features needed for the parallax check
    noise_inflation_ratio: 1.5      # measured vibration (std x sqrt(period)) above 1.5x a density: density raised to it (0: off)
    sigma_position_m: 0.001         # prior on the first keyframe (fixes the gauge; a height from ranges: their median's sigma)
    sigma_yaw_deg: 0.05
    sigma_roll_pitch_deg: 1.0
    sigma_velocity_m_s: 0.05
    sigma_gyro_bias_rad_s: 0.005
    sigma_accel_bias_m_s2: 0.1
    # Moving start (static start failed): stereo structure + IMU alignment over the last frames
    moving_start: true
    moving_window_s: 1.5            # span of frames aligned (0.9 of it buffered; 1.0 s: 0.65 deg of tilt)
    moving_min_frames: 6
    moving_min_features: 20         # stereo points per frame
    moving_min_inliers: 20          # RANSAC inliers of each frame against the span's first
    moving_ransac_threshold_m: 0.05 # inlier 3-D distance at 1 m depth (grows with depth^2)
    moving_max_gravity_error_m_s2: 0.3  # | |g| of the free linear solve - gravity_m_s2 |
    moving_sigma_velocity_m_s: 0.1  # start prior at a moving start
    moving_sigma_roll_pitch_deg: 1.0
  solver:
    linear_solver: dense_schur      # dense_schur | sparse_schur | iterative_schur
    max_iterations: 10              # batch: to convergence
    function_tolerance: 1.0e-6      # batch: converged when a step lowers the cost by less than this fraction
    max_time_s: 0.0                 # as the window: no wall-clock budget (deterministic)
    covariance: true                # newest state's covariance after each update (landmark-eliminated Hessian)
