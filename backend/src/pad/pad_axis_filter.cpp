// The pad estimator's per-axis Kalman step (pad_axis_filter.hpp).
#include "quadvio/backend/pad/pad_axis_filter.hpp"

namespace quadvio::backend {

Eigen::Matrix3d padAxisTransition(double dt) {
  // p' = v, v' = a_meas - b, b' = w_b: exact discretisation for a held acceleration.
  Eigen::Matrix3d F;
  F << 1.0, dt, -0.5 * dt * dt, 0.0, 1.0, -dt, 0.0, 0.0, 1.0;
  return F;
}

Eigen::Matrix3d padAxisProcessNoise(double dt, double accel_noise_m_s2,
                                    double accel_bias_walk_m_s3) {
  const double qa = accel_noise_m_s2 * accel_noise_m_s2;
  const double qb = accel_bias_walk_m_s3 * accel_bias_walk_m_s3;
  Eigen::Matrix3d Q = Eigen::Matrix3d::Zero();
  Q(0, 0) = qa * dt * dt * dt / 3.0;
  Q(0, 1) = Q(1, 0) = qa * dt * dt / 2.0;
  Q(1, 1) = qa * dt;
  Q(2, 2) = qb * dt;
  return Q;
}

void predictPadAxis(const Eigen::Matrix3d& F, const Eigen::Matrix3d& Q, double dt, double a,
                    PadAxisState* ax) {
  ax->x = F * ax->x + Eigen::Vector3d(0.5 * dt * dt, dt, 0.0) * a;
  ax->P = F * ax->P * F.transpose() + Q;
}

bool updatePadAxis(int k, double z, double var, double gate, bool force, PadAxisState* a) {
  const double innovation = z - a->x[k];
  const double S = a->P(k, k) + var;
  if (!force && gate > 0.0 && innovation * innovation > gate * gate * S) return false;
  const Eigen::Vector3d K = a->P.col(k) / S;
  a->x += K * innovation;
  // Joseph form for (I - K H) P (I - K H)^T + K R K^T, symmetric by construction.
  Eigen::Matrix3d IKH = Eigen::Matrix3d::Identity();
  IKH.col(k) -= K;
  a->P = IKH * a->P * IKH.transpose() + K * var * K.transpose();
  return true;
}

}  // namespace quadvio::backend
