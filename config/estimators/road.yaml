# The road estimator (§6.3.3): the image-based state of the road laws (docs/estimators.md, "road");
# keys in docs/config.md; the defaults in code equal these values (tested).
estimator: road
road:
  centre_width_m: 1.52        # W of (6.114): border centre lines (1.6 m road less one 0.08 m border)
  rate_filter_tau_s: 0.1      # low-pass of d/dt(1/omega) (numerical differentiation, (6.128))
  hold_s: 0.3                 # no road for this long: lost (held as degraded before)
  flow_max_age_s: 0.2         # an older flow gives no rates
  use_degraded: true          # use one-border / no-barrier observations
  attitude_max_age_s: 0.1     # a range needs an attitude sample this recent
  ultrasonic:                 # the altimeter, held on while the road is lost (the book filters'
    enabled: true             # `inputs.ultrasonic` keys, docs/config.md; max_age_s: an older
    t_B_U_m: [0.0, 0.0, -0.05]  # height is not valid; the gate's altitude is the road's while
    floor_z_W_m: 0.0          # it is seen, else the last height)
    min_range_m: 0.15
    max_range_m: 4.0
    max_tilt_deg: 30.0
    max_innovation_m: 0.5
    relock_after_samples: 10
    relock_consistency_m: 0.1
    max_age_s: 0.2
