#pragma once
// The pad estimator's Kalman mode per axis of W (pad_estimator.hpp, mode kalman; PX4's
// landing-target estimator design): the state (p, v, b_a) of one axis with
//   p' = v,  v' = a_meas - b_a + w_a,  b_a' = w_b
// (a_meas the accelerometer carried to W, held over the step; w_a, w_b white with densities
// accel_noise^2 and bias_walk^2), predicted by its exact discretisation and corrected by scalar
// measurements of p or v. The book's per-axis Kalman filter (7.31)-(7.35) is the same structure
// on (p, v) with the acceleration as input.
#include <Eigen/Core>

namespace quadvio::backend {

struct PadAxisState {
  bool initialised = false;
  Eigen::Vector3d x = Eigen::Vector3d::Zero();  ///< p (m), v (m/s), b_a (m/s^2)
  Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
};

/// F of a step of dt_s: [1 dt -dt^2/2; 0 1 -dt; 0 0 1].
Eigen::Matrix3d padAxisTransition(double dt_s);

/// Q of a step of dt_s: the acceleration noise integrated exactly on (p, v),
/// q_a [dt^3/3 dt^2/2; dt^2/2 dt] with q_a = accel_noise^2, and q_b dt on b_a with
/// q_b = bias_walk^2 (the bias walk's small coupling into p and v neglected).
Eigen::Matrix3d padAxisProcessNoise(double dt_s, double accel_noise_m_s2,
                                    double accel_bias_walk_m_s3);

/// x <- F x + (dt^2/2, dt, 0) a_m_s2, P <- F P F^T + Q.
void predictPadAxis(const Eigen::Matrix3d& F, const Eigen::Matrix3d& Q, double dt_s, double a_m_s2,
                    PadAxisState* axis);

/// Scalar update with H = e_k (k 0: position, 1: velocity), measurement z of variance var, the
/// covariance in Joseph form. Rejected (false, state unchanged) when gate_sigma > 0, not `force`,
/// and the innovation is beyond gate_sigma standard deviations of H P H^T + var.
bool updatePadAxis(int k, double z, double var, double gate_sigma, bool force, PadAxisState* axis);

}  // namespace quadvio::backend
