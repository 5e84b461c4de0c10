#pragma once
// The sliding window's IMU buffer and propagator (a part of the window): the samples in time
// order, the preintegration between two times with the white-noise densities in use, and those
// densities raised to measured vibration at rest. The configured densities stay as configured
// (SlidingWindowOptions::imu); only this buffer's copy adapts at run time.
#include <optional>
#include <vector>

#include "quadvio/backend/imu_preintegration.hpp"
#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/measurements.hpp"

namespace quadvio::backend::window {

/// White-noise densities (rad/s/sqrt(Hz), m/s^2/sqrt(Hz)) that samples in [t0, t1] amount to,
/// from first differences, var(x_k+1 - x_k) / 2 per axis, the largest axis, times sqrt(period):
/// white noise and vibration count in full, a slow motion that passed a rest test (a smooth
/// signal) almost not. Empty with fewer than 10 samples in the span.
struct VibrationDensities {
  double gyro = 0.0;
  double accel = 0.0;
};
std::optional<VibrationDensities> vibrationDensities(const std::vector<ImuSample>& imu,
                                                     Timestamp t0_ns, Timestamp t1_ns);

class ImuBuffer {
 public:
  ImuBuffer(const ImuNoiseParams& configured, const PreintegrationOptions& pre);

  /// Appends a sample; false (and nothing kept) when it is not finite or not after the newest.
  bool add(const ImuSample& s);
  const std::vector<ImuSample>& samples() const { return samples_; }
  bool empty() const { return samples_.empty(); }
  Timestamp newestNs() const { return samples_.empty() ? 0 : samples_.back().t_ns; }
  /// Drops the samples before `keep_ns` but the last one before it (the preintegration of a span
  /// starting at keep_ns interpolates from it).
  void dropBefore(Timestamp keep_ns);

  ImuPreintegration preintegrate(Timestamp t0_ns, Timestamp t1_ns, const ImuBias& b) const;
  /// The newest gyro sample at or before t_ns, minus the bias (the body rate the controller's
  /// damping terms use); zero when none.
  Vec3 rateAt(Timestamp t_ns, const ImuBias& b) const;

  /// The densities in use (the configured ones, raised by raiseNoiseToVibration()).
  const ImuNoiseParams& noise() const { return noise_; }
  /// At rest the IMU should read constant values plus white noise at its densities; rotor
  /// vibration adds far more (EuRoC's MAV: gyro std 0.1 rad/s against the datasheet's 0.0024).
  /// When the vibration over [t0, t1] exceeds `ratio` times a density in use, that density is
  /// raised to it, so that the IMU factors do not trust a vibrating IMU as a quiet one. Raised
  /// only, never lowered; new preintegrations use them. `ratio` <= 0: off.
  void raiseNoiseToVibration(Timestamp t0_ns, Timestamp t1_ns, double ratio);

 private:
  std::vector<ImuSample> samples_;
  ImuNoiseParams noise_;
  PreintegrationOptions pre_;
};

}  // namespace quadvio::backend::window
