# A hall of 30 x 20 x 8 m for long flights (issue 15, item 4): textured walls, three rows of
# pillars (0.6 x 0.6 m, floor to ceiling) and floor clutter (random boxes up to 2 m high) kept off
# the flight corridor of `hall_loop` (a 18 x 7 m rectangle at y = -3.5 and y = +3.5, x = 0..18).
# W's origin, the take-off point, is 5 m from the back wall (-x) and half way across.
seed: 7
room: {min_m: [-5.0, -10.0, 0.0], max_m: [25.0, 10.0, 8.0]}
texels_per_m: 50                 # 2 cm texels: the hall's surfaces are mostly seen from afar
wall_texture: {cell_m: 0.4, subdivide_probability: 0.35, min_contrast: 60}
box_texture: {cell_m: 0.15, subdivide_probability: 0.35, min_contrast: 60}
random_boxes:
  count: 40
  half_width_m: [0.2, 0.6]
  height_m: [0.3, 2.0]
  wall_gap_m: 0.05
  keep_clear:                    # the corridor around the loop, 1.3 m either side of its legs
    - {min_m: [-1.3, -4.8], max_m: [19.3, -2.2]}
    - {min_m: [-1.3, 2.2], max_m: [19.3, 4.8]}
    - {min_m: [-1.3, -4.8], max_m: [1.3, 4.8]}
    - {min_m: [16.7, -4.8], max_m: [19.3, 4.8]}
boxes:
  - {name: pillar_c0, centre_m: [4.5, 0.0], size_m: [0.6, 0.6, 8.0], yaw_deg: 0}
  - {name: pillar_c1, centre_m: [9.0, 0.0], size_m: [0.6, 0.6, 8.0], yaw_deg: 0}
  - {name: pillar_c2, centre_m: [13.5, 0.0], size_m: [0.6, 0.6, 8.0], yaw_deg: 0}
  - {name: pillar_r0, centre_m: [3.0, -7.0], size_m: [0.6, 0.6, 8.0], yaw_deg: 0}
  - {name: pillar_r1, centre_m: [9.0, -7.0], size_m: [0.6, 0.6, 8.0], yaw_deg: 0}
  - {name: pillar_r2, centre_m: [15.0, -7.0], size_m: [0.6, 0.6, 8.0], yaw_deg: 0}
  - {name: pillar_l0, centre_m: [3.0, 7.0], size_m: [0.6, 0.6, 8.0], yaw_deg: 0}
  - {name: pillar_l1, centre_m: [9.0, 7.0], size_m: [0.6, 0.6, 8.0], yaw_deg: 0}
  - {name: pillar_l2, centre_m: [15.0, 7.0], size_m: [0.6, 0.6, 8.0], yaw_deg: 0}
posters: []
landing_pad: {enabled: false, centre_m: [0.0, 0.0], yaw_deg: 0.0}
road: {enabled: false, origin_m: [2.5, -4.3], length_m: 5.0, width_m: 1.6}
