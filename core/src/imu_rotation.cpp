#include "quadvio/core/imu_rotation.hpp"

#include <algorithm>

namespace quadvio {

std::optional<Quat> gyroRotationBetween(const std::vector<ImuSample>& samples, Timestamp t0_ns,
                                        Timestamp t1_ns, const Vec3& gyro_bias_rad_s) {
  if (t1_ns < t0_ns || samples.size() < 2 || samples.front().t_ns > t0_ns ||
      samples.back().t_ns < t1_ns) {
    return std::nullopt;
  }
  if (t1_ns == t0_ns) return Quat::Identity();
  using It = std::vector<ImuSample>::const_iterator;
  // First sample after t0 (exists: the last one is at or after t1 > t0).
  It it = std::upper_bound(samples.begin(), samples.end(), t0_ns,
                           [](Timestamp t, const ImuSample& s) { return t < s.t_ns; });
  // The bias-free rate at t, between the sample before `after` and `after`.
  const auto rateAt = [&](Timestamp t, It after) {
    const ImuSample& a = *(after - 1);
    const ImuSample& b = *after;
    const double u = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
    return Vec3((1.0 - u) * a.gyro_rad_s + u * b.gyro_rad_s - gyro_bias_rad_s);
  };
  Quat q = Quat::Identity();
  Timestamp t = t0_ns;
  Vec3 w = rateAt(t0_ns, it);
  for (; it != samples.end() && t < t1_ns; ++it) {
    const Timestamp tn = std::min(it->t_ns, t1_ns);
    const Vec3 wn = it->t_ns <= t1_ns ? Vec3(it->gyro_rad_s - gyro_bias_rad_s) : rateAt(t1_ns, it);
    q = (q * expSO3(0.5 * (w + wn) * toSeconds(tn - t))).normalized();
    t = tn;
    w = wn;
  }
  return q;
}

}  // namespace quadvio
