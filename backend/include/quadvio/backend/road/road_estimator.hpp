#pragma once
// The `road` estimator (§6.3.3): the image-based state the road laws of §6.3.4 use (core
// RoadState), from the road detector's observations and the optical flow on the road zone:
// 1/omega (6.115) with its rate by numerical differentiation (low-pass filtered, as (6.128)
// asks), varsigma (6.116) with its rate from the flow, varsigma' = -V_OFx (6.125), and the forward
// optical-flow speed (6.126). Its StateEstimate is the same state in metres for the logs: the
// altitude z = (1/omega) / K_im, the lateral position x_b + varsigma z / f, the position along the
// road integrated from the forward flow, the attitude sensor's orientation (docs/estimators.md,
// "road"). The ultrasonic altimeter's height rides along in RoadState: the road laws hold the
// altitude on it while the road is lost, when 1/omega is unknown.
#include <optional>
#include <string>

#include "quadvio/backend/estimator.hpp"
#include "quadvio/backend/filters/book_filter_inputs.hpp"
#include "quadvio/core/downward.hpp"
#include "quadvio/core/geometry.hpp"

namespace quadvio::backend {

/// config/estimators/road.yaml (keys in docs/config.md).
struct RoadEstimatorOptions {
  double centre_width_m = 1.52;    ///< W of (6.114): the road's border centre lines apart
  double rate_filter_tau_s = 0.1;  ///< first-order low-pass of d/dt (1/omega)
  double hold_s = 0.3;             ///< no road for this long: lost (held, status degraded, before)
  double flow_max_age_s = 0.2;     ///< an older flow gives no rates (flow_valid false)
  bool use_degraded = true;        ///< use observations with one border or no barrier
  /// A range needs an attitude sample this recent (carried to the range's time by its rates).
  double attitude_max_age_s = 0.1;
  /// The altimeter (the book filters' `ultrasonic:` keys; max_age_s: an older height is not
  /// range_valid; the gate's altitude is the road's while it is seen, else the last height).
  UltrasonicOptions ultrasonic;

  static RoadEstimatorOptions loadFile(const std::string& path);
};

/// Where the road lies and where the camera is on the body.
struct RoadGeometry {
  SE3 T_W_road;  ///< sim::RoadInfo::T_W_road: origin at the left border's start, y along it
  double road_width_m = 1.6;  ///< outer width (x_b = width / 2 is the barrier's centre)
  SE3 T_B_C;                  ///< the downward camera in the body
};

class RoadEstimator final : public Estimator {
 public:
  RoadEstimator(const RoadEstimatorOptions& options, const RoadGeometry& geometry);

  std::string name() const override { return "road"; }
  void addImu(const ImuSample&) override {}
  void addRange(const RangeSample& sample) override;
  void addAttitude(const AttitudeSample& sample) override { attitude_ = sample; }
  void addTracks(const FrameTracks&) override {}
  void addVo(const VoMeasurement&) override {}
  bool usesVo() const override { return false; }
  bool usesDownward() const override { return true; }
  /// The road of one frame; then addFlow() of the same frame (any order within a frame works: the
  /// rates use the latest levelling rotation and road angle).
  void addRoad(const RoadObservation& road) override;
  void addFlow(const FlowMeasurement& flow) override;
  std::optional<RoadState> roadState() const override;
  /// Before the first road observation: kNotInitialised.
  StateEstimate estimate() const override;
  /// The start pose (take-off point): the along-road position's origin until the road is seen.
  void setStartPose(const SE3& T_W_B0) { T_W_B0_ = T_W_B0; }

 private:
  RoadEstimatorOptions options_;
  RoadGeometry geometry_;
  std::optional<AttitudeSample> attitude_;
  std::optional<SE3> T_W_B0_;
  RoadState state_;
  bool have_road_ = false;
  Timestamp last_road_ns_ = 0;  ///< the last usable observation
  std::optional<Timestamp> last_flow_ns_;
  double f_px_ = 0.0;
  Mat3 R_L_C_ = Mat3::Identity();
  double along_m_ = 0.0;  ///< position along the road, integrated from the forward flow
  double z_cam_m_ = 0.0;  ///< the level camera's height over the road at the last observation
  std::optional<Timestamp> range_t_ns_;  ///< the last height used
  RangeHeightGate range_gate_;
  bool roadSeen() const { return have_road_ && state_.status != VisionStatus::kLost; }
  /// The body's height above W's origin from the road's 1/omega (while the road is seen).
  double visionBodyHeight(const Quat& q_W_B) const;
};

RoadEstimatorOptions loadRoadEstimatorOptions(const std::string& path);

}  // namespace quadvio::backend
