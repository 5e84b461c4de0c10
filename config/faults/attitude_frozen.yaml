# The attitude sensor repeats its last reading for 2 s.
faults:
  - {type: attitude_frozen, start_s: 20.0, duration_s: 2.0}
