# Images mode: the exposure jumps x2.5 (clipped at 255) for 5 s; no effect in features mode.
faults:
  - {type: exposure_jump, start_s: 20.0, duration_s: 5.0, gain: 2.5}
