# A long flight in the hall (config/scenes/hall.yaml): take off to 1.5 m, fly a 18 x 7 m
# rectangle round the middle row of pillars, facing along each leg (yaw 0, 90, 180, -90), and
# back to the take-off point: 50 m between the set-points, 2 m steps every 3 s (about 0.6 m/s),
# 102 s.
name: hall_loop
kind: closed_loop
duration_s: 102
seed: 1
vehicle: ../vehicles/x_flyer.yaml
sensors: ../sensors/book.yaml
scene: ../scenes/hall.yaml
initial_position_m: [0.0, 0.0, 0.0]
initial_yaw_deg: 0.0
setpoints:
  - {t_s: 0.0, position_m: [0.00, 0.00, 1.5], yaw_deg: 0.0}
  - {t_s: 6.0, position_m: [0.00, -1.75, 1.5], yaw_deg: 0.0}
  - {t_s: 9.0, position_m: [0.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 12.0, position_m: [2.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 15.0, position_m: [4.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 18.0, position_m: [6.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 21.0, position_m: [8.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 24.0, position_m: [10.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 27.0, position_m: [12.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 30.0, position_m: [14.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 33.0, position_m: [16.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 36.0, position_m: [18.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 40.0, position_m: [18.00, -3.50, 1.5], yaw_deg: 90.0}
  - {t_s: 44.0, position_m: [18.00, -1.75, 1.5], yaw_deg: 90.0}
  - {t_s: 47.0, position_m: [18.00, 0.00, 1.5], yaw_deg: 90.0}
  - {t_s: 50.0, position_m: [18.00, 1.75, 1.5], yaw_deg: 90.0}
  - {t_s: 53.0, position_m: [18.00, 3.50, 1.5], yaw_deg: 90.0}
  - {t_s: 57.0, position_m: [18.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 61.0, position_m: [16.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 64.0, position_m: [14.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 67.0, position_m: [12.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 70.0, position_m: [10.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 73.0, position_m: [8.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 76.0, position_m: [6.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 79.0, position_m: [4.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 82.0, position_m: [2.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 85.0, position_m: [0.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 89.0, position_m: [0.00, 3.50, 1.5], yaw_deg: -90.0}
  - {t_s: 93.0, position_m: [0.00, 1.75, 1.5], yaw_deg: -90.0}
  - {t_s: 96.0, position_m: [0.00, 0.00, 1.5], yaw_deg: -90.0}
wind: []
# As `hover`: indoor air and rotor wash, so that seeds differ.
turbulence: {force_std_N: [0.15, 0.15, 0.06], time_constant_s: 2.0}
