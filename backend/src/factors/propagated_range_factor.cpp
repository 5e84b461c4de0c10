#include "quadvio/backend/factors/propagated_range_factor.hpp"

#include <cmath>
#include <string>

#include "quadvio/backend/factors/range_factor.hpp"
#include "quadvio/backend/pose_manifold.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {

bool propagatedRangeResidual(const ImuPreintegration& pre, const SE3& T_W_B_i, const Vec3& v_W_i,
                             const ImuBias& bias_i, const SE3& T_B_U, double range_m,
                             double* residual, PropagatedRangeJacobians* J) {
  const NavState t = pre.predict(T_W_B_i, v_W_i, bias_i);
  double h = 0.0;
  Eigen::Matrix<double, 1, 6> J_h;
  if (!predictRange(t.T_W_B, T_B_U, &h, J != nullptr ? &J_h : nullptr)) return false;
  *residual = h - range_m;
  if (J == nullptr) return true;

  // Chain rule through the prediction, tangent (dp_W, dtheta_B) at both ends:
  //  dtheta_i -> dtheta_t = dR(b)^T dtheta_i,  dp_t = -R_i [dp(b)]x dtheta_i;
  //  dv_i -> dp_t = dt dv_i;  db_g -> dtheta_t = Jr(dR_dbg db) dR_dbg, dp_t = R_i dp_dbg; db_a ->
  //  R_i dp_dba.
  const Vec3 dbg = bias_i.gyro_rad_s - pre.linearisationBias().gyro_rad_s;
  const Mat3 R_i = T_W_B_i.rotationMatrix();
  const Mat3 dR_T = pre.correctedDeltaR(bias_i).toRotationMatrix().transpose();
  const Vec3 dp = pre.correctedDeltaP(bias_i);
  const Eigen::RowVector3d J_p = J_h.head<3>();
  const Eigen::RowVector3d J_th = J_h.tail<3>();
  J->d_pose_i.head<3>() = J_p;
  J->d_pose_i.tail<3>() = -J_p * R_i * hat(dp) + J_th * dR_T;
  J->d_vel_i = J_p * pre.deltaTime_s();
  J->d_bias_i.head<3>() =
      J_p * R_i * pre.dp_dbg() + J_th * rightJacobianSO3(pre.dR_dbg() * dbg) * pre.dR_dbg();
  J->d_bias_i.tail<3>() = J_p * R_i * pre.dp_dba();
  return true;
}

PropagatedRangeFactor* PropagatedRangeFactor::Create(const RangeSample& sample,
                                                     double sqrt_information, const SE3& T_B_U,
                                                     const ImuPreintegration& i_to_t) {
  if (!sample.valid || !std::isfinite(sample.range_m)) {
    throw Error("PropagatedRangeFactor: invalid range sample at " + formatSeconds(sample.t_ns) +
                " s");
  }
  if (!(std::isfinite(sqrt_information) && sqrt_information > 0.0)) {
    throw Error("PropagatedRangeFactor: sqrt-information must be positive and finite (got " +
                std::to_string(sqrt_information) + ")");
  }
  if (i_to_t.numSamples() < 2 || i_to_t.endTime() != sample.t_ns) {
    throw Error("PropagatedRangeFactor: the preintegration must end at the range time " +
                formatSeconds(sample.t_ns) + " s (it ends at " + formatSeconds(i_to_t.endTime()) +
                " s)");
  }
  return new PropagatedRangeFactor(sample.range_m, sqrt_information, T_B_U, i_to_t);
}

bool PropagatedRangeFactor::Evaluate(double const* const* parameters, double* residuals,
                                     double** jacobians) const {
  PropagatedRangeJacobians J;
  double r = 0.0;
  const bool want = jacobians != nullptr;
  if (!propagatedRangeResidual(pre_, poseFromBlock(parameters[0]),
                               Eigen::Map<const Vec3>(parameters[1]), biasFromBlock(parameters[2]),
                               T_B_U_, range_m_, &r, want ? &J : nullptr)) {
    return false;
  }
  residuals[0] = sqrt_information_ * r;
  if (!want) return true;
  if (jacobians[0] != nullptr) {
    poseTangentToAmbient((sqrt_information_ * J.d_pose_i).eval(), parameters[0], jacobians[0]);
  }
  if (jacobians[1] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 1, 3>>{jacobians[1]} = sqrt_information_ * J.d_vel_i;
  }
  if (jacobians[2] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 1, 6>>{jacobians[2]} = sqrt_information_ * J.d_bias_i;
  }
  return true;
}

}  // namespace quadvio::backend
