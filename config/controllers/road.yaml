# The vision-based road laws of §6.3.4 (control::RoadLawParams; keys in docs/config.md, maths and
# stability conditions in docs/control.md "Road following"). Every key required; the values are
# the code's defaults (tested). Gains are ours (SI-equivalent at the flight altitude, the camera
# 2.32 m above the road: f / z = 615.3 / 2.32 = 265 px/m); the book gives none for §6.3.
road_controller:
  attitude_hz: 500
  altitude:                   # (6.128) with (6.131) corrected: k1^omega = kp / K_im
    kp_1_s2: 4.0              # k_p^z = (2 rad/s)^2
    kd_1_s: 3.6               # k_d^z = 2 * 0.9 * 2 rad/s
    max_acc_m_s2: 3.0         # |-k1^w (1/w - 1/w_ref) - k2^w d(1/w)/dt| clipped
  yaw:                        # (6.132) on the road's angle
    k1_1_s2: 16.0
    k2_1_s: 8.0
  longitudinal:               # (6.136)-(6.138): theta_ref = -k1 (V - V_ref), V in px/s
    k1_rad_s_px: 7.4e-4       # k1 f/z = 0.196 rad s/m (pd.yaml's k_vx)
    ki_rad_px: 5.5e-4         # ours (not in (6.136)): ki f/z = 0.146 rad/m on the flow-integrated
                              # distance (pd.yaml's k_px): no steady speed error, no hover drift
    kii_rad_px_s: 1.4e-4      # ours: kii f/z = 0.037 rad/(m s) on the integral of that distance,
                              # a quarter of ki (corner 0.25 rad/s): takes up a standing force
    pitch: {kp_1_s2: 144.0, kv_1_s: 16.8}
  lateral:                    # (6.143)-(6.145): phi_ref = -k2 varsigma' - k1 varsigma
    k1_rad_px: 5.5e-4         # k1 f/z = 0.146 rad/m (pd.yaml's k_py 0.147)
    k2_rad_s_px: 7.4e-4       # k2 f/z = 0.196 rad s/m (pd.yaml's k_vy)
    ki_rad_px_s: 1.4e-4       # ours: ki f/z = 0.037 rad/(m s) on int varsigma dt, a quarter of k1
    roll: {kp_1_s2: 144.0, kv_1_s: 16.8}
  max_tilt_deg: 10.0
  max_integral_tilt_deg: 3.0  # each integral's tilt clipped (anti-windup)
