# The pad leaves the downward camera's view and comes back (§6.1.3.3, (6.9)-(6.10)): pad_hover,
# then at 20 s the set-point moves 0.3 m along +x_W (at 1.5 m the pad is no longer wholly in the
# 640 x 480 view once the vehicle is ~0.2 m off in +x), and at 23 s it returns over the pad. While
# the pad is out of view the frontend predicts its centroids by the flow for max_prediction_s,
# then reports it lost; the pad estimator holds (direct) or dead-reckons (pad_kf) and says lost
# after its lost_after_s; the loop recovers when the pad is back in view.
name: pad_offset
kind: closed_loop
duration_s: 40
seed: 1
vehicle: ../vehicles/x_flyer.yaml
sensors: ../sensors/book.yaml
initial_position_m: [0.0, 0.0, 0.0]   # resting on the pad's centre
initial_yaw_deg: 0.0
setpoints:
  - {t_s: 0.0, position_m: [0.0, 0.0, 1.5], yaw_deg: 5.0}
  - {t_s: 20.0, position_m: [0.3, 0.0, 1.5], yaw_deg: 5.0}
  - {t_s: 23.0, position_m: [0.0, 0.0, 1.5], yaw_deg: 5.0}
wind: []
turbulence: {force_std_N: [0.15, 0.15, 0.06], time_constant_s: 2.0}
# The pad's long side (0.66 m over the circles) along the image's width: 90 deg + psi_d. At 1.5 m
# the 640 x 480 view (K of (5.19), principal point off-centre) then leaves ~20 cm of margin round
# the pad; turned the other way only ~10 cm, and the vehicle's hover motion loses the pad.
scene:
  landing_pad: {enabled: true, centre_m: [0.0, 0.0], yaw_deg: 95.0}
