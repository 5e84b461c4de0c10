# The road estimator (§6.3.3): the image-based state of the road laws (docs/estimators.md, "road");
# keys in docs/config.md; the defaults in code equal these values (tested).
estimator: road
road:
  centre_width_m: 1.52        # W of (6.114): border centre lines (1.6 m road less one 0.08 m border)
  rate_filter_tau_s: 0.1      # low-pass of d/dt(1/omega) (numerical differentiation, (6.128))
  hold_s: 0.3                 # no road for this long: lost (held as degraded before)
  flow_max_age_s: 0.2         # an older flow gives no rates
  use_degraded: true          # use one-border / no-barrier observations
