# The default room (what a scenario without a `scene:` section flies in), every key spelled out:
# sim::SceneOptions{} in sim/include/quadvio/sim/scene.hpp holds the same values (tested).
# 8 x 6 x 3 m around the take-off point, with room for the book's `square` flight.
seed: 1
room: {min_m: [-3.0, -4.5, 0.0], max_m: [5.0, 1.5, 3.0]}
texels_per_m: 100
wall_texture: {cell_m: 0.2, subdivide_probability: 0.35, min_contrast: 60}
box_texture: {cell_m: 0.1, subdivide_probability: 0.35, min_contrast: 60}
random_boxes:
  count: 8
  half_width_m: [0.15, 0.45]
  height_m: [0.3, 1.4]
  wall_gap_m: 0.05
  keep_clear:
    - {min_m: [-1.0, -3.8], max_m: [2.5, 0.8]}
boxes: []
posters: []
landing_pad: {enabled: false, centre_m: [0.0, 0.0], yaw_deg: 0.0}
road:
  enabled: false
  origin_m: [2.5, -4.3]
  length_m: 5.0
  width_m: 1.6
  dark_patch: {enabled: false, along_m: [0.0, 0.0]}
