#pragma once
// The one interface every estimator implements: the sliding-window optimiser and the book's
// Kalman filter, Luenberger observer and complementary filter (§7.2). Measurements arrive in time
// order through the add* calls; estimate() returns the latest state.
#include <string>

#include "quadvio/core/measurements.hpp"
#include "quadvio/core/state.hpp"

namespace quadvio::backend {

class Estimator {
 public:
  virtual ~Estimator() = default;
  virtual std::string name() const = 0;
  virtual void addImu(const ImuSample& sample) = 0;
  virtual void addRange(const RangeSample& sample) = 0;
  virtual void addAttitude(const AttitudeSample& sample) = 0;
  /// Raw tracks, for estimators that use every feature (the sliding window).
  virtual void addTracks(const FrameTracks& tracks) = 0;
  /// The book VO's pose, for the book's filters.
  virtual void addVo(const VoMeasurement& vo) = 0;
  /// Whether addVo() is used: callers skip (or do not charge) the book VO for estimators that
  /// ignore it.
  virtual bool usesVo() const { return true; }
  virtual StateEstimate estimate() const = 0;
};

}  // namespace quadvio::backend
