# 30 % of the stereo frames lost for 10 s.
faults:
  - {type: frame_drops, start_s: 20.0, duration_s: 10.0, probability: 0.3}
