#pragma once
// The rest tests of the sliding window (a part of the window): IMU means and visual parallax over a
// span, as the static start and the standstill detector use them (docs/backend.md, "Standstill
// detection", "Initialisation").
#include <deque>
#include <string>
#include <vector>

#include "quadvio/backend/imu_preintegration.hpp"
#include "quadvio/core/measurements.hpp"

namespace quadvio::backend::window {

/// Thresholds of one rest test and the config section whose keys they are (named in messages).
struct RestThresholds {
  std::string section;                  // "initialisation" or "standstill"
  double max_mean_rate_rad_s = 0.0;     // |mean gyro - b_g|
  double max_gravity_error_m_s2 = 0.0;  // | |mean accel - b_a| - g |
  double max_parallax_px = 0.0;         // median left-pixel motion between two frames
  int min_features = 0;                 // features shared by the two frames
};

struct RestCheck {
  bool at_rest = false;
  std::string reason;  // empty when at rest; otherwise names the check, the value, the key
};

/// IMU part: over the samples in [t0_ns, t1_ns] (at least 3), the mean rate minus the gyro bias
/// and the mean specific force minus the accelerometer bias against g. Vibration averages out in
/// the means (a standard-deviation test would reject a vibrating vehicle at rest and accept a
/// constant rotation).
RestCheck checkImuRest(const std::vector<ImuSample>& imu, Timestamp t0_ns, Timestamp t1_ns,
                       const ImuBias& bias, double gravity_m_s2, const RestThresholds& th);
/// Visual part: the median left-pixel displacement of the features `ref` and `cur` share.
RestCheck checkVisualRest(const FrameTracks& ref, const FrameTracks& cur, const RestThresholds& th);

/// The frame of `recent` (oldest first) closest to window_s before t_ns, if it is at least half
/// of window_s before; else null.
const FrameTracks* restReference(const std::deque<FrameTracks>& recent, Timestamp t_ns,
                                 double window_s);

/// A number as a message prints it (shortest of the default stream format).
std::string fmtNumber(double v);

}  // namespace quadvio::backend::window
