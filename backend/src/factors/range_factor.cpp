#include "quadvio/backend/factors/range_factor.hpp"

#include <algorithm>
#include <cmath>

#include "quadvio/backend/pose_manifold.hpp"
#include "quadvio/backend/state_layout.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {

bool predictRange(const SE3& T_W_B, const SE3& T_B_U, double* range_m,
                  Eigen::Matrix<double, 1, 6>* J) {
  const Mat3 R = T_W_B.rotationMatrix();
  const Vec3& t_B_U = T_B_U.translation();
  const Vec3 u_B = T_B_U.quaternion() * Vec3::UnitZ();  // beam direction in B
  const Vec3 p = T_W_B.translation() + R * t_B_U;
  const Vec3 d = R * u_B;
  if (!(d.z() < -1e-9) || !(p.z() > 0.0)) return false;
  const double h = -p.z() / d.z();
  *range_m = h;
  if (J != nullptr) {
    // p(dp, dtheta) = p + dp - R [t]x dtheta;  d(dtheta) = d - R [u]x dtheta.
    const Eigen::RowVector3d dp_z_dtheta = -(R * hat(t_B_U)).row(2);
    const Eigen::RowVector3d dd_z_dtheta = -(R * hat(u_B)).row(2);
    J->setZero();
    (*J)(0, 2) = -1.0 / d.z();
    J->tail<3>() = -dp_z_dtheta / d.z() + (p.z() / (d.z() * d.z())) * dd_z_dtheta;
  }
  return true;
}

RangeGate gateRange(const RangeSample& sample, const SE3& T_W_B, const SE3& T_B_U,
                    const RangeFactorOptions& o, const Mat6* pose_covariance) {
  if (!(o.sigma_m > 0.0) || !(o.gate_chi2 > 0.0) || !(o.min_range_m < o.max_range_m)) {
    throw Error("gateRange: options need sigma_m > 0, gate_chi2 > 0 and min_range_m < max_range_m");
  }
  RangeGate g;
  if (!sample.valid) {
    g.reason = "no echo (sample marked invalid)";
    return g;
  }
  if (!std::isfinite(sample.range_m) || sample.range_m < o.min_range_m ||
      sample.range_m > o.max_range_m) {
    g.reason = "range " + std::to_string(sample.range_m) + " m outside [" +
               std::to_string(o.min_range_m) + ", " + std::to_string(o.max_range_m) + "] m";
    return g;
  }
  const Vec3 d = T_W_B.quaternion() * (T_B_U.quaternion() * Vec3::UnitZ());
  const double tilt = std::acos(std::clamp(-d.z(), -1.0, 1.0));
  if (tilt > o.max_tilt_rad) {
    g.reason = "beam tilt " + std::to_string(tilt) + " rad above max_tilt_rad " +
               std::to_string(o.max_tilt_rad);
    return g;
  }
  double h = 0.0;
  Eigen::Matrix<double, 1, 6> J;
  if (!predictRange(T_W_B, T_B_U, &h, &J)) {
    g.reason = "sensor not above the floor z = 0";
    return g;
  }
  double var = o.sigma_m * o.sigma_m;
  if (pose_covariance != nullptr) var += (J * (*pose_covariance) * J.transpose())(0, 0);
  const double r = h - sample.range_m;
  g.normalised_innovation_squared = r * r / var;
  if (g.normalised_innovation_squared > o.gate_chi2) {
    g.reason = "normalised innovation " + std::to_string(g.normalised_innovation_squared) +
               " above gate_chi2 " + std::to_string(o.gate_chi2);
    return g;
  }
  g.outlier = false;
  return g;
}

RangeFactor* RangeFactor::Create(const RangeSample& sample, double sqrt_information,
                                 const SE3& T_B_U) {
  if (!sample.valid || !std::isfinite(sample.range_m)) {
    throw Error("RangeFactor: invalid range sample at " + formatSeconds(sample.t_ns) + " s");
  }
  if (!(std::isfinite(sqrt_information) && sqrt_information > 0.0)) {
    throw Error("RangeFactor: sqrt-information must be positive and finite (got " +
                std::to_string(sqrt_information) + ")");
  }
  return new RangeFactor(sample.range_m, sqrt_information, T_B_U);
}

bool RangeFactor::Evaluate(double const* const* parameters, double* residuals,
                           double** jacobians) const {
  double h = 0.0;
  Eigen::Matrix<double, 1, 6> J;
  const bool want = jacobians != nullptr && jacobians[0] != nullptr;
  if (!predictRange(poseFromBlock(parameters[0]), T_B_U_, &h, want ? &J : nullptr)) return false;
  residuals[0] = sqrt_information_ * (h - range_m_);
  if (want) {
    poseTangentToAmbient((sqrt_information_ * J).eval(), parameters[0], jacobians[0]);
  }
  return true;
}

}  // namespace quadvio::backend
