# No IMU sample for 0.5 s.
faults:
  - {type: imu_gap, start_s: 20.0, duration_s: 0.5}
