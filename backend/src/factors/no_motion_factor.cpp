#include "quadvio/backend/factors/no_motion_factor.hpp"

#include <cmath>
#include <string>

#include "quadvio/core/error.hpp"

namespace quadvio::backend {

namespace {
void checkSigma(double s, const char* what) {
  if (!(std::isfinite(s) && s > 0.0)) {
    throw Error(std::string("NoMotionFactor: ") + what + " must be positive and finite (got " +
                std::to_string(s) + ")");
  }
}
}  // namespace

Eigen::Matrix<double, 6, 1> noMotionResidual(const double* pose_i, const double* pose_j,
                                             double sigma_p_m, double sigma_theta_rad) {
  checkSigma(sigma_p_m, "sigma_p_m");
  checkSigma(sigma_theta_rad, "sigma_theta_rad");
  Eigen::Matrix<double, 6, 1> r;
  NoMotionResidual{1.0 / sigma_p_m, 1.0 / sigma_theta_rad}(pose_i, pose_j, r.data());
  return r;
}

ceres::CostFunction* createNoMotionFactor(double sigma_p_m, double sigma_theta_rad) {
  checkSigma(sigma_p_m, "sigma_p_m");
  checkSigma(sigma_theta_rad, "sigma_theta_rad");
  return new ceres::AutoDiffCostFunction<NoMotionResidual, 6, 7, 7>(
      new NoMotionResidual{1.0 / sigma_p_m, 1.0 / sigma_theta_rad});
}

}  // namespace quadvio::backend
