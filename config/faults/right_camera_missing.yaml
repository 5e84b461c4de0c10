# No right image (features mode: no right pixels) for 5 s.
faults:
  - {type: right_camera_missing, start_s: 20.0, duration_s: 5.0}
