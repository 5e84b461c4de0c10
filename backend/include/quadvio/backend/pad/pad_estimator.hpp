#pragma once
// The landing-pad estimator of chapter 6 (docs/estimators.md, "pad"): the state the §6.1 PD laws
// fly on, from the downward camera's results (core types: PadObservation, FlowMeasurement), the
// attitude sensor, the ultrasonic range and, in the Kalman mode, the IMU.
//
// mode direct (the book's feedback, §6.1.6 and §6.2.4): position from the pad's homography, the
//   camera centre carried to the body with the attitude sensor's attitude; velocity from the
//   optical flow ((6.4)-(6.8), rotation removed), rotated to W; altitude from the ultrasonic (or
//   the pad); attitude from the attitude sensor. Each value is the latest measurement, held.
// mode kalman (PX4's landing-target estimator design): per axis of W a filter on (p, v, b_a),
//   predicted at the IMU rate with a = R_W_B f_B + g (attitude from the attitude sensor) and
//   corrected by the pad position, the flow velocity and the ultrasonic height. While the pad is
//   out of view it keeps predicting on the IMU and the flow; after lost_after_s without a pad
//   position it dead-reckons on them while its horizontal std stays within
//   kalman.dead_reckoning_max_std_m and the flow is fresh (degraded), then says lost, and the next
//   pad position resets the horizontal position (PX4 resets the filter after its timeout).
// Status (both modes): not initialised until a pad position and an altitude arrived; lost when
// the last usable pad position is older than lost_after_s (kalman: and its dead reckoning has
// ended, once, until the next accepted pad position); degraded when older than
// degraded_after_s, when the last one was predicted or degraded, or when the flow velocity is
// older than flow_max_age_s; tracking otherwise. Non-finite inputs are dropped (counted): the
// estimate is always finite.
#include <array>
#include <deque>
#include <optional>
#include <string>

#include "quadvio/backend/estimator.hpp"
#include "quadvio/backend/filters/book_filter_inputs.hpp"
#include "quadvio/backend/pad/pad_axis_filter.hpp"

namespace quadvio {
class ConfigNode;
}

namespace quadvio::backend {

struct PadKalmanOptions {
  double accel_noise_m_s2 = 0.3;         ///< white acceleration noise of the prediction (per axis)
  double accel_bias_walk_m_s3 = 0.01;    ///< bias random walk, m/s^2 per sqrt(s)
  double pad_position_min_std_m = 0.01;  ///< floor on the pad's position std (its cov can be tiny)
  double flow_velocity_min_std_m_s = 0.05;  ///< floor on the flow velocity std
  double ultrasonic_std_m = 0.02;
  double initial_position_std_m = 0.05;  ///< of the start pose (setStartPose)
  double initial_velocity_std_m_s = 0.5;
  double initial_bias_std_m_s2 = 0.2;
  double gate_sigma = 5.0;  ///< innovations beyond this many sigmas are rejected (0: no gate)
  /// After lost_after_s without a pad position the filter dead-reckons on the IMU and the flow:
  /// the estimate stays degraded (the laws keep flying back to where the pad is) while the flow
  /// is fresh (flow_max_age_s) and the larger horizontal position std is at most this; then lost
  /// until the next pad position. The pad returning within it is an ordinary gated update or,
  /// outside the gate, a reset of x and y. 0: lost at lost_after_s
  /// (PX4's landing-target rule). The default: half the ~0.2 m the pad may move in the 640 x 480
  /// view at 1.5 m before it leaves it (config/scenarios/pad_hover.yaml).
  double dead_reckoning_max_std_m = 0.1;
};

struct PadEstimatorOptions {
  std::string mode = "direct";  ///< "direct" or "kalman"
  double gravity_m_s2 = 9.81;
  double attitude_max_age_s = 0.1;  ///< a sample needs an attitude sample at most this old
  std::string altitude_source = "ultrasonic";  ///< "ultrasonic" or "pad"
  bool use_predicted = true;  ///< use pad observations predicted by the flow ((6.9)-(6.10))
  bool use_degraded = true;   ///< use pad observations with status degraded
  double degraded_after_s = 0.5;
  double lost_after_s = 2.0;  ///< PX4's landing-target timeout
  /// An older flow velocity: status degraded; direct: not used (see below); kalman: it ends the
  /// dead reckoning.
  double flow_max_age_s = 0.3;
  /// Direct mode without a fresh flow velocity (e.g. taking off from the pad's plain centre,
  /// where the flow finds no texture): v_z is the altitude's backward difference over at least
  /// this long (the ultrasonic's 1 cm noise over 0.2 s: about 7 cm/s); v_x, v_y are 0.
  double altitude_rate_baseline_s = 0.2;
  /// The ultrasonic as the book filters read it (keys of their `ultrasonic:` mapping, same
  /// meaning); max_age_s: direct mode holds a height this long.
  UltrasonicOptions ultrasonic;
  PadKalmanOptions kalman;

