#include "quadvio/sim/quadrotor.hpp"

#include <algorithm>
#include <cmath>

namespace quadvio::sim {

MotorConstants motorConstants(const VehicleParams& p, size_t i) {
  MotorConstants c;
  c.resistance_ohm = p.motor.resistance_ohm;
  c.inductance_H = p.motor.inductance_H;
  c.torque_constant_N_m_A =
      p.motor.torque_constant_N_m_A * (1.0 + p.motor.torque_constant_mismatch_pct[i] / 100.0);
  c.rotor_inertia_kg_m2 = p.motor.rotor_inertia_kg_m2;
  c.drag_coeff_N_m_s2 = p.torque_coeff;
  c.voltage_gain = 1.0 + p.esc.voltage_gain_mismatch_pct[i] / 100.0;
  return c;
}

BodyWrench rotorWrench(const VehicleParams& p, const RotorSpeeds& w, const Vec3& v_B,
                       const Vec3& omega_B, double thrust_scale) {
  BodyWrench out;
  const auto r = p.rotorPositions();
  for (size_t i = 0; i < 4; ++i) {
    const double f = thrust_scale * p.thrust_coeff * w[i] * w[i];
    const Vec3 F(0.0, 0.0, f);
    out.force_B_N += F;
    out.torque_B_Nm += r[i].cross(F);
    out.torque_B_Nm.z() += -VehicleParams::kSpin[i] * thrust_scale * p.torque_coeff * w[i] * w[i];
    out.thrust_N += f;
  }
  out.force_B_N -= p.linear_drag_N_s_m.cwiseProduct(v_B);
  out.torque_B_Nm -= p.angular_drag_N_m_s.cwiseProduct(omega_B);
  return out;
}

BodyWrench rotorWrench(const VehicleParams& p, const MotorStates& m, const Vec3& v_B,
                       const Vec3& omega_B, double thrust_scale) {
  BodyWrench out;
  const auto r = p.rotorPositions();
  double spin_momentum = 0.0;  // sum_i s_i w_i
  for (size_t i = 0; i < 4; ++i) {
    const double w = m[i].speed_rad_s;
    const double f = thrust_scale * p.thrust_coeff * w * w;
    const Vec3 F(0.0, 0.0, f);
    out.force_B_N += F;
    out.torque_B_Nm += r[i].cross(F);
    // The stator pushes back on the body with the motor's electromagnetic torque.
    out.torque_B_Nm.z() += -VehicleParams::kSpin[i] * m[i].shaft_torque_N_m;
    out.thrust_N += f;
    spin_momentum += VehicleParams::kSpin[i] * w;
  }
  // d/dt of the rotors' angular momentum h = J_r sum s_i w_i z_B, seen in the rotating body.
  out.torque_B_Nm -= omega_B.cross(Vec3(0.0, 0.0, p.motor.rotor_inertia_kg_m2 * spin_momentum));
  out.force_B_N -= p.linear_drag_N_s_m.cwiseProduct(v_B);
  out.torque_B_Nm -= p.angular_drag_N_m_s.cwiseProduct(omega_B);
  return out;
}

double steadySpeedAtVoltage(const MotorConstants& c, double V) {
  // k_m R w^2 + k_t^2 w - k_t V = 0 (k_e = k_t); the stable root, written without cancellation.
  const double a = c.drag_coeff_N_m_s2 * c.resistance_ohm;
  const double b = c.torque_constant_N_m_A * c.torque_constant_N_m_A;
  const double q = c.torque_constant_N_m_A * V;
  return 2.0 * q / (b + std::sqrt(b * b + 4.0 * a * q));
}

namespace {

double clampCommand(const VehicleParams& p, double w_cmd) {
  return std::clamp(w_cmd, p.min_rotor_speed_rad_s, p.max_rotor_speed_rad_s);
}

/// What the power stage delivers for a commanded voltage: duty in [0, 1] (a one-quadrant
/// bridge: it brakes by shorting, it cannot reverse), times the stage's gain and the bus.
double deliveredVoltage(const VehicleParams& p, const MotorConstants& c, double v_cmd,
                        bool* saturated_low, bool* saturated_high) {
  const double duty = v_cmd / p.esc.bus_voltage_V;
  *saturated_low = duty <= 0.0;
  *saturated_high = duty >= 1.0;
  return c.voltage_gain * std::clamp(duty, 0.0, 1.0) * p.esc.bus_voltage_V;
}

struct Deriv {
  double di = 0.0, dw = 0.0;
};

Deriv motorDeriv(const MotorConstants& c, double V, double i, double w) {
  const double k = c.torque_constant_N_m_A;
  return {(V - c.resistance_ohm * i - k * w) / c.inductance_H,
          (k * i - c.drag_coeff_N_m_s2 * w * std::abs(w)) / c.rotor_inertia_kg_m2};
}

}  // namespace

double openLoopVoltage(const VehicleParams& p, size_t i, double w_cmd) {
  bool lo = false, hi = false;
  return deliveredVoltage(p, motorConstants(p, i), p.nominalMotorVoltage(clampCommand(p, w_cmd)),
                          &lo, &hi);
}

void integrateMotor(const MotorConstants& c, double V, double h, MotorState* s) {
  const double i0 = s->current_A, w0 = s->speed_rad_s;
  const Deriv k1 = motorDeriv(c, V, i0, w0);
  const Deriv k2 = motorDeriv(c, V, i0 + 0.5 * h * k1.di, w0 + 0.5 * h * k1.dw);
  const Deriv k3 = motorDeriv(c, V, i0 + 0.5 * h * k2.di, w0 + 0.5 * h * k2.dw);
  const Deriv k4 = motorDeriv(c, V, i0 + h * k3.di, w0 + h * k3.dw);
  s->current_A = i0 + h / 6.0 * (k1.di + 2.0 * k2.di + 2.0 * k3.di + k4.di);
  s->speed_rad_s = w0 + h / 6.0 * (k1.dw + 2.0 * k2.dw + 2.0 * k3.dw + k4.dw);
  s->voltage_V = V;
}

double escCurrentLoop(const VehicleParams& p, const MotorConstants& c, double i_ref, double h,
                      MotorState* s) {
  // Back-EMF feed-forward with the nominal k_e and the measured speed (a sensorless ESC knows
  // it from the commutation period), PI on the armature current. With k_i / k_p = R / L the PI
  // cancels the winding's pole: i / i_ref = (k_p / L) / (s + k_p / L) for the nominal motor.
  const double e = i_ref - s->current_A;
  const double v_cmd = p.motor.torque_constant_N_m_A * s->speed_rad_s + p.esc.current_kp_V_A * e +
                       s->current_integral_V;
  bool lo = false, hi = false;
  const double V = deliveredVoltage(p, c, v_cmd, &lo, &hi);
  // Anti-windup: no integration that would push further into a saturated duty.
  if (!(hi && e > 0.0) && !(lo && e < 0.0)) s->current_integral_V += p.esc.current_ki_V_A_s * h * e;
  s->current_ref_A = i_ref;
  return V;
}

namespace {

/// One ESC period with speed equalisation: a first-order reference model of the command (time
/// constant motor_time_constant_s), torque feed-forward for it with the nominal constants, and
/// a speed PI that removes what the feed-forward misses (the mismatch), giving the current
/// reference; then the current loop.
double escSpeedLoop(const VehicleParams& p, const MotorConstants& c, double w_cmd, double h,
                    MotorState* s) {
  const double tau = p.motor_time_constant_s;
  const double a = tau > 0.0 ? 1.0 - std::exp(-h / tau) : 1.0;
  const double ref0 = s->reference_rad_s;
  const double ref1 = ref0 + a * (w_cmd - ref0);
  const double ref_mid = 0.5 * (ref0 + ref1);
  const double torque_ff =
      p.torque_coeff * ref_mid * ref_mid + p.motor.rotor_inertia_kg_m2 * (ref1 - ref0) / h;
  const double e = ref0 - s->speed_rad_s;
  const double i_max = p.esc.max_current_A;
  const double i_unclamped =
      torque_ff / p.motor.torque_constant_N_m_A + p.esc.speed_kp_A_s_rad * e + s->speed_integral_A;
  const double i_ref = std::clamp(i_unclamped, -i_max, i_max);
  if (!(i_unclamped >= i_max && e > 0.0) && !(i_unclamped <= -i_max && e < 0.0)) {
    s->speed_integral_A += p.esc.speed_ki_A_rad * h * e;
  }
  s->reference_rad_s = ref1;
  return escCurrentLoop(p, c, i_ref, h, s);
}

}  // namespace

MotorStates motorsAtSpeeds(const VehicleParams& p, const RotorSpeeds& w) {
  MotorStates m;
  for (size_t i = 0; i < 4; ++i) {
    const MotorConstants c = motorConstants(p, i);
    MotorState& s = m[i];
    s.speed_rad_s = w[i];
    s.reference_rad_s = w[i];
    s.current_A = c.drag_coeff_N_m_s2 * w[i] * w[i] / c.torque_constant_N_m_A;
    s.current_ref_A = s.current_A;
    s.shaft_torque_N_m = c.torque_constant_N_m_A * s.current_A;
    s.voltage_V = c.resistance_ohm * s.current_A + c.torque_constant_N_m_A * w[i];
    // The speed PI's integrator holds what the nominal feed-forward misses, the current PI's
    // the voltage beyond the nominal back-EMF (divided by the power stage's gain).
    s.speed_integral_A = s.current_A - p.torque_coeff * w[i] * w[i] / p.motor.torque_constant_N_m_A;
    s.current_integral_V = s.voltage_V / c.voltage_gain - p.motor.torque_constant_N_m_A * w[i];
  }
  return m;
}

void stepMotors(const VehicleParams& p, const RotorSpeeds& w_cmd, double dt_s, MotorStates* m) {
  const int n = std::max(1, static_cast<int>(std::ceil(dt_s * p.esc.loop_rate_hz - 1e-9)));
  const double h = dt_s / n;
  for (size_t i = 0; i < 4; ++i) {
    const MotorConstants c = motorConstants(p, i);
    MotorState& s = (*m)[i];
    const double cmd = clampCommand(p, w_cmd[i]);
    // Trapezoid over the sub-steps' end points: the mean shaft torque over dt.
    double current_sum = 0.5 * s.current_A;
    for (int k = 0; k < n; ++k) {
      const double V =
          p.esc.speed_equalisation ? escSpeedLoop(p, c, cmd, h, &s) : openLoopVoltage(p, i, cmd);
      integrateMotor(c, V, h, &s);
      current_sum += (k + 1 < n ? 1.0 : 0.5) * s.current_A;
    }
    s.shaft_torque_N_m = c.torque_constant_N_m_A * current_sum / n;
  }
}

RotorSpeeds speedsOf(const MotorStates& m) {
  return {m[0].speed_rad_s, m[1].speed_rad_s, m[2].speed_rad_s, m[3].speed_rad_s};
}

double batteryThrustScale(const VehicleParams& p, double t_s) {
  return std::max(0.5, 1.0 - p.battery_sag_per_min * t_s / 60.0);
}

}  // namespace quadvio::sim
