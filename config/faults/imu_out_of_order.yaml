# 2 % of the IMU samples swapped with the next for 10 s.
faults:
  - {type: imu_out_of_order, start_s: 20.0, duration_s: 10.0, probability: 0.02}