  /// Reads a `pad:` mapping; an omitted key takes the default above (docs/config.md, "Key policy").
  static PadEstimatorOptions fromConfig(const ConfigNode& node);
  std::string describe() const;
};

/// Where the pad is and where the downward camera sits: calibration, not options.
struct PadGeometry {
  SE3 T_W_P;  ///< the pad frame P in W (sim::LandingPadInfo::T_W_pad)
  SE3 T_B_C;  ///< the downward camera in the body
};

struct PadEstimatorDiagnostics {
  std::int64_t pad_used = 0;
  std::int64_t pad_skipped_status = 0;
  std::int64_t pad_gated = 0;
  std::int64_t pad_resets = 0;  ///< kalman: horizontal position reset after a loss
  std::int64_t flow_used = 0;
  std::int64_t flow_skipped = 0;  ///< lost, no depth, gated
  std::int64_t range_used = 0;
  std::int64_t range_rejected = 0;
  std::int64_t imu_used = 0;
  std::int64_t no_attitude = 0;  ///< samples dropped for want of a recent attitude
  std::int64_t non_finite_dropped = 0;
};

class PadEstimator final : public Estimator {
 public:
  PadEstimator(const PadEstimatorOptions& options, const PadGeometry& geometry);

  std::string name() const override { return options_.mode == "kalman" ? "pad_kf" : "pad"; }
  /// Every add* call must come in non-decreasing time over all streams (quadvio::Error if not).
  void addImu(const ImuSample& sample) override;
  void addRange(const RangeSample& sample) override;
  void addAttitude(const AttitudeSample& sample) override;
  void addTracks(const FrameTracks& /*tracks*/) override {}
  void addVo(const VoMeasurement& /*vo*/) override {}
  bool usesVo() const override { return false; }
  void addFlow(const FlowMeasurement& flow) override;
  void addPad(const PadObservation& pad) override;
  bool usesDownward() const override { return true; }
  StateEstimate estimate() const override;
  /// The take-off pose (the book's filters start from it too, §7.2.4): until the pad is first
  /// seen the position is this pose's (and z until the ultrasonic gives a height; kalman: the
  /// filter's prior, predicted on the IMU and the flow), with status degraded, lost after
  /// lost_after_s. A vehicle resting on the pad sees too little of it to detect it (at 8 cm a
  /// 640 x 480 image covers 8 x 6 cm). Call before the first measurement.
  void setStartPose(const SE3& T_W_B0);

  const PadEstimatorOptions& options() const { return options_; }
  const PadEstimatorDiagnostics& diagnostics() const { return diag_; }
  /// Kalman mode: the (p, v) covariance of axis i of W (2 x 2, m^2, m^2/s, m^2/s^2); nullopt in
  /// direct mode or before the axis is initialised.
  std::optional<Eigen::Matrix2d> axisCovariance(int axis) const;
  /// The body position a pad observation gives: p_W_B = T_W_P p_P_C - R_W_B t_B_C.
  static Vec3 bodyPositionFromPad(const PadObservation& pad, const PadGeometry& g,
                                  const Quat& q_W_B);
  /// The body velocity a flow measurement gives, v_W_B = R_W_C v_C - R_W_B (omega_B x t_B_C),
  /// with v_C = pseudo-speed times depth when the flow carries no metric velocity
  /// (`camera_height_m`: the camera over the pad plane, the depth along the optical axis is
  /// h / cos(tilt)). nullopt without a usable depth.
  static std::optional<Vec3> bodyVelocityFromFlow(const FlowMeasurement& flow, const PadGeometry& g,
                                                  const Quat& q_W_B, const Vec3& omega_B_rad_s,
                                                  double camera_height_m);

 private:
  void checkTime(Timestamp t_ns, const char* what);
  std::optional<Quat> attitudeAt(Timestamp t_ns) const;
  void setHeight(Timestamp t_ns, double z_m, double std_m);
  /// kalman: updatePadAxis on axis i with the gate of the options; false if gated.
  bool update(int i, int k, double z, double var, bool force);
  void initAxis(int i, double p, double p_var);
  double currentZ() const;
  /// Direct mode: the altitude's backward difference over altitude_rate_baseline_s (0 if none).
  double altitudeRate() const;
  bool initialised() const;
  /// kalman: past lost_after_s without a pad, still dead-reckoning at t_ns (see
  /// PadKalmanOptions::dead_reckoning_max_std_m).
  bool deadReckoning(Timestamp t_ns) const;

  PadEstimatorOptions options_;
  PadGeometry geometry_;
  PadEstimatorDiagnostics diag_;
  std::optional<Timestamp> last_t_ns_;
  std::optional<AttitudeSample> attitude_;
  // Direct mode (and the status of both): the latest measurements.
  std::optional<Timestamp> pad_t_ns_;  // last usable pad position
  bool dead_reckoning_ended_ = false;  // kalman: past lost_after_s, deadReckoning() failed once
  bool pad_weak_ = false;              // ... was predicted or degraded
  Eigen::Vector2d pad_xy_ = Eigen::Vector2d::Zero();
  std::optional<Timestamp> z_t_ns_;
  double z_m_ = 0.0;
  std::optional<Timestamp> flow_t_ns_;
  Vec3 flow_v_W_ = Vec3::Zero();
  std::deque<std::pair<Timestamp, double>> heights_;  // direct: recent altitudes, for v_z
  // Ultrasonic gate: a run of mutually consistent heights wins over the gate.
  RangeHeightGate range_gate_;  ///< the book filters' outlier rule
  // Kalman mode.
  std::array<PadAxisState, 3> axes_;  // (p, v, b_a) of each axis of W
  std::optional<Timestamp> imu_t_ns_;
  std::optional<SE3> start_pose_;  // applied at the first measurement
  void applyStartPose(Timestamp t_ns);
};

/// Loads config/estimators/pad*.yaml (`estimator: pad`, then a `pad:` mapping).
PadEstimatorOptions loadPadEstimatorOptions(const std::string& path);
PadEstimatorOptions padEstimatorOptionsFromNode(const ConfigNode& root);

}  // namespace quadvio::backend
