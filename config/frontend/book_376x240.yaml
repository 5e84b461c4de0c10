# Frontend options for the book's 376 x 240 stereo rig (config/rigs/book_uEye_stereo.yaml), the
# simulator's camera: the LK window and pyramid scaled with the image (11 px and 2 levels cover the
# same field of view as the defaults' 15 px and 3 levels at 752 x 480), and each track refined
# against its reference image (docs/frontend.md, step 6; measured on the simulator's hover and
# the V1_02 replay, docs/results/frontend.md). Every other key keeps its default
# (docs/frontend.md). Use: quadvio run --frontend-config config/frontend/book_376x240.yaml
frontend:
  tracker:
    lk_window_px: 11
    lk_pyramid_levels: 2
    reference_refine_max_px: 1.0    # px: refined against the image the track was born in
    reference_max_shift_px: 10.0    # px: moved further from its reference pixel, re-anchored
