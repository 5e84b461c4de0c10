#pragma once
// IMU preintegration on the manifold (Forster, Carlone, Dellaert, Scaramuzza, "On-Manifold
// Preintegration for Real-Time Visual-Inertial Odometry", IEEE T-RO 2017; equations cited as
// [F(n)]). Between two keyframes i and j it accumulates, from bias-corrected gyro and accelerometer
// samples in the body frame B_i:
//   dR_ij, dv_ij, dp_ij                       [F(33)], here with a midpoint or Euler step;
//   the 9x9 covariance of (dphi, dv, dp)       [F(62)-(63)], from continuous-time densities;
//   the bias Jacobians for first-order bias correction [F(44)] and their recursion [F, App. B].
// The book's per-axis model (7.31), p += v T + a T^2 / 2, is the special case without rotation.
// Raw samples are kept, so the deltas can be re-integrated when the bias estimate moves farther
// than a threshold from the linearisation point. Biases are held constant over [i, j]; their
// random walk is a separate factor (factors/bias_random_walk_factor.hpp).
#include <vector>

#include "quadvio/backend/state_layout.hpp"
#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/measurements.hpp"
#include "quadvio/core/time.hpp"

namespace quadvio::backend {

using Mat9 = Eigen::Matrix<double, 9, 9>;
using Vec9 = Eigen::Matrix<double, 9, 1>;

enum class ImuIntegrationMethod {
  /// Forster's step: sample k held constant over [t_k, t_k+1] [F(33)].
  kEuler,
  /// Gyro averaged over the step, accelerations rotated by the rotation at both ends and averaged
  /// (trapezoidal, as VINS-Mono): second-order accurate in dt. The default.
  kMidpoint,
};

struct PreintegrationOptions {
  ImuIntegrationMethod method = ImuIntegrationMethod::kMidpoint;
  /// Gravity in W (used by the prediction and the IMU factor).
  Vec3 gravity_W = gravityW();
  /// Re-integrate when the bias estimate is farther than this from the linearisation point; below
  /// it the first-order correction [F(44)] is used. docs/backend.md gives the error at these.
  double reintegrate_gyro_bias_rad_s = 3e-3;
  double reintegrate_accel_bias_m_s2 = 0.05;
};

/// Velocity and pose predicted at j.
struct NavState {
  SE3 T_W_B;
  Vec3 v_W = Vec3::Zero();
};

/// Longest step between(): samples farther apart (an IMU gap) are bridged by interpolated ones.
constexpr Duration kMaxImuStepNs = 25'000'000;

class ImuPreintegration {
 public:
  /// Throws quadvio::Error unless every noise density is positive and finite.
  ImuPreintegration(const ImuNoiseParams& noise, const ImuBias& linearisation_bias,
                    const PreintegrationOptions& options = {});

  /// Preintegrates `samples` (time-ordered) over [t_start_ns, t_end_ns], interpolating linearly at
  /// both ends, and across a gap between samples longer than kMaxImuStepNs in steps of at most
  /// that. Throws quadvio::Error if the samples do not cover the interval or it is empty.
  static ImuPreintegration between(const std::vector<ImuSample>& samples, Timestamp t_start_ns,
                                   Timestamp t_end_ns, const ImuNoiseParams& noise,
                                   const ImuBias& linearisation_bias,
                                   const PreintegrationOptions& options = {});

  /// Adds the next sample; the first one marks the start (time i). Throws quadvio::Error on a
  /// non-increasing time or a non-finite value.
  void integrate(const ImuSample& sample);
  /// Re-integrates every stored sample with `bias` as the new linearisation point.
  void reintegrate(const ImuBias& bias);
  /// True when `bias` is beyond the options' thresholds from the linearisation point.
  bool needsReintegration(const ImuBias& bias) const;

  Timestamp startTime() const { return samples_.empty() ? 0 : samples_.front().t_ns; }
  Timestamp endTime() const { return samples_.empty() ? 0 : samples_.back().t_ns; }
  double deltaTime_s() const { return dt_s_; }
  size_t numSamples() const { return samples_.size(); }
  const std::vector<ImuSample>& samples() const { return samples_; }
  const ImuNoiseParams& noise() const { return noise_; }
  const PreintegrationOptions& options() const { return options_; }
  const ImuBias& linearisationBias() const { return bias_lin_; }

  /// Deltas at the linearisation bias.
  const Quat& deltaR() const { return dR_; }
  const Vec3& deltaV() const { return dv_; }
  const Vec3& deltaP() const { return dp_; }
  /// Covariance of (dphi, dv, dp), dphi a right perturbation of dR.
  const Mat9& covariance() const { return cov_; }
  /// Upper-triangular L^T with L L^T = covariance()^-1, i.e. the whitening for the IMU factor.
  /// Throws quadvio::Error if the covariance is not positive definite (e.g. no samples).
  Mat9 sqrtInformation() const;

  /// Bias Jacobians at the linearisation point [F(44)]: dR(b + db) ~= dR Exp(dR_dbg db_g), etc.
  const Mat3& dR_dbg() const { return dR_dbg_; }
  const Mat3& dv_dbg() const { return dv_dbg_; }
  const Mat3& dv_dba() const { return dv_dba_; }
  const Mat3& dp_dbg() const { return dp_dbg_; }
  const Mat3& dp_dba() const { return dp_dba_; }

  /// First-order bias-corrected deltas [F(44)].
  Quat correctedDeltaR(const ImuBias& bias) const;
  Vec3 correctedDeltaV(const ImuBias& bias) const;
  Vec3 correctedDeltaP(const ImuBias& bias) const;

  /// State at j from the state at i and the bias over [i, j] [F(33)] with [F(44)].
  NavState predict(const SE3& T_W_B_i, const Vec3& v_W_i, const ImuBias& bias) const;

 private:
  void reset();
  void step(const ImuSample& a, const ImuSample& b);

  ImuNoiseParams noise_;
  ImuBias bias_lin_;
  PreintegrationOptions options_;
  std::vector<ImuSample> samples_;

  double dt_s_ = 0.0;
  Quat dR_ = Quat::Identity();
  Vec3 dv_ = Vec3::Zero();
  Vec3 dp_ = Vec3::Zero();
  Mat9 cov_ = Mat9::Zero();
  Mat3 dR_dbg_ = Mat3::Zero();
  Mat3 dv_dbg_ = Mat3::Zero();
  Mat3 dv_dba_ = Mat3::Zero();
  Mat3 dp_dbg_ = Mat3::Zero();
  Mat3 dp_dba_ = Mat3::Zero();
};

/// Linear interpolation of two IMU samples at t_ns (a.t_ns <= t_ns <= b.t_ns).
ImuSample interpolateImu(const ImuSample& a, const ImuSample& b, Timestamp t_ns);

}  // namespace quadvio::backend
