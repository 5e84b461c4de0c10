#pragma once
// No-motion factor at a detected standstill: the newest frame has not moved from the last
// keyframe (docs/backend.md, "Standstill detection"),
//   r = ((p_j - p_i) / sigma_p, 2 vec(q_i^-1 q_j) / sigma_theta),
// the small-angle rotation difference (standstills are small angles). Blocks: pose_i [7],
// pose_j [7] (ambient, PoseManifold); AutoDiff, and Ceres multiplies by the manifold's
// PlusJacobian.
#include <ceres/autodiff_cost_function.h>

#include "quadvio/core/geometry.hpp"

namespace quadvio::backend {

struct NoMotionResidual {
  double inv_sigma_p, inv_sigma_theta;
  template <typename T>
  bool operator()(const T* pose_i, const T* pose_j, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = (pose_j[k] - pose_i[k]) * T(inv_sigma_p);
    const Eigen::Quaternion<T> qi(pose_i[6], pose_i[3], pose_i[4], pose_i[5]);
    const Eigen::Quaternion<T> qj(pose_j[6], pose_j[3], pose_j[4], pose_j[5]);
    Eigen::Quaternion<T> d = qi.conjugate() * qj;
    const T sign = d.w() < T(0) ? T(-1) : T(1);
    const T n = d.norm();
    for (int k = 0; k < 3; ++k) r[3 + k] = T(2) * sign * d.vec()[k] / n * T(inv_sigma_theta);
    return true;
  }
};

/// The whitened residual of two poses (p, q as PoseManifold's ambient block [px py pz qx qy qz
/// qw]).
Eigen::Matrix<double, 6, 1> noMotionResidual(const double* pose_i, const double* pose_j,
                                             double sigma_p_m, double sigma_theta_rad);

/// Throws quadvio::Error unless both sigmas are positive and finite.
ceres::CostFunction* createNoMotionFactor(double sigma_p_m, double sigma_theta_rad);

}  // namespace quadvio::backend
