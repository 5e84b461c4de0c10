# §6.3.5, first experiment: hover over the road (forward optical-flow speed 0). The take-off to
# 2.4 m over the barrier is flown on the truth (the book's manual take-off); at 8 s the road laws
# of §6.3.4 take over on the `road` estimator (run with --estimator road), holding the altitude,
# the barrier under the camera and the road's direction they find then.
name: road_hover
kind: closed_loop
duration_s: 43
seed: 1
vehicle: ../vehicles/x_flyer.yaml
sensors: ../sensors/book.yaml
scene: ../scenes/road.yaml
initial_position_m: [0.0, 0.0, 0.0]   # on the barrier, 2 m from the road's start
initial_yaw_deg: 90.0                 # heading along the road (+y)
setpoints:
  - {t_s: 0.0, position_m: [0.0, 0.0, 2.4], yaw_deg: 90.0}
wind: []
turbulence: {force_std_N: [0.15, 0.15, 0.06], time_constant_s: 2.0}   # as hover.yaml
road_following:
  engage_s: 8.0
  settle_s: 5.0               # statistics from 13 s: 30 s of vision hover
  controller: ../controllers/road.yaml
  forward_flow:
    - {t_s: 8.0, px_s: 0.0}
