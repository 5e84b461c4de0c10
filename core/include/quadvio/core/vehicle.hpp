#pragma once
// Physical parameters of the quad-rotor, shared by the simulator (sim/) and the controllers
// (control/), read from config/vehicles/*.yaml (keys and units in docs/config.md).
//
// Rotor numbering and spin, used by sim/ and control/ alike (X configuration, arms at 45 deg from
// the body axes, x_B forward, y_B left, z_B up):
//   0 front-left (+x, +y), 1 front-right (+x, -y), 2 rear-right (-x, -y), 3 rear-left (-x, +y);
//   spin s = +1, -1, +1, -1, where s = +1 turns counter-clockwise seen from above, so its reaction
//   torque on the body is -s k_m w^2 about z_B.
#include <array>
#include <string>

#include "quadvio/core/constants.hpp"
#include "quadvio/core/geometry.hpp"

namespace quadvio {

/// One brushless DC motor per rotor, seen as the equivalent DC machine (docs/sim.md, "Motors and
/// ESCs"): L di/dt = V - R i - k_e w, J_r dw/dt = k_t i - k_m w^2, with k_e = k_t in SI units.
struct MotorParams {
  double resistance_ohm = 0.0;         ///< R, armature resistance
  double inductance_H = 0.0;           ///< L, armature inductance
  double torque_constant_N_m_A = 0.0;  ///< k_t [N m/A] = back-EMF constant k_e [V s/rad]
  double rotor_inertia_kg_m2 = 0.0;    ///< J_r, rotor bell and propeller about the spin axis
  /// Per rotor: k_t,i = k_t (1 + pct/100) (and k_e,i with it: the same magnet flux).
  std::array<double, 4> torque_constant_mismatch_pct{{0.0, 0.0, 0.0, 0.0}};
};

/// The speed controller (ESC) of each motor. Loop off: the open-loop ESC of low-cost quad-rotors,
/// a voltage (PWM duty) proportional to the command, calibrated on the nominal motor. Loop on:
/// the internal loop of §4.6, armature-current feedback inside a speed loop, so that every motor
/// turns at the commanded speed whatever its mismatch.
struct EscParams {
  double bus_voltage_V = 0.0;       ///< battery voltage at full duty
  double loop_rate_hz = 0.0;        ///< ESC control period (PWM update), also the motor's sub-step
  bool speed_equalisation = false;  ///< §4.6 current + speed loop on
  double current_kp_V_A = 0.0;      ///< current PI, proportional
  double current_ki_V_A_s = 0.0;    ///< current PI, integral
  double speed_kp_A_s_rad = 0.0;    ///< speed PI, proportional
  double speed_ki_A_rad = 0.0;      ///< speed PI, integral
  double max_current_A = 0.0;       ///< limit of the current reference (both signs)
  /// Per rotor: the power stage delivers (1 + pct/100) of the duty times the bus voltage.
  std::array<double, 4> voltage_gain_mismatch_pct{{0.0, 0.0, 0.0, 0.0}};
};

struct VehicleParams {
  double mass_kg = 0.0;
  Vec3 inertia_kg_m2 = Vec3::Zero();  ///< principal moments about x_B, y_B, z_B
  double arm_length_m = 0.0;          ///< rotor centre to the centre of mass
  double thrust_coeff = 0.0;          ///< k_f [N / (rad/s)^2]
  double torque_coeff = 0.0;          ///< k_m [N m / (rad/s)^2], the rotor's drag torque
  /// Time constant of the first-order speed response the ESC's speed loop imposes (its reference
  /// model); the motor lag the controllers are designed for. With the loop off the motor's own
  /// lag applies (openLoopTimeConstant(), docs/sim.md).
  double motor_time_constant_s = 0.0;
  double min_rotor_speed_rad_s = 0.0;
  double max_rotor_speed_rad_s = 0.0;
  Vec3 linear_drag_N_s_m = Vec3::Zero();   ///< body-frame drag force -D v_B
  Vec3 angular_drag_N_m_s = Vec3::Zero();  ///< body-frame drag torque -D_w omega_B
  Vec3 collision_half_extents_m = Vec3::Zero();
  double battery_sag_per_min = 0.0;  ///< fraction of thrust lost per minute of flight (§6.4)
  MotorParams motor;
  EscParams esc;

  /// Rotor positions in B, in the numbering above.
  std::array<Vec3, 4> rotorPositions() const;
  static constexpr std::array<double, 4> kSpin{{1.0, -1.0, 1.0, -1.0}};
  double hoverRotorSpeed(double gravity_m_s2 = kGravity_m_s2) const;
  /// Armature voltage that holds the nominal motor at speed w: k_e w + R k_m w^2 / k_t.
  double nominalMotorVoltage(double w_rad_s) const;
  /// Small-signal time constant of the nominal motor at speed w under a constant voltage (the
  /// open-loop ESC), electrical lag neglected: J_r / (k_t k_e / R + 2 k_m w).
  double openLoopTimeConstant(double w_rad_s) const;
};

/// Reads a vehicle YAML file. Throws ConfigError naming file, line and key.
VehicleParams loadVehicleParams(const std::string& path);

}  // namespace quadvio
