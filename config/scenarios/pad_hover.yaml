# §6.1.6 / §6.2.4: hold 1.5 m over the landing pad, yaw 5 deg, on the downward camera's pad
# position and optical-flow velocity (`--estimator pad` or `pad_kf`). The vehicle takes off from
# the pad's centre: resting on it the camera (8 cm up) sees too little of the pad, so the pad
# estimator starts from the take-off point and finds the pad on the way up (from ~1.2 m). The
# downward camera (config/sensors/book.yaml, 15 Hz) is turned on by the loop for the pad
# estimators, and the position loop then runs at its rate, the book's 15 Hz (§6.1.5); the PD law
# with the §6.1.6 gains is config/controllers/pd.yaml (book values beside ours there). 10 s of
# take-off plus the 60 s the book's figures span.
name: pad_hover
kind: closed_loop
duration_s: 70
seed: 1
vehicle: ../vehicles/x_flyer.yaml
sensors: ../sensors/book.yaml
initial_position_m: [0.0, 0.0, 0.0]   # resting on the pad's centre
initial_yaw_deg: 0.0
setpoints:
  - {t_s: 0.0, position_m: [0.0, 0.0, 1.5], yaw_deg: 5.0}
wind: []
# As in hover.yaml: indoor air and rotor wash, so seeds differ as the book's flights did.
turbulence: {force_std_N: [0.15, 0.15, 0.06], time_constant_s: 2.0}
# The pad's long side (0.66 m over the circles) along the image's width: 90 deg + psi_d. At 1.5 m
# the 640 x 480 view (K of (5.19), principal point off-centre) then leaves ~20 cm of margin round
# the pad; turned the other way only ~10 cm, and the vehicle's hover motion loses the pad.
scene:
  landing_pad: {enabled: true, centre_m: [0.0, 0.0], yaw_deg: 95.0}
