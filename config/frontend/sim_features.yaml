# Frontend options for the simulator's feature mode (sim::FeatureCamera: exact landmark tracks with
# the sensor file's pixel noise, 0.5 px per coordinate in config/sensors/book.yaml). Only the book
# VO reads them. The RANSAC threshold is 6 sigma of that noise: a point's error in the current
# images also carries the previous frame's triangulation noise, and 1 px (tuned for KLT on images,
# ~0.05 px) rejects most good points. Keyframe reference: the tracks have no KLT drift, so aligning
# to the keyframe instead of chaining frame to frame removes the random walk of the chained pose.
# Measured on hover, 3 seeds (docs/frontend.md, "Settings per input").
frontend:
  vo:
    ransac_threshold_px: 3.0
    reference_mode: keyframe
