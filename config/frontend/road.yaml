# The road detector of §6.3.3.1-6.3.3.2 (frontend::RoadDetectorOptions; keys in docs/config.md,
# method in docs/frontend.md "Road"). Every key is optional; these values are the code's defaults
# (tested). The ratios are the simulated road's (config/scenes/road.yaml, sim::RoadPattern):
# K_r / (W - K_r) = 0.08 / 1.52 and K_b / (W - K_r) = 0.1 / 1.52.
road_detector:
  tau_r: 60                 # red: R - max(G, B) > tau_r (gray levels)
  tau_b: 60                 # blue: B - max(R, G) > tau_b
  gaussian_sigma_px: 1.0    # Gaussian filter of the masks (full-resolution px)
  downsample: 2             # segmentation and Hough at half resolution
  hough_votes: 60           # Hough accumulator threshold (edge pixels of the reduced image)
  hough_theta_deg: 1.0
  max_angle_deg: 60.0       # the road at most this far from the image's vertical
  parallel_deg: 4.0
  merge_px: 3.0
  border_ratio: 0.0526
  barrier_ratio: 0.0658
  ratio_tolerance: 0.6
  min_omega_px: 80.0
