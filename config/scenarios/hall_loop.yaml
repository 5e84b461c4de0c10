# A long flight in the hall (config/scenes/hall.yaml): take off to 1.5 m, fly a 18 x 7 m
# rectangle round the middle row of pillars, facing along each leg (yaw 0, 90, 180, -90), and
# back to the take-off point: 50 m between the set-points, 2 m steps every 4.5 s (0.44 m/s, what the
# default nested-saturation controller keeps up with), 155 s.
name: hall_loop
kind: closed_loop
duration_s: 155
seed: 1
vehicle: ../vehicles/x_flyer.yaml
sensors: ../sensors/book.yaml
scene: ../scenes/hall.yaml
initial_position_m: [0.0, 0.0, 0.0]
initial_yaw_deg: 0.0
setpoints:
  - {t_s: 0.0, position_m: [0.00, 0.00, 1.5], yaw_deg: 0.0}
  - {t_s: 6.0, position_m: [0.00, -1.75, 1.5], yaw_deg: 0.0}
  - {t_s: 10.5, position_m: [0.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 16.5, position_m: [2.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 21.0, position_m: [4.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 25.5, position_m: [6.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 30.0, position_m: [8.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 34.5, position_m: [10.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 39.0, position_m: [12.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 43.5, position_m: [14.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 48.0, position_m: [16.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 52.5, position_m: [18.00, -3.50, 1.5], yaw_deg: 0.0}
  - {t_s: 58.5, position_m: [18.00, -3.50, 1.5], yaw_deg: 90.0}
  - {t_s: 64.5, position_m: [18.00, -1.75, 1.5], yaw_deg: 90.0}
  - {t_s: 69.0, position_m: [18.00, 0.00, 1.5], yaw_deg: 90.0}
  - {t_s: 73.5, position_m: [18.00, 1.75, 1.5], yaw_deg: 90.0}
  - {t_s: 78.0, position_m: [18.00, 3.50, 1.5], yaw_deg: 90.0}
  - {t_s: 84.0, position_m: [18.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 90.0, position_m: [16.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 94.5, position_m: [14.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 99.0, position_m: [12.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 103.5, position_m: [10.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 108.0, position_m: [8.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 112.5, position_m: [6.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 117.0, position_m: [4.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 121.5, position_m: [2.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 126.0, position_m: [0.00, 3.50, 1.5], yaw_deg: 180.0}
  - {t_s: 132.0, position_m: [0.00, 3.50, 1.5], yaw_deg: -90.0}
  - {t_s: 138.0, position_m: [0.00, 1.75, 1.5], yaw_deg: -90.0}
  - {t_s: 142.5, position_m: [0.00, 0.00, 1.5], yaw_deg: -90.0}
wind: []
# As `hover`: indoor air and rotor wash, so that seeds differ.
turbulence: {force_std_N: [0.15, 0.15, 0.06], time_constant_s: 2.0}
