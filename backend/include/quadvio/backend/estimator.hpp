#pragma once
// The one interface every estimator implements: the sliding-window optimiser and the book's
// Kalman filter, Luenberger observer and complementary filter (§7.2). Measurements arrive in time
// order through the add* calls; estimate() returns the latest state.
#include <optional>
#include <string>

#include "quadvio/core/downward.hpp"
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
  /// The downward camera's results (chapter 6), for the estimators that use them; ignored by
  /// default.
  virtual void addFlow(const FlowMeasurement& /*flow*/) {}
  virtual void addPad(const PadObservation& /*pad*/) {}
  /// The road seen by the downward camera (§6.3.3), for the `road` estimator.
  virtual void addRoad(const RoadObservation& /*road*/) {}
  /// The image-based state of §6.3.4's road laws, from estimators that produce one (`road`).
  virtual std::optional<RoadState> roadState() const { return std::nullopt; }
  /// Whether addFlow()/addPad() are used: callers skip the downward camera's processing otherwise.
  virtual bool usesDownward() const { return false; }
  /// IMU samples after a frame's time the estimator needs before it processes the frame (the
  /// window's IMU gate holds samples back to tell a spike from motion): an offline runner feeds
  /// that many more before reading the frame's estimate.
  virtual int imuHoldBackSamples() const { return 0; }
  virtual StateEstimate estimate() const = 0;
};

}  // namespace quadvio::backend
