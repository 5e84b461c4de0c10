# A 2 s vibration burst of 60 m/s^2 at 73 Hz on each accelerometer axis, clipped at the sensor's
# range (config/sensors/book.yaml: 49 m/s^2): saturated samples whose mean is biased.
faults:
  - {type: imu_saturation, start_s: 20.0, duration_s: 2.0, vibration_m_s2: 60.0, frequency_hz: 73.0}
