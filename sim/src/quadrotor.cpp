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

/// Motor integration over one ESC period of length h with the voltage held, for one motor:
/// the current exactly (the armature equation is linear in i with w held over the period),
/// i(h) = i_ss + (i0 - i_ss) e^(-h R / L), i_ss = (V - k_e w0) / R; the speed by one step with
/// the period's mean current and the drag at w0 (the mechanical lag, ~30 ms, is 600 periods).
/// The analytic equilibrium is an exact fixed point.
struct MotorIntegrator {
  MotorIntegrator(const MotorConstants& c, double h)
      : k_(c.torque_constant_N_m_A), k_m_(c.drag_coeff_N_m_s2) {
    const double x = h * c.resistance_ohm / c.inductance_H;
    decay_ = std::exp(-x);
    mean_ = -std::expm1(-x) / x;  // (1 - e^-x) / x, the mean of e^(-t R / L) over the period
    inv_r_ = 1.0 / c.resistance_ohm;
    h_inv_j_ = h / c.rotor_inertia_kg_m2;
  }
  void step(double V, MotorState* s) const {
    const double k = k_;
    const double w0 = s->speed_rad_s;
    const double i_ss = (V - k * w0) * inv_r_;
    const double di = s->current_A - i_ss;
    const double i_mean = i_ss + di * mean_;
    s->current_A = i_ss + di * decay_;
    s->speed_rad_s = w0 + h_inv_j_ * (k * i_mean - k_m_ * w0 * std::abs(w0));
    s->voltage_V = V;
    s->shaft_torque_N_m = k * i_mean;  // this period's; stepMotors averages over the step
  }
  double k_, k_m_, decay_ = 0.0, mean_ = 0.0, inv_r_ = 0.0, h_inv_j_ = 0.0;
};

}  // namespace

double openLoopVoltage(const VehicleParams& p, size_t i, double w_cmd) {
  // The duty the nominal motor needs for the command, through this ESC's power stage (a
  // one-quadrant bridge: duty in [0, 1]).
  const double duty = p.nominalMotorVoltage(clampCommand(p, w_cmd)) / p.esc.bus_voltage_V;
  return motorConstants(p, i).voltage_gain * std::clamp(duty, 0.0, 1.0) * p.esc.bus_voltage_V;
}

void integrateMotor(const MotorConstants& c, double V, double h, MotorState* s) {
  MotorIntegrator(c, h).step(V, s);
}

namespace {

/// The ESC's constants for one motor and period, copied out of VehicleParams once per step.
struct EscLaw {
  EscLaw(const VehicleParams& p, const MotorConstants& c, double h_s, double a_ref)
      : k_nom(p.motor.torque_constant_N_m_A),
        inv_k_nom(1.0 / p.motor.torque_constant_N_m_A),
        k_m(p.torque_coeff),
        j_over_h(p.motor.rotor_inertia_kg_m2 / h_s),
        kp_i(p.esc.current_kp_V_A),
        ki_i_h(p.esc.current_ki_V_A_s * h_s),
        kp_w(p.esc.speed_kp_A_s_rad),
        ki_w_h(p.esc.speed_ki_A_rad * h_s),
        i_max(p.esc.max_current_A),
        bus_V(p.esc.bus_voltage_V),
        inv_bus(1.0 / p.esc.bus_voltage_V),
        gain(c.voltage_gain),
        a(a_ref) {}
  double k_nom, inv_k_nom, k_m, j_over_h, kp_i, ki_i_h, kp_w, ki_w_h, i_max, bus_V, inv_bus, gain,
      a;

  /// The power stage: duty in [0, 1] (a one-quadrant bridge: it brakes by shorting, it cannot
  /// reverse), times its gain and the bus voltage.
  double deliver(double v_cmd, bool* low, bool* high) const {
    const double duty = v_cmd * inv_bus;
    *low = duty <= 0.0;
    *high = duty >= 1.0;
    return gain * std::clamp(duty, 0.0, 1.0) * bus_V;
  }

