#include "quadvio/backend/window/imu_buffer.hpp"

#include <algorithm>
#include <cmath>

namespace quadvio::backend::window {

std::optional<VibrationDensities> vibrationDensities(const std::vector<ImuSample>& imu,
                                                     Timestamp t0_ns, Timestamp t1_ns) {
  Vec3 g_sq = Vec3::Zero(), a_sq = Vec3::Zero();
  int n = 0;
  const ImuSample* prev = nullptr;
  Timestamp first = t1_ns, last = t0_ns;
  for (const auto& s : imu) {
    if (s.t_ns < t0_ns || s.t_ns > t1_ns) continue;
    if (prev != nullptr) {
      g_sq += (s.gyro_rad_s - prev->gyro_rad_s).cwiseAbs2();
      a_sq += (s.accel_m_s2 - prev->accel_m_s2).cwiseAbs2();
      ++n;
    }
    prev = &s;
    first = std::min(first, s.t_ns);
    last = std::max(last, s.t_ns);
  }
  if (n < 9) return std::nullopt;
  const double period_s = toSeconds(last - first) / n;
  VibrationDensities d;
  d.gyro = std::sqrt(g_sq.maxCoeff() / (2.0 * n) * period_s);
  d.accel = std::sqrt(a_sq.maxCoeff() / (2.0 * n) * period_s);
  return d;
}

ImuBuffer::ImuBuffer(const ImuNoiseParams& configured, const PreintegrationOptions& pre)
    : noise_(configured), pre_(pre) {}

bool ImuBuffer::add(const ImuSample& s) {
  if (!s.gyro_rad_s.allFinite() || !s.accel_m_s2.allFinite()) return false;
  if (!samples_.empty() && s.t_ns <= samples_.back().t_ns) return false;
  samples_.push_back(s);
  return true;
}

void ImuBuffer::dropBefore(Timestamp keep_ns) {
  auto it = std::find_if(samples_.begin(), samples_.end(),
                         [&](const ImuSample& x) { return x.t_ns >= keep_ns; });
  if (it != samples_.begin() && it != samples_.end()) samples_.erase(samples_.begin(), it - 1);
}

ImuPreintegration ImuBuffer::preintegrate(Timestamp t0_ns, Timestamp t1_ns,
                                          const ImuBias& b) const {
  return ImuPreintegration::between(samples_, t0_ns, t1_ns, noise_, b, pre_);
}

Vec3 ImuBuffer::rateAt(Timestamp t_ns, const ImuBias& b) const {
  for (auto it = samples_.rbegin(); it != samples_.rend(); ++it) {
    if (it->t_ns <= t_ns) return it->gyro_rad_s - b.gyro_rad_s;
  }
  return Vec3::Zero();
}

void ImuBuffer::raiseNoiseToVibration(Timestamp t0_ns, Timestamp t1_ns, double ratio) {
  if (!(ratio > 0.0)) return;
  const auto d = vibrationDensities(samples_, t0_ns, t1_ns);
  if (!d) return;
  if (d->gyro > ratio * noise_.gyro_noise_density) noise_.gyro_noise_density = d->gyro;
  if (d->accel > ratio * noise_.accel_noise_density) noise_.accel_noise_density = d->accel;
}

}  // namespace quadvio::backend::window
