# The road of §6.3 (issue 19): an 18 m road along +y_W in a 12 x 26 x 5 m hall, for road_hover and
# road_follow. The road's start on its left border (the book's inertial origin, §6.3.2) is at
# (-0.8, -2.0): its barrier runs along x = 0 from y = -2 to y = 16, over the take-off point
# W = (0, 0, 0). Few boxes, kept 2 m off the road, so that the downward camera sees the road and
# the floor's mosaic (the optical flow's texture) only.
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
  dark_patch: {enabled: false, along_m: [0.0, 0.0]}
