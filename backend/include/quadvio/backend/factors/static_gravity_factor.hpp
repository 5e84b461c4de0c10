#pragma once
// The static start's measurement as a factor on the first keyframe (docs/backend.md,
// "Initialisation"): over the initialisation window the mean specific force f_B equals
// R_W_B^T (0, 0, g) + b_a, with the standard deviation of that mean per axis. It couples attitude
// and accelerometer bias the way the data does (independent roll/pitch and bias prior sigmas
// cannot), so a short, vibrating IMU span later cannot tilt the start.
//   r = (f_B - b_a - R_W_B^T g_up) / sigma
// Blocks: pose [7] (ambient, PoseManifold), bias [6] (gyro, accel); AutoDiff.
#include <ceres/autodiff_cost_function.h>

#include "quadvio/core/geometry.hpp"

namespace quadvio::backend {

struct StaticGravityResidual {
  Vec3 f_B, inv_sigma;
  double gravity_m_s2;
  template <typename T>
  bool operator()(const T* pose, const T* bias, T* r) const {
    const Eigen::Quaternion<T> q(pose[6], pose[3], pose[4], pose[5]);
    const Eigen::Matrix<T, 3, 1> up_B =
        q.conjugate() * Eigen::Matrix<T, 3, 1>(T(0), T(0), T(gravity_m_s2));
    // Eigen's q * v assumes |q| = 1, and every point Ceres evaluates is on the manifold
    // (PoseManifold::Plus returns unit quaternions), so the division only removes rounding.
    for (int k = 0; k < 3; ++k) {
      r[k] = (T(f_B[k]) - bias[3 + k] - up_B[k] / q.squaredNorm()) * T(inv_sigma[k]);
    }
    return true;
  }
};

/// The residual for a mean specific force f_B with per-axis standard deviation sigma_m_s2
/// (throws quadvio::Error unless every sigma is positive and finite).
StaticGravityResidual makeStaticGravityResidual(const Vec3& f_B, const Vec3& sigma_m_s2,
                                                double gravity_m_s2);
Vec3 staticGravityResidual(const StaticGravityResidual& m, const double* pose, const double* bias);
ceres::CostFunction* createStaticGravityFactor(const StaticGravityResidual& m);

}  // namespace quadvio::backend
