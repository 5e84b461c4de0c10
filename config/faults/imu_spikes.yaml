# Spikes on 1 % of the IMU samples for 20 s: +5 rad/s on a gyro axis or +50 m/s^2 on an
# accelerometer axis (half each, axis at random): the issue 18 table's spikes.
faults:
  - {type: imu_spikes, start_s: 20.0, duration_s: 20.0, probability: 0.01, gyro_rad_s: 5.0, accel_m_s2: 50.0}
