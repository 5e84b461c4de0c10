# Ultrasonic dropouts: 50 % of the readings without echo for 10 s.
faults:
  - {type: range_dropouts, start_s: 20.0, duration_s: 10.0, probability: 0.5}
