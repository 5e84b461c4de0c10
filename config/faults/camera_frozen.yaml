# The camera driver repeats the last frame for 2 s (new stamps, same pixels or features).
faults:
  - {type: camera_frozen, start_s: 20.0, duration_s: 2.0}
