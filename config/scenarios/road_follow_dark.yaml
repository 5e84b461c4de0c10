# road_follow with a dark band across the road (issue 19's bad input): config/scenes/road.yaml's
# scene inline with road.dark_patch along 9.0-11.5 m of the road (y_W 7.0-9.5), met about 27 s
# in; the camera's 1.8 m along-road view is then wholly dark for a while: the road is lost.
# Otherwise as road_follow.yaml:
# §6.3.5, second experiment: fly along the 18 m road of config/scenes/road.yaml at a constant
# forward optical-flow speed. Take-off to 2.4 m over the barrier on the truth (the book's manual
# take-off), the road laws of §6.3.4 engage at 8 s on the `road` estimator (--estimator road),
# hover until 11 s, then regulate the forward flow speed to 120 px/s: f v / z with f = 615.3 px
# and the camera 2.32 m over the road, 0.452 m/s. 31 s at that speed: about 14 m of the road.
name: road_follow_dark
kind: closed_loop
duration_s: 42
seed: 1
vehicle: ../vehicles/x_flyer.yaml
sensors: ../sensors/book.yaml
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
scene:
  seed: 19
  room: {min_m: [-6.0, -5.0, 0.0], max_m: [6.0, 21.0, 5.0]}
  texels_per_m: 100
  wall_texture: {cell_m: 0.3, subdivide_probability: 0.35, min_contrast: 60}
  box_texture: {cell_m: 0.15, subdivide_probability: 0.35, min_contrast: 60}
  random_boxes:
    count: 12
    half_width_m: [0.2, 0.5]
    height_m: [0.3, 1.5]
    wall_gap_m: 0.05
    keep_clear:
      - {min_m: [-2.8, -4.5], max_m: [2.8, 20.5]}
  boxes: []
  posters: []
  landing_pad: {enabled: false, centre_m: [0.0, 0.0], yaw_deg: 0.0}
  road:
    enabled: true
    origin_m: [-0.8, -2.0]
    length_m: 18.0
    width_m: 1.6
    dark_patch: {enabled: true, along_m: [9.0, 11.5]}
