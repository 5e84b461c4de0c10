#include "quadvio/backend/factors/imu_factor.hpp"

#include "quadvio/backend/pose_manifold.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {

Vec9 imuResidual(const ImuPreintegration& m, const SE3& T_W_B_i, const Vec3& v_W_i,
                 const ImuBias& bias_i, const SE3& T_W_B_j, const Vec3& v_W_j,
                 ImuResidualJacobians* J) {
  const double T = m.deltaTime_s();
  const Vec3& g = m.options().gravity_W;
  const Vec3 dbg = bias_i.gyro_rad_s - m.linearisationBias().gyro_rad_s;
  const Vec3 dba = bias_i.accel_m_s2 - m.linearisationBias().accel_m_s2;

  const Mat3 R_i = T_W_B_i.rotationMatrix();
  const Mat3 R_iT = R_i.transpose();
  const Quat& q_i = T_W_B_i.quaternion();
  const Quat& q_j = T_W_B_j.quaternion();
  const Vec3 corr_phi = m.dR_dbg() * dbg;
  const Quat dR_corr = m.deltaR() * expSO3(corr_phi);
  const Quat err_q = dR_corr.conjugate() * q_i.conjugate() * q_j;
  const Vec3 w_v = v_W_j - v_W_i - g * T;
  const Vec3 w_p = T_W_B_j.translation() - T_W_B_i.translation() - v_W_i * T - 0.5 * g * T * T;

  Vec9 r;
  r.segment<3>(0) = logSO3(err_q);
  r.segment<3>(3) = R_iT * w_v - (m.deltaV() + m.dv_dbg() * dbg + m.dv_dba() * dba);
  r.segment<3>(6) = R_iT * w_p - (m.deltaP() + m.dp_dbg() * dbg + m.dp_dba() * dba);
  if (J == nullptr) return r;

  const Mat3 Jr_inv = rightJacobianInvSO3(r.segment<3>(0));
  const Mat3 E_T = err_q.toRotationMatrix().transpose();
  const Mat3 R_jT_R_i = (q_j.conjugate() * q_i).toRotationMatrix();

  J->d_pose_i.setZero();
  J->d_pose_i.block<3, 3>(0, 3) = -Jr_inv * R_jT_R_i;
  J->d_pose_i.block<3, 3>(3, 3) = hat(R_iT * w_v);
  J->d_pose_i.block<3, 3>(6, 0) = -R_iT;
  J->d_pose_i.block<3, 3>(6, 3) = hat(R_iT * w_p);

  J->d_vel_i.setZero();
  J->d_vel_i.block<3, 3>(3, 0) = -R_iT;
  J->d_vel_i.block<3, 3>(6, 0) = -R_iT * T;

  J->d_bias_i.setZero();
  J->d_bias_i.block<3, 3>(0, 0) = -Jr_inv * E_T * rightJacobianSO3(corr_phi) * m.dR_dbg();
  J->d_bias_i.block<3, 3>(3, 0) = -m.dv_dbg();
  J->d_bias_i.block<3, 3>(3, 3) = -m.dv_dba();
  J->d_bias_i.block<3, 3>(6, 0) = -m.dp_dbg();
  J->d_bias_i.block<3, 3>(6, 3) = -m.dp_dba();

  J->d_pose_j.setZero();
  J->d_pose_j.block<3, 3>(0, 3) = Jr_inv;
  J->d_pose_j.block<3, 3>(6, 0) = R_iT;

  J->d_vel_j.setZero();
  J->d_vel_j.block<3, 3>(3, 0) = R_iT;
  return r;
}

ImuFactor* ImuFactor::Create(const ImuPreintegration& preintegration,
                             const Mat9& sqrt_information) {
  if (!sqrt_information.allFinite()) throw Error("ImuFactor: sqrt-information is not finite");
  if (preintegration.numSamples() < 2) {
    throw Error("ImuFactor: the preintegration holds fewer than two IMU samples");
  }
  return new ImuFactor(preintegration, sqrt_information);
}

ImuFactor* ImuFactor::Create(const ImuPreintegration& preintegration) {
  return Create(preintegration, preintegration.sqrtInformation());
}

bool ImuFactor::Evaluate(double const* const* parameters, double* residuals,
                         double** jacobians) const {
  const SE3 T_W_B_i = poseFromBlock(parameters[0]);
  const Eigen::Map<const Vec3> v_i(parameters[1]);
  const ImuBias b_i = biasFromBlock(parameters[2]);
  const SE3 T_W_B_j = poseFromBlock(parameters[3]);
  const Eigen::Map<const Vec3> v_j(parameters[4]);

  const bool want = jacobians != nullptr;
  ImuResidualJacobians J;
  const Vec9 r = imuResidual(preintegration_, T_W_B_i, v_i, b_i, T_W_B_j, v_j, want ? &J : nullptr);
  Eigen::Map<Vec9>{residuals} = sqrt_information_ * r;
  if (!want) return true;

  // Ceres wants ambient Jacobians; J_tangent * MinusJacobian (poseTangentToAmbient) has
  // J_tangent as its product with PoseManifold::PlusJacobian, which is all the solver uses.
  using Jac9x3 = Eigen::Matrix<double, 9, 3, Eigen::RowMajor>;
  using Jac9x6 = Eigen::Matrix<double, 9, 6, Eigen::RowMajor>;
  if (jacobians[0] != nullptr) {
    poseTangentToAmbient((sqrt_information_ * J.d_pose_i).eval(), parameters[0], jacobians[0]);
  }
  if (jacobians[1] != nullptr) Eigen::Map<Jac9x3>{jacobians[1]} = sqrt_information_ * J.d_vel_i;
  if (jacobians[2] != nullptr) Eigen::Map<Jac9x6>{jacobians[2]} = sqrt_information_ * J.d_bias_i;
  if (jacobians[3] != nullptr) {
    poseTangentToAmbient((sqrt_information_ * J.d_pose_j).eval(), parameters[3], jacobians[3]);
  }
  if (jacobians[4] != nullptr) Eigen::Map<Jac9x3>{jacobians[4]} = sqrt_information_ * J.d_vel_j;
  return true;
}

}  // namespace quadvio::backend
