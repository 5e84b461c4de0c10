# IMU stamps off by N(0, 2 ms) for 10 s (the period is 5 ms: some arrive out of order).
faults:
  - {type: imu_jitter, start_s: 20.0, duration_s: 10.0, jitter_s: 0.002}
