# Both cameras black for 2 s (26 frames at 13 Hz): the issue 18 table's blackout. Features mode: no features.
faults:
  - {type: camera_blackout, start_s: 20.0, duration_s: 2.0}
