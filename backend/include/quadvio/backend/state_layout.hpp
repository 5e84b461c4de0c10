#pragma once
// Parameter-block layouts shared by every factor and by the sliding window (docs/backend.md).
// Each keyframe k owns three Ceres parameter blocks:
//
//   pose_k  [7]  ambient (p_W_B.x, p_W_B.y, p_W_B.z, q_W_B.x, q_W_B.y, q_W_B.z, q_W_B.w)
//                tangent (dp_W [3], dtheta_B [3]) on PoseManifold:
//                  p <- p + dp (world frame),  R <- R Exp(dtheta) (right perturbation, as core)
//   vel_k   [3]  v_W_B in m/s, plain Euclidean block
//   bias_k  [6]  (b_g [rad/s] (3), b_a [m/s^2] (3)), plain Euclidean block
//
// The tangent order (position, rotation) of the pose followed by velocity and biases is the order
// of StateEstimate::covariance, so a window's marginal covariance maps to it without permutation.
#include "quadvio/core/constants.hpp"
#include "quadvio/core/geometry.hpp"

namespace quadvio::backend {

inline constexpr int kPoseAmbientSize = 7;
inline constexpr int kPoseTangentSize = 6;
inline constexpr int kPosePositionOffset = 0;    ///< p_W_B in the pose block
inline constexpr int kPoseQuaternionOffset = 3;  ///< q_W_B (x, y, z, w) in the pose block
inline constexpr int kVelocitySize = 3;
inline constexpr int kBiasSize = 6;
inline constexpr int kBiasGyroOffset = 0;
inline constexpr int kBiasAccelOffset = 3;
/// One window state: pose, velocity and bias.
inline constexpr int kStateTangentSize = kPoseTangentSize + kVelocitySize + kBiasSize;  // 15
inline constexpr int kStateAmbientSize = kPoseAmbientSize + kVelocitySize + kBiasSize;  // 16

inline Vec3 gravityW(double gravity_m_s2 = kGravity_m_s2) {
  return Vec3(0.0, 0.0, -gravity_m_s2);
}

/// IMU biases; the bias block stores (gyro_rad_s, accel_m_s2).
struct ImuBias {
  Vec3 gyro_rad_s = Vec3::Zero();
  Vec3 accel_m_s2 = Vec3::Zero();
};

/// Views on raw parameter blocks (no copies kept: the block is the one state).
inline Eigen::Map<const Vec3> posePosition(const double* pose) {
  return Eigen::Map<const Vec3>(pose + kPosePositionOffset);
}
inline Eigen::Map<const Quat> poseQuaternion(const double* pose) {
  return Eigen::Map<const Quat>(pose + kPoseQuaternionOffset);
}
inline SE3 poseFromBlock(const double* pose) {
  return SE3(poseQuaternion(pose), posePosition(pose));
}
inline void poseToBlock(const SE3& T_W_B, double* pose) {
  Eigen::Map<Vec3>(pose + kPosePositionOffset) = T_W_B.translation();
  Eigen::Map<Quat>(pose + kPoseQuaternionOffset) = T_W_B.quaternion();
}
inline ImuBias biasFromBlock(const double* bias) {
  return {Eigen::Map<const Vec3>(bias + kBiasGyroOffset),
          Eigen::Map<const Vec3>(bias + kBiasAccelOffset)};
}
inline void biasToBlock(const ImuBias& b, double* bias) {
  Eigen::Map<Vec3>(bias + kBiasGyroOffset) = b.gyro_rad_s;
  Eigen::Map<Vec3>(bias + kBiasAccelOffset) = b.accel_m_s2;
}

/// A pose with its tangent-space increment applied (the retraction of PoseManifold):
/// p + dp, R Exp(dtheta).
SE3 boxPlus(const SE3& T_W_B, const Vec6& delta);
/// Inverse of boxPlus: (p_b - p_a, Log(R_a^T R_b)).
Vec6 boxMinus(const SE3& T_W_B_b, const SE3& T_W_B_a);

}  // namespace quadvio::backend
