#pragma once
// The sliding window's standstill detector (docs/backend.md, "Standstill detection"): at rest
// when, over the last standstill.window_s (at least half of it covered by frames), the features
// do not move in the image, the IMU's means show no rotation (against the current gyro bias) and
// no acceleration, and no valid ultrasonic range says the vehicle is airborne.
#include <deque>
#include <optional>
#include <vector>

#include "quadvio/backend/sliding_window.hpp"
#include "quadvio/backend/window/rest_tests.hpp"

namespace quadvio::backend::window {

class StandstillDetector {
 public:
  StandstillDetector(const SlidingWindowOptions::Standstill& o, double gravity_m_s2);

  /// Keeps the valid readings of the last window_s + 1 s for the airborne gate (whether or not
  /// the window uses range factors).
  void addRange(const RangeSample& r);
  /// At rest at frame f, given the frames before it (`recent`, oldest first) and the IMU: the
  /// start of the rest span (the reference frame's time), or empty when not at rest.
  std::optional<Timestamp> restSpanStart(const FrameTracks& f,
                                         const std::deque<FrameTracks>& recent,
                                         const std::vector<ImuSample>& imu,
                                         const ImuBias& bias) const;
  RestThresholds thresholds() const;

 private:
  SlidingWindowOptions::Standstill o_;
  double gravity_m_s2_;
  std::deque<RangeSample> recent_ranges_;
};

}  // namespace quadvio::backend::window
