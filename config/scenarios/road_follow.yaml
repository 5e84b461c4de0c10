# §6.3.5, second experiment: fly along the 18 m road of config/scenes/road.yaml at a constant
# forward optical-flow speed. Take-off to 2.4 m over the barrier on the truth (the book's manual
# take-off), the road laws of §6.3.4 engage at 8 s on the `road` estimator (--estimator road),
# hover until 11 s, then regulate the forward flow speed to 120 px/s: f v / z with f = 615.3 px
# and the camera 2.32 m over the road, 0.452 m/s. 31 s at that speed: about 14 m of the road.
name: road_follow
kind: closed_loop
duration_s: 42
seed: 1
vehicle: ../vehicles/x_flyer.yaml
sensors: ../sensors/book.yaml
scene: ../scenes/road.yaml
initial_position_m: [0.0, 0.0, 0.0]
initial_yaw_deg: 90.0
setpoints:
  - {t_s: 0.0, position_m: [0.0, 0.0, 2.4], yaw_deg: 90.0}
wind: []
turbulence: {force_std_N: [0.15, 0.15, 0.06], time_constant_s: 2.0}   # as hover.yaml
road_following:
  engage_s: 8.0
  settle_s: 8.0               # statistics from 16 s: 5 s after the speed step
  controller: ../controllers/road.yaml
  forward_flow:
    - {t_s: 8.0, px_s: 0.0}
    - {t_s: 11.0, px_s: 120.0}
