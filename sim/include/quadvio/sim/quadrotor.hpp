#pragma once
// Rotor, motor and airframe model of the X-configuration quad-rotor (core/vehicle.hpp numbering):
// the pure maths from motor commands to the body wrench, kept apart from Bullet so it can be
// tested alone (docs/sim.md, "Motors and ESCs").
//   Motor i (brushless DC, the equivalent DC machine), speed w_i, armature current i_i:
//     L di/dt = V - R i - k_e,i w,   J_r dw/dt = k_t,i i - k_m w^2,   k_e,i = k_t,i (SI);
//   rotor i at r_i: thrust f_i = k_f w_i^2 along +z_B; the stator's reaction on the body
//   -s_i k_t,i i_i about z_B (= -s_i k_m w_i^2 at constant speed); the spinning rotors'
//   gyroscopic torque -omega_B x (J_r sum_i s_i w_i z_B); drag: F_B = -D v_B, tau_B = -D_w omega_B.
//   ESC i: open loop, V = (1 + delta_i) V_bus d with the duty d = V_nom(w_cmd) / V_bus; with
//   speed equalisation (§4.6), a speed PI around an armature-current PI.
#include <array>

#include "quadvio/core/geometry.hpp"
#include "quadvio/core/vehicle.hpp"

namespace quadvio::sim {

using RotorSpeeds = std::array<double, 4>;  ///< rad/s, VehicleParams order

/// One motor with its rotor and its ESC.
struct MotorState {
  double speed_rad_s = 0.0;       ///< w, rotor speed
  double current_A = 0.0;         ///< i, armature current
  double voltage_V = 0.0;         ///< applied over the last ESC period
  double shaft_torque_N_m = 0.0;  ///< k_t,i i, mean over the last step (the body feels -s_i of it)
  // The ESC's own state (speed equalisation on).
  double reference_rad_s = 0.0;     ///< the speed reference model's output
  double current_ref_A = 0.0;       ///< the current loop's reference, last ESC period
  double speed_integral_A = 0.0;    ///< speed PI integrator
  double current_integral_V = 0.0;  ///< current PI integrator
};
using MotorStates = std::array<MotorState, 4>;

/// Constants of motor i with its mismatch applied.
struct MotorConstants {
  double resistance_ohm = 0.0;
  double inductance_H = 0.0;
  double torque_constant_N_m_A = 0.0;  ///< k_t,i = k_e,i
  double rotor_inertia_kg_m2 = 0.0;
  double drag_coeff_N_m_s2 = 0.0;  ///< k_m, the rotor's aerodynamic drag torque k_m w^2
  double voltage_gain = 1.0;       ///< 1 + the ESC's voltage gain mismatch
};
MotorConstants motorConstants(const VehicleParams& p, size_t i);

struct BodyWrench {
  Vec3 force_B_N = Vec3::Zero();
  Vec3 torque_B_Nm = Vec3::Zero();
  double thrust_N = 0.0;  ///< sum of rotor thrusts (before drag)
};

/// The steady-state wrench of rotors turning at constant speeds w (shaft torque = drag torque,
/// no gyroscopic term): the allocation the mixer assumes. `thrust_scale` models battery sag.
BodyWrench rotorWrench(const VehicleParams& p, const RotorSpeeds& w, const Vec3& v_B_m_s,
                       const Vec3& omega_B_rad_s, double thrust_scale = 1.0);
/// The wrench the simulator applies: thrusts from the speeds, yaw reaction from the motors'
/// shaft torques, the rotors' gyroscopic torque, drag; `thrust_scale` scales the thrusts only.
BodyWrench rotorWrench(const VehicleParams& p, const MotorStates& m, const Vec3& v_B_m_s,
                       const Vec3& omega_B_rad_s, double thrust_scale = 1.0);

/// Motors in equilibrium at speeds w: current k_m w^2 / k_t,i, the ESC's reference and
/// integrators consistent with a command equal to w (exact for the loop on; for the open-loop
/// ESC a mismatched motor then moves to its own speed).
MotorStates motorsAtSpeeds(const VehicleParams& p, const RotorSpeeds& w);

/// Advances motors and ESCs by dt_s with the speed commands held (clamped to the rotor's speed
/// range first), in ceil(dt * esc.loop_rate_hz) ESC periods; each period the ESC sets the
/// voltage and the motor is integrated with it (integrateMotor).
void stepMotors(const VehicleParams& p, const RotorSpeeds& w_cmd, double dt_s, MotorStates* m);
RotorSpeeds speedsOf(const MotorStates& m);

/// The ESC's current loop for one period: the commanded armature voltage for the reference
/// i_ref (back-EMF feed-forward k_e w + PI on i_ref - i); updates the integrator; the voltage is
/// what the power stage delivers (duty clamped to [0, 1], times the gain and V_bus).
double escCurrentLoop(const VehicleParams& p, const MotorConstants& c, double i_ref_A,
                      double period_s, MotorState* s);
/// Integrates the motor over h_s with the voltage held: the current exactly with the speed held
/// (i -> i_ss = (V - k_e w) / R with time constant L / R), then the speed by one step with the
/// period's mean current (h_s must be small against the mechanical lag, ~30 ms; the ESC period
/// is 50 us). The equilibrium k_t i = k_m w^2, V = R i + k_e w is an exact fixed point.
void integrateMotor(const MotorConstants& c, double voltage_V, double h_s, MotorState* s);
/// Steady speed of a motor with constant applied voltage V: the positive root of
/// k_m R w^2 + k_t k_e w - k_t V = 0.
double steadySpeedAtVoltage(const MotorConstants& c, double voltage_V);
/// The voltage the open-loop ESC of motor i applies for the (clamped) command w_cmd.
double openLoopVoltage(const VehicleParams& p, size_t i, double w_cmd_rad_s);

/// Thrust scale after `t_s` seconds of flight with the vehicle's battery sag (§6.4).
double batteryThrustScale(const VehicleParams& p, double t_s);

}  // namespace quadvio::sim