  /// Back-EMF feed-forward with the nominal k_e and the measured speed (a sensorless ESC knows
  /// it from the commutation period), PI on the armature current. With k_i / k_p = R / L the
  /// PI cancels the winding's pole: i / i_ref = (k_p / L) / (s + k_p / L), nominal motor.
  double currentLoop(double i_ref, MotorState* s) const {
    const double e = i_ref - s->current_A;
    const double v_cmd = k_nom * s->speed_rad_s + kp_i * e + s->current_integral_V;
    bool lo = false, hi = false;
    const double V = deliver(v_cmd, &lo, &hi);
    // Anti-windup: no integration that would push further into a saturated duty.
    if (!(hi && e > 0.0) && !(lo && e < 0.0)) s->current_integral_V += ki_i_h * e;
    s->current_ref_A = i_ref;
    return V;
  }

  /// With speed equalisation: a first-order reference model of the command (time constant
  /// motor_time_constant_s, a = 1 - exp(-h / tau)), the torque feed-forward for it with the
  /// nominal constants, and a speed PI that removes what the feed-forward misses (the
  /// mismatch), giving the current reference; then the current loop.
  double speedLoop(double w_cmd, MotorState* s) const {
    const double ref0 = s->reference_rad_s;
    const double ref1 = ref0 + a * (w_cmd - ref0);
    const double ref_mid = 0.5 * (ref0 + ref1);
    const double torque_ff = k_m * ref_mid * ref_mid + j_over_h * (ref1 - ref0);
    const double e = ref0 - s->speed_rad_s;
    const double i_unclamped = torque_ff * inv_k_nom + kp_w * e + s->speed_integral_A;
    const double i_ref = std::clamp(i_unclamped, -i_max, i_max);
    if (!(i_unclamped >= i_max && e > 0.0) && !(i_unclamped <= -i_max && e < 0.0)) {
      s->speed_integral_A += ki_w_h * e;
    }
    s->reference_rad_s = ref1;
    return currentLoop(i_ref, s);
  }
};

}  // namespace

double escCurrentLoop(const VehicleParams& p, const MotorConstants& c, double i_ref, double h,
                      MotorState* s) {
  return EscLaw(p, c, h, 1.0).currentLoop(i_ref, s);
}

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
  const double tau = p.motor_time_constant_s;
  const double a = tau > 0.0 ? -std::expm1(-h / tau) : 1.0;
  const bool loop = p.esc.speed_equalisation;
  const std::array<MotorConstants, 4> c{motorConstants(p, 0), motorConstants(p, 1),
                                        motorConstants(p, 2), motorConstants(p, 3)};
  const std::array<MotorIntegrator, 4> motor{MotorIntegrator(c[0], h), MotorIntegrator(c[1], h),
                                             MotorIntegrator(c[2], h), MotorIntegrator(c[3], h)};
  const std::array<EscLaw, 4> esc{EscLaw(p, c[0], h, a), EscLaw(p, c[1], h, a),
                                  EscLaw(p, c[2], h, a), EscLaw(p, c[3], h, a)};
  std::array<double, 4> cmd{}, v_open{}, torque_sum{};
  for (size_t i = 0; i < 4; ++i) {
    cmd[i] = clampCommand(p, w_cmd[i]);
    v_open[i] = loop ? 0.0 : openLoopVoltage(p, i, cmd[i]);
  }
  // Local copies, the four motors interleaved in the inner loop: their dependency chains are
  // independent, so the processor overlaps them.
  MotorStates s = *m;
  for (int k = 0; k < n; ++k) {
    for (size_t i = 0; i < 4; ++i) {
      motor[i].step(loop ? esc[i].speedLoop(cmd[i], &s[i]) : v_open[i], &s[i]);
      torque_sum[i] += s[i].shaft_torque_N_m;
    }
  }
  for (size_t i = 0; i < 4; ++i) s[i].shaft_torque_N_m = torque_sum[i] / n;  // what the body feels
  *m = s;
}

RotorSpeeds speedsOf(const MotorStates& m) {
  return {m[0].speed_rad_s, m[1].speed_rad_s, m[2].speed_rad_s, m[3].speed_rad_s};
}

double batteryThrustScale(const VehicleParams& p, double t_s) {
  return std::max(0.5, 1.0 - p.battery_sag_per_min * t_s / 60.0);
}

}  // namespace quadvio::sim
