# Images mode: a 9 px horizontal box blur for 2 s; no effect in features mode.
faults:
  - {type: motion_blur, start_s: 20.0, duration_s: 2.0, length_px: 9.0}
