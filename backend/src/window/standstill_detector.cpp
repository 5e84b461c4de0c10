#include "quadvio/backend/window/standstill_detector.hpp"

#include <cmath>

namespace quadvio::backend::window {

StandstillDetector::StandstillDetector(const SlidingWindowOptions::Standstill& o,
                                       double gravity_m_s2)
    : o_(o), gravity_m_s2_(gravity_m_s2) {}

void StandstillDetector::addRange(const RangeSample& r) {
  if (!r.valid || !std::isfinite(r.range_m)) return;
  recent_ranges_.push_back(r);
  const Timestamp keep_ns = fromSeconds(o_.window_s + 1.0);
  while (!recent_ranges_.empty() && recent_ranges_.front().t_ns < r.t_ns - keep_ns) {
    recent_ranges_.pop_front();
  }
}

RestThresholds StandstillDetector::thresholds() const {
  return {"standstill", o_.max_mean_rate_rad_s, o_.max_gravity_error_m_s2, o_.max_parallax_px,
          o_.min_features};
}

std::optional<Timestamp> StandstillDetector::restSpanStart(const FrameTracks& f,
                                                           const std::deque<FrameTracks>& recent,
                                                           const std::vector<ImuSample>& imu,
                                                           const ImuBias& bias) const {
  const FrameTracks* ref = restReference(recent, f.t_ns, o_.window_s);
  if (ref == nullptr) return std::nullopt;
  if (o_.max_range_m > 0.0) {
    for (const RangeSample& r : recent_ranges_) {
      if (r.t_ns >= ref->t_ns && r.t_ns <= f.t_ns && r.range_m > o_.max_range_m) {
        return std::nullopt;  // airborne: a hovering quad-rotor is never at rest
      }
    }
  }
  const RestThresholds th = thresholds();
  if (!checkVisualRest(*ref, f, th).at_rest) return std::nullopt;
  if (!checkImuRest(imu, ref->t_ns, f.t_ns, bias, gravity_m_s2_, th).at_rest) return std::nullopt;
  return ref->t_ns;
}

}  // namespace quadvio::backend::window
