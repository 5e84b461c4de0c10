#pragma once
// Ultrasonic range factor. The sensor U, mounted at T_B_U, measures the distance along its +z axis
// to a flat floor z = 0 in W. With p = p_W_U = p_W_B + R_W_B t_B_U and d = R_W_B R_B_U e_z:
//   h(T_W_B) = -p_z / d_z        (the ray p + h d meets z = 0; needs d_z < 0 and p_z > 0)
// The book's filters take the ultrasonic altitude directly as the measured z of (7.30), (7.32);
// this is the same measurement with the attitude coupling made explicit, so tilt is no bias.
// Residual r = h(T_W_B) - range_m. Block: pose_k [7].
#include <ceres/sized_cost_function.h>

#include <string>

#include "quadvio/backend/factors/robust_loss.hpp"
#include "quadvio/core/geometry.hpp"
#include "quadvio/core/measurements.hpp"

namespace quadvio::backend {

struct RangeFactorOptions {
  double sigma_m = 0.02;                 ///< range noise standard deviation
  RobustLoss loss = RobustLoss::kHuber;  ///< applied to the whitened residual
  double loss_scale = 1.0;               ///< in standard deviations
  double min_range_m = 0.02;             ///< below: no valid echo
  double max_range_m = 5.0;              ///< beyond: no valid echo
  double max_tilt_rad = 0.6;             ///< beam angle from -z_W beyond which the floor is unseen
  double gate_chi2 = 6.63;               ///< 99 % of chi-square with 1 dof
};

/// Predicted range and its Jacobian w.r.t. the pose tangent (dp_W, dtheta_B). Returns false (and
/// leaves the outputs untouched) when the beam does not point down or the sensor is not above the
/// floor.
bool predictRange(const SE3& T_W_B, const SE3& T_B_U, double* range_m,
                  Eigen::Matrix<double, 1, 6>* d_range_d_pose = nullptr);

/// Outcome of gating one range reading against the current pose.
struct RangeGate {
  bool outlier = true;
  double normalised_innovation_squared = 0.0;  ///< r^2 / (sigma^2 + J P J^T)
  std::string reason;                          ///< why it is an outlier (empty when not)
};

/// Gates a reading: invalid echo, out of [min, max] range, tilt beyond max_tilt_rad, geometry
/// without a floor hit, or a normalised innovation above gate_chi2. `pose_covariance` (tangent
/// order (dp_W, dtheta_B)) adds the pose uncertainty to the innovation variance when given.
/// Throws quadvio::Error for options without a positive sigma and gate or an empty range span.
RangeGate gateRange(const RangeSample& sample, const SE3& T_W_B, const SE3& T_B_U,
                    const RangeFactorOptions& options, const Mat6* pose_covariance = nullptr);
inline bool isRangeOutlier(const RangeSample& sample, const SE3& T_W_B, const SE3& T_B_U,
                           const RangeFactorOptions& options,
                           const Mat6* pose_covariance = nullptr) {
  return gateRange(sample, T_W_B, T_B_U, options, pose_covariance).outlier;
}

class RangeFactor final : public ceres::SizedCostFunction<1, 7> {
 public:
  /// sqrt_information = 1 / sigma_m. Throws quadvio::Error for an invalid sample, a non-finite
  /// range or a non-positive sqrt-information.
  static RangeFactor* Create(const RangeSample& sample, double sqrt_information, const SE3& T_B_U);

  /// Returns false when the pose gives no floor hit (predictRange), so Ceres rejects that step.
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  RangeFactor(double range_m, double sqrt_information, const SE3& T_B_U)
      : range_m_(range_m), sqrt_information_(sqrt_information), T_B_U_(T_B_U) {}
  double range_m_;
  double sqrt_information_;
  SE3 T_B_U_;
};

}  // namespace quadvio::backend
