# Ultrasonic multipath: 20 % of the ranges replaced by a nearer echo for 10 s.
faults:
  - {type: range_outliers, start_s: 20.0, duration_s: 10.0, probability: 0.2}
