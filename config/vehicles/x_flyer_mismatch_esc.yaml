# x_flyer.yaml with a few % of motor and ESC mismatch and the §4.6 ESC loop on
# (speed_equalisation). Every other key equals x_flyer.yaml (tested in tests/sim/test_motors.cpp).
# The book's "Improved X-Flyer" (§7.1.2-7.1.3): 945 g airframe plus the stereo bench, IMU and
# on-board computer (about 400 g). The book gives no inertia or rotor coefficients; these are
# plausible values for a 1.35 kg quad-rotor with 25 cm arms (docs/sim.md explains the choice).
name: improved_x_flyer_mismatch_esc
mass_kg: 1.35
inertia_kg_m2: [0.0150, 0.0150, 0.0270]
arm_length_m: 0.25
thrust_coeff: 2.2e-5          # N/(rad/s)^2: hover at ~388 rad/s
torque_coeff: 3.5e-7          # N m/(rad/s)^2 (k_m / k_f = 0.016 m)
motor_time_constant_s: 0.03   # speed response the ESC's speed loop imposes (its reference model)
min_rotor_speed_rad_s: 100.0
max_rotor_speed_rad_s: 700.0  # max thrust 43 N, 3.3 x weight
linear_drag_N_s_m: [0.25, 0.25, 0.35]
angular_drag_N_m_s: [0.002, 0.002, 0.003]
collision_half_extents_m: [0.30, 0.30, 0.08]
battery_sag_per_min: 0.0      # e.g. 0.01: thrust falls 1% per minute (§6.4)
# One brushless DC motor per rotor (docs/sim.md, "Motors and ESCs"): a 920 rpm/V outrunner on 3S,
# 10-inch propeller. Hover: 5.1 A, 4.5 V (41 % duty); top speed: 16.5 A, 8.9 V. J_r makes the
# motor's own (open-loop) speed lag 30 ms at hover, the same as motor_time_constant_s.
motor:
  resistance_ohm: 0.10
  inductance_H: 4.0e-5
  torque_constant_N_m_A: 0.0104   # = k_e in V s/rad (920 rpm/V)
  rotor_inertia_kg_m2: 4.0e-5
  torque_constant_mismatch_pct: [-1.0, 0.5, 1.0, -0.5]
# The speed controllers. speed_equalisation: the §4.6 loop (armature-current PI inside a speed PI);
# false: open-loop ESCs, voltage proportional to the command (calibrated on the nominal motor).
esc:
  bus_voltage_V: 11.1
  loop_rate_hz: 20000
  speed_equalisation: true
  current_kp_V_A: 0.0754          # L * 2 pi 300 Hz: current loop 300 Hz, first order
  current_ki_V_A_s: 188.5         # R * 2 pi 300 Hz (cancels the L/R pole)
  speed_kp_A_s_rad: 0.604         # J_r w_s / k_t, w_s = 2 pi 25 Hz
  speed_ki_A_rad: 23.7            # speed_kp w_s / 4: error poles double at w_s / 2
  max_current_A: 30.0
  voltage_gain_mismatch_pct: [1.5, -1.0, 0.5, -1.0]
