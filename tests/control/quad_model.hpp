#pragma once
// A rigid-body 6-DOF quad-rotor for the control tests, independent of sim/ (Bullet): VehicleParams
// dynamics with first-order motor lag, body-frame linear and angular drag, RK4 at a fixed step.
#include <algorithm>
#include <array>
#include <cmath>

#include "quadvio/core/geometry.hpp"
#include "quadvio/core/state.hpp"
#include "quadvio/core/vehicle.hpp"

namespace quadvio::test {

struct QuadState {
  Vec3 p_W = Vec3::Zero();
  Vec3 v_W = Vec3::Zero();
  Quat q_W_B = Quat::Identity();
  Vec3 omega_B = Vec3::Zero();
  Eigen::Vector4d rotor_rad_s = Eigen::Vector4d::Zero();
};

class QuadModel {
 public:
  explicit QuadModel(const VehicleParams& v, double gravity = 9.81) : v_(v), g_(gravity) {}

  /// Integrates `dt_s` with the rotor commands held (zero-order hold), RK4.
  void step(QuadState* x, const std::array<double, 4>& cmd_rad_s, double dt_s) const {
    Eigen::Vector4d cmd;
    for (int i = 0; i < 4; ++i) {
      cmd[i] = std::clamp(cmd_rad_s[static_cast<size_t>(i)], v_.min_rotor_speed_rad_s,
                          v_.max_rotor_speed_rad_s);
    }
    const Deriv k1 = deriv(*x, cmd);
    const Deriv k2 = deriv(add(*x, k1, 0.5 * dt_s), cmd);
    const Deriv k3 = deriv(add(*x, k2, 0.5 * dt_s), cmd);
    const Deriv k4 = deriv(add(*x, k3, dt_s), cmd);
    Deriv sum;
    sum.p = k1.p + 2 * k2.p + 2 * k3.p + k4.p;
    sum.v = k1.v + 2 * k2.v + 2 * k3.v + k4.v;
    sum.q = k1.q + 2 * k2.q + 2 * k3.q + k4.q;
    sum.w = k1.w + 2 * k2.w + 2 * k3.w + k4.w;
    sum.r = k1.r + 2 * k2.r + 2 * k3.r + k4.r;
    *x = add(*x, sum, dt_s / 6.0);
  }

  /// Thrust [N] and body torque [N m] of the rotors at speeds w.
  void wrench(const Eigen::Vector4d& w, double* thrust, Vec3* torque) const {
    const auto r = v_.rotorPositions();
    *thrust = 0.0;
    *torque = Vec3::Zero();
    for (size_t i = 0; i < 4; ++i) {
      const double w2 = w[static_cast<int>(i)] * w[static_cast<int>(i)];
      const double f = v_.thrust_coeff * w2;
      *thrust += f;
      *torque += r[i].cross(Vec3(0, 0, f));
      torque->z() += -VehicleParams::kSpin[i] * v_.torque_coeff * w2;
    }
  }

  static StateEstimate truth(Timestamp t_ns, const QuadState& x) {
    StateEstimate e;
    e.t_ns = t_ns;
    e.T_W_B = SE3(x.q_W_B, x.p_W);
    e.v_W_m_s = x.v_W;
    e.omega_B_rad_s = x.omega_B;
    e.status = StateEstimate::Status::kTracking;
    return e;
  }

 private:
  struct Deriv {
    Vec3 p = Vec3::Zero(), v = Vec3::Zero(), w = Vec3::Zero();
    Eigen::Vector4d q = Eigen::Vector4d::Zero();  // (x, y, z, w) coefficients
    Eigen::Vector4d r = Eigen::Vector4d::Zero();
  };

  static QuadState add(const QuadState& x, const Deriv& d, double h) {
    QuadState y = x;
    y.p_W += h * d.p;
    y.v_W += h * d.v;
    y.q_W_B.coeffs() += h * d.q;
    y.q_W_B.normalize();
    y.omega_B += h * d.w;
    y.rotor_rad_s += h * d.r;
    return y;
  }

  Deriv deriv(const QuadState& x, const Eigen::Vector4d& cmd) const {
    Deriv d;
    double thrust = 0.0;
    Vec3 tau;
    wrench(x.rotor_rad_s, &thrust, &tau);
    const Mat3 R = x.q_W_B.toRotationMatrix();
    const Vec3 v_B = R.transpose() * x.v_W;
    const Vec3 f_B = Vec3(0, 0, thrust) - v_.linear_drag_N_s_m.cwiseProduct(v_B);
    d.p = x.v_W;
    d.v = R * f_B / v_.mass_kg - Vec3(0, 0, g_);
    const Quat omega_q(0.0, x.omega_B.x(), x.omega_B.y(), x.omega_B.z());
    d.q = 0.5 * (x.q_W_B * omega_q).coeffs();
    const Vec3 J = v_.inertia_kg_m2;
    const Vec3 Jw = J.cwiseProduct(x.omega_B);
    d.w = (tau - x.omega_B.cross(Jw) - v_.angular_drag_N_m_s.cwiseProduct(x.omega_B))
              .cwiseQuotient(J);
    d.r = (cmd - x.rotor_rad_s) / std::max(v_.motor_time_constant_s, 1e-4);
    return d;
  }

  VehicleParams v_;
  double g_;
};

}  // namespace quadvio::test
