#include "quadvio/backend/factors/reprojection_factor.hpp"

#include <cmath>
#include <string>

#include "quadvio/backend/pose_manifold.hpp"
#include "quadvio/backend/state_layout.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {

bool reprojectionResidual(const calib::PinholeRadtan& camera, const Mat3& R_C_B, const Vec3& t_B_C,
                          const Mat3& R_W_B, const Vec3& p_W_B, const Vec3& p_W,
                          const Eigen::Vector2d& px, Eigen::Vector2d* residual,
                          ReprojectionJacobians* jacobians) {
  const Vec3 p_B = R_W_B.transpose() * (p_W - p_W_B);
  const Vec3 p_C = R_C_B * (p_B - t_B_C);
  if (!(p_C.z() > kMinLandmarkDepthM)) return false;
  Eigen::Matrix<double, 2, 3> J_proj;
  *residual = camera.project(p_C, jacobians != nullptr ? &J_proj : nullptr) - px;
  if (jacobians != nullptr) {
    // p_B(dp, dtheta) = Exp(-dtheta) R^T (p_W - p - dp) ~= p_B - R^T dp + [p_B]x dtheta.
    const Eigen::Matrix<double, 2, 3> J_B = J_proj * R_C_B;
    jacobians->d_point = J_B * R_W_B.transpose();
    jacobians->d_pose.leftCols<3>() = -jacobians->d_point;
    jacobians->d_pose.rightCols<3>() = J_B * hat(p_B);
  }
  return true;
}

bool reprojectionResidual(const calib::PinholeRadtan& camera, const SE3& T_B_C, const SE3& T_W_B,
                          const Vec3& p_W, const Eigen::Vector2d& px, Eigen::Vector2d* residual,
                          ReprojectionJacobians* jacobians) {
  return reprojectionResidual(camera, T_B_C.rotationMatrix().transpose(), T_B_C.translation(),
                              T_W_B.rotationMatrix(), T_W_B.translation(), p_W, px, residual,
                              jacobians);
}

Eigen::Matrix2d reprojectionSqrtInformation(double sigma_px) {
  if (!(std::isfinite(sigma_px) && sigma_px > 0.0)) {
    throw Error("reprojectionSqrtInformation: pixel sigma must be positive and finite (got " +
                std::to_string(sigma_px) + " px)");
  }
  return Eigen::Matrix2d::Identity() / sigma_px;
}

ReprojectionFactor* ReprojectionFactor::Create(const calib::PinholeRadtan& camera, const SE3& T_B_C,
                                               const Eigen::Vector2d& px,
                                               const Eigen::Matrix2d& sqrt_information) {
  if (!px.allFinite()) throw Error("ReprojectionFactor: pixel is not finite");
  if (!sqrt_information.allFinite()) {
    throw Error("ReprojectionFactor: sqrt-information is not finite");
  }
  return new ReprojectionFactor(camera, T_B_C, px, sqrt_information);
}

bool ReprojectionFactor::Evaluate(double const* const* parameters, double* residuals,
                                  double** jacobians) const {
  const bool want = jacobians != nullptr && (jacobians[0] != nullptr || jacobians[1] != nullptr);
  Eigen::Vector2d r;
  ReprojectionJacobians J;
  // The block's quaternion normalised, as poseFromBlock does (no SE3 built: this runs thousands
  // of times per update).
  const Mat3 R_W_B = poseQuaternion(parameters[0]).normalized().toRotationMatrix();
  if (!reprojectionResidual(camera_, R_C_B_, t_B_C_, R_W_B, posePosition(parameters[0]),
                            Eigen::Map<const Vec3>(parameters[1]), px_, &r, want ? &J : nullptr)) {
    return false;
  }
  Eigen::Map<Eigen::Vector2d>{residuals} = sqrt_information_ * r;
  if (want) {
    if (jacobians[0] != nullptr) {
      const Eigen::Matrix<double, 2, 6> J_pose = sqrt_information_ * J.d_pose;
      poseTangentToAmbient(J_pose, parameters[0], jacobians[0]);
    }
    if (jacobians[1] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>>{jacobians[1]} =
          sqrt_information_ * J.d_point;
    }
  }
  return true;
}

bool ReprojectionFactor::whitened(const Mat3& R_W_B, const Vec3& p_W_B, const Vec3& p_W,
                                  Eigen::Vector2d* residual,
                                  ReprojectionJacobians* jacobians) const {
  Eigen::Vector2d r;
  if (!reprojectionResidual(camera_, R_C_B_, t_B_C_, R_W_B, p_W_B, p_W, px_, &r, jacobians)) {
    return false;
  }
  *residual = sqrt_information_ * r;
  if (jacobians != nullptr) {
    jacobians->d_pose = sqrt_information_ * jacobians->d_pose;
    jacobians->d_point = sqrt_information_ * jacobians->d_point;
  }
  return true;
}

}  // namespace quadvio::backend
