# The downward camera's frontend (book §5.3 optical flow, §6.1.3 landing pad): read by
# frontend::LandingPadTrackerOptions::loadFile. Every key is documented in docs/config.md; the
# defaults in code equal these values (tests/frontend/test_landing_pad.cpp compares them).
down_camera:
  flow:                        # frontend::OpticalFlowOptions (§5.3, (6.4)-(6.8))
    zone_width_fraction: 0.7   # tracking zone, fraction of the image width (centred on the pad)
    zone_height_fraction: 0.7  # ... and of its height
    max_features: 120          # Shi-Tomasi features kept in the zone
    quality_level: 0.01        # relative to the best corner (goodFeaturesToTrack)
    min_distance_px: 12.0      # between two features
    block_size: 5              # px, Shi-Tomasi window
    min_corner_eigenvalue: 4.0 # (grey level / px)^2, absolute floor (black / flat frames)
    lk_window_px: 21           # LK window side
    lk_pyramid_levels: 3       # pyramid levels above the full image
    lk_max_iterations: 20      # per level
    lk_epsilon_px: 0.01        # LK convergence
    lk_min_eigenvalue: 0.001   # §5.3.1 test on A^T W^2 A per feature (OpenCV minEigThreshold)
    lk_max_residual: 20.0      # photometric check: LK patch residual at most this, grey levels
    outlier_mad_factor: 3.0    # outlier: residual > factor * 1.4826 * MAD ...
    outlier_floor_px: 0.5      # ... and > this, px
    outlier_max_px: 2.0        # ... the threshold capped at this, px
    min_inliers: 8             # fewer: lost
    min_inliers_ok: 25         # fewer: degraded
    min_fit_eigenvalue: 0.002  # smallest eigenvalue of the fit's J^T J / n; below: degraded
    flow_noise_floor_px: 0.05  # floor of the flow noise in the pseudo-speed covariance, px
    compensate_rotation: true  # remove the rotational flow (5.43) with the gyro
  pad:                         # frontend::PadDetectorOptions (§6.1.3.1)
    # circles 1..4 in the pad frame (origin at the pad's centre, x along u, z up), m: the
    # simulator's sim::defaultLandingPad(); radii in the book's order (smallest first)
    circle_centres_m: [[-0.25, 0.17], [0.25, 0.17], [-0.25, -0.17], [0.25, -0.17]]
    circle_radii_m: [0.05, 0.06, 0.07, 0.08]
    min_radius_px: 4.0         # smaller blobs are not candidates
    max_radius_px: 200.0       # larger ones neither
    min_contrast: 40.0         # grey levels between a blob and the ring round it
    ellipse_tolerance: 0.12    # outline points on the fitted ellipse within 1 +- this (normalised)
    max_candidates: 12         # the largest candidates combined four by four
    parallelism_epsilon: 0.15  # (6.3): |sin| of the angle between opposite sides
    radius_ratio_tolerance: 0.12  # radius / mean radius vs the pattern's, relative
    pose_method: homography    # homography (the book, (6.1)) | ippe (solvePnP reference)
    correct_centroid_bias: true  # correct the ellipse-centre vs projected-centre offset
    centroid_sigma_px: 0.01    # centroid noise per coordinate (measured on rendered frames), px
  tracker:
    max_prediction_s: 1.0      # §6.1.3.3: prediction by the flow at most this long, s
