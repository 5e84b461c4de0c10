#pragma once
// Stereo reprojection factor: a landmark, parameterised as a 3-D point p_W in the world frame,
// observed at pixel `px` by camera c (C0 left or C1 right) of the rig on keyframe k:
//   p_B = R_W_B^T (p_W - p_W_B),  p_C = T_C_B p_B,  r = project_c(p_C) - px
// with T_C_B = T_B_C^-1 (T_B_C0 for the left camera, T_B_C0 T_C0_C1 for the right one) and
// project_c the PinholeRadtan model (5.13)-(5.16). One factor per camera observation, so a stereo
// observation is two factors sharing the landmark block. docs/backend.md says why 3-D points.
// Blocks: pose_k [7] (state_layout.hpp), landmark p_W [3].
#include <ceres/sized_cost_function.h>

#include "quadvio/calib/camera.hpp"
#include "quadvio/core/geometry.hpp"

namespace quadvio::backend {

/// Tangent-space Jacobians of the (unwhitened) reprojection residual.
struct ReprojectionJacobians {
  Eigen::Matrix<double, 2, 6> d_pose;   ///< w.r.t. (dp_W, dtheta_B)
  Eigen::Matrix<double, 2, 3> d_point;  ///< w.r.t. p_W
};

/// Smallest depth (m) along the camera's z at which a landmark counts as in front of it.
inline constexpr double kMinLandmarkDepthM = 1e-3;

/// r = project(T_C_B T_W_B^-1 p_W) - px (pixels). Returns false (outputs untouched) when the
/// point is not in front of the camera (depth below kMinLandmarkDepthM).
bool reprojectionResidual(const calib::PinholeRadtan& camera, const SE3& T_B_C, const SE3& T_W_B,
                          const Vec3& p_W, const Eigen::Vector2d& px, Eigen::Vector2d* residual,
                          ReprojectionJacobians* jacobians = nullptr);

/// The same with the rotations as matrices (R_C_B = R_B_C^T, t_B_C the camera's position in B,
/// R_W_B, p_W_B the body pose), for the factor, which keeps R_C_B between evaluations.
bool reprojectionResidual(const calib::PinholeRadtan& camera, const Mat3& R_C_B, const Vec3& t_B_C,
                          const Mat3& R_W_B, const Vec3& p_W_B, const Vec3& p_W,
                          const Eigen::Vector2d& px, Eigen::Vector2d* residual,
                          ReprojectionJacobians* jacobians = nullptr);

/// sqrt-information of a pixel measurement with isotropic noise sigma_px (pixels): I / sigma.
/// Throws quadvio::Error unless sigma_px is positive and finite.
Eigen::Matrix2d reprojectionSqrtInformation(double sigma_px);

class ReprojectionFactor final : public ceres::SizedCostFunction<2, 7, 3> {
 public:
  /// `T_B_C` maps points of the observing camera into the body frame. Throws quadvio::Error for
  /// a non-finite pixel or sqrt-information.
  static ReprojectionFactor* Create(const calib::PinholeRadtan& camera, const SE3& T_B_C,
                                    const Eigen::Vector2d& px,
                                    const Eigen::Matrix2d& sqrt_information);

  /// Fails the evaluation (Ceres rejects the step) when the point is behind the camera.
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
  /// The whitened residual at the body pose (R_W_B, p_W_B) and p_W, and, when `jacobians` is
  /// given, its whitened tangent-space Jacobians there (for first-estimate Jacobians).
  bool whitened(const Mat3& R_W_B, const Vec3& p_W_B, const Vec3& p_W, Eigen::Vector2d* residual,
                ReprojectionJacobians* jacobians) const;

 private:
  ReprojectionFactor(const calib::PinholeRadtan& camera, const SE3& T_B_C,
                     const Eigen::Vector2d& px, const Eigen::Matrix2d& sqrt_information)
      : camera_(camera),
        R_C_B_(T_B_C.rotationMatrix().transpose()),
        t_B_C_(T_B_C.translation()),
        px_(px),
        sqrt_information_(sqrt_information) {}

  calib::PinholeRadtan camera_;
  Mat3 R_C_B_;
  Vec3 t_B_C_;
  Eigen::Vector2d px_;
  Eigen::Matrix2d sqrt_information_;
};

}  // namespace quadvio::backend
