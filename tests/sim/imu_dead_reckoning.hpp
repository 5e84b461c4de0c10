#pragma once
// Dead reckoning of noise-free point IMU samples by the midpoint rule, as the sliding window's
// preintegration integrates (docs/backend.md): over [t_k, t_k+1], w = (w_k + w_k+1) / 2,
// R+ = R Exp(w dt), a = (R f_k + R+ f_k+1) / 2 + g, p+ = p + v dt + a dt^2 / 2, v+ = v + a dt.
#include <vector>

#include "quadvio/core/geometry.hpp"
#include "quadvio/core/measurements.hpp"

namespace quadvio::test {

struct DeadReckoned {
  Quat q_W_B = Quat::Identity();
  Vec3 v_W_m_s = Vec3::Zero();
  Vec3 p_W_m = Vec3::Zero();
};

/// From the state at samples[first].t_ns to the state at samples[last].t_ns.
inline DeadReckoned deadReckonMidpoint(const std::vector<ImuSample>& samples, size_t first,
                                       size_t last, const DeadReckoned& start,
                                       double gravity_m_s2 = 9.81) {
  DeadReckoned s = start;
  const Vec3 g(0.0, 0.0, -gravity_m_s2);
  for (size_t k = first; k < last; ++k) {
    const ImuSample& a = samples[k];
    const ImuSample& b = samples[k + 1];
    const double dt = toSeconds(b.t_ns - a.t_ns);
    const Quat q1 = (s.q_W_B * expSO3(0.5 * (a.gyro_rad_s + b.gyro_rad_s) * dt)).normalized();
    const Vec3 acc = 0.5 * (s.q_W_B * a.accel_m_s2 + q1 * b.accel_m_s2) + g;
    s.p_W_m += s.v_W_m_s * dt + 0.5 * acc * dt * dt;
    s.v_W_m_s += acc * dt;
    s.q_W_B = q1;
  }
  return s;
}

}  // namespace quadvio::test
