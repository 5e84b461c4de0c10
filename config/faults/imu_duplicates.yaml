# 2 % of the IMU samples sent twice for 10 s.
faults:
  - {type: imu_duplicates, start_s: 20.0, duration_s: 10.0, probability: 0.02}
