#pragma once
// Ultrasonic range factor. The sensor U, mounted at T_B_U, measures the distance along its +z axis
// to a flat floor z = 0 in W. With p = p_W_U = p_W_B + R_W_B t_B_U and d = R_W_B R_B_U e_z:
//   h(T_W_B) = -p_z / d_z        (the ray p + h d meets z = 0; needs d_z < 0 and p_z > 0)
// The book's filters take the ultrasonic altitude directly as the measured z of (7.30), (7.32);
// this is the same measurement with the attitude coupling made explicit, so tilt is no bias.
// Residual r = h(T_W_B) - range_m. Block: pose_k [7].
#include <ceres/loss_function.h>
#include <ceres/sized_cost_function.h>

#include <cmath>
#include <string>

#include "quadvio/core/geometry.hpp"
#include "quadvio/core/measurements.hpp"

namespace quadvio::backend {

enum class RobustLoss { kNone, kHuber, kCauchy };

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

/// The robust loss the options ask for (nullptr for kNone); the caller (ceres::Problem) owns it.
ceres::LossFunction* makeRobustLoss(RobustLoss loss, double scale);

/// Ceres' correction of a residual block's Jacobian for a robust loss (Triggs et al., "Bundle
/// adjustment - a modern synthesis", 1999, as ceres::internal::Corrector does), for code that
/// evaluates a factor itself: J <- sqrt(rho') (I - alpha e e^T / |e|^2) J with
/// alpha = 1 - sqrt(1 + 2 |e|^2 rho'' / rho'), a plain scaling where rho'' <= 0 (Huber, Cauchy).
/// `e` is the uncorrected whitened residual; nullptr `loss` leaves J unchanged.
template <int Rows, int Cols>
void correctJacobianForLoss(const ceres::LossFunction* loss,
                            const Eigen::Matrix<double, Rows, 1>& e,
                            Eigen::Matrix<double, Rows, Cols, Eigen::RowMajor>* J) {
  if (loss == nullptr) return;
  const double sq = e.squaredNorm();
  double rho[3];
  loss->Evaluate(sq, rho);
  const double sqrt_rho1 = std::sqrt(rho[1]);
  if (sq == 0.0 || rho[2] <= 0.0) {
    *J *= sqrt_rho1;
    return;
  }
  const double alpha = 1.0 - std::sqrt(1.0 + 2.0 * sq * rho[2] / rho[1]);
  const Eigen::Matrix<double, 1, Cols> eTJ = e.transpose() * *J;
  *J = sqrt_rho1 * (*J - (alpha / sq) * e * eTJ);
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
