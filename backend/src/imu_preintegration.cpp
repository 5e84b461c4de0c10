#include "quadvio/backend/imu_preintegration.hpp"

#include <optional>

#include <algorithm>
#include <cmath>
#include <string>

#include "quadvio/core/error.hpp"

namespace quadvio::backend {
namespace {

bool positiveFinite(double x) {
  return std::isfinite(x) && x > 0.0;
}

}  // namespace

ImuSample interpolateImu(const ImuSample& a, const ImuSample& b, Timestamp t_ns) {
  if (b.t_ns <= a.t_ns) return a;
  const double alpha = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  ImuSample s;
  s.t_ns = t_ns;
  s.gyro_rad_s = (1.0 - alpha) * a.gyro_rad_s + alpha * b.gyro_rad_s;
  s.accel_m_s2 = (1.0 - alpha) * a.accel_m_s2 + alpha * b.accel_m_s2;
  return s;
}

ImuPreintegration::ImuPreintegration(const ImuNoiseParams& noise, const ImuBias& linearisation_bias,
                                     const PreintegrationOptions& options)
    : noise_(noise), bias_lin_(linearisation_bias), options_(options) {
  if (!positiveFinite(noise.gyro_noise_density) || !positiveFinite(noise.accel_noise_density) ||
      !positiveFinite(noise.gyro_random_walk) || !positiveFinite(noise.accel_random_walk)) {
    throw Error(
        "ImuPreintegration: every IMU noise density must be positive and finite (got gyro " +
        std::to_string(noise.gyro_noise_density) + " rad/s/sqrt(Hz), accel " +
        std::to_string(noise.accel_noise_density) + " m/s^2/sqrt(Hz), gyro walk " +
        std::to_string(noise.gyro_random_walk) + ", accel walk " +
        std::to_string(noise.accel_random_walk) + ")");
  }
  if (!linearisation_bias.gyro_rad_s.allFinite() || !linearisation_bias.accel_m_s2.allFinite()) {
    throw Error("ImuPreintegration: linearisation bias is not finite");
  }
  if (!options.gravity_W.allFinite() || !(options.reintegrate_gyro_bias_rad_s > 0.0) ||
      !(options.reintegrate_accel_bias_m_s2 > 0.0)) {
    throw Error(
        "ImuPreintegration: options need a finite gravity and positive re-integration thresholds");
  }
}

ImuPreintegration ImuPreintegration::between(const std::vector<ImuSample>& samples,
                                             Timestamp t_start_ns, Timestamp t_end_ns,
                                             const ImuNoiseParams& noise,
                                             const ImuBias& linearisation_bias,
                                             const PreintegrationOptions& options) {
  if (t_end_ns <= t_start_ns) {
    throw Error("ImuPreintegration::between: empty interval [" + formatSeconds(t_start_ns) + ", " +
                formatSeconds(t_end_ns) + "] s");
  }
  if (samples.empty() || samples.front().t_ns > t_start_ns || samples.back().t_ns < t_end_ns) {
    throw Error("ImuPreintegration::between: IMU samples do not cover [" +
                formatSeconds(t_start_ns) + ", " + formatSeconds(t_end_ns) + "] s");
  }
  ImuPreintegration pre(noise, linearisation_bias, options);
  // First sample at or after t_start (binary search: the buffer may be long).
  auto it = std::lower_bound(samples.begin(), samples.end(), t_start_ns,
                             [](const ImuSample& s, Timestamp t) { return s.t_ns < t; });
  // Across a gap in the samples (a lost stretch of IMU data: longer than kMaxImuStepNs) the
  // step is cut into equal parts on the line between the two samples around it, as the
  // integration interpolates anyway: one step alone over a span has a singular covariance
  // (its dp and dv come from the same noise), and a span inside a gap would be one step.
  const auto feed = [&pre](const ImuSample& s, const std::optional<ImuSample>& prev) {
    if (prev && s.t_ns - prev->t_ns > kMaxImuStepNs) {
      const Timestamp span = s.t_ns - prev->t_ns;
      const Timestamp parts = (span + kMaxImuStepNs - 1) / kMaxImuStepNs;
      for (Timestamp k = 1; k < parts; ++k) {
        pre.integrate(interpolateImu(*prev, s, prev->t_ns + span * k / parts));
      }
    }
    pre.integrate(s);
  };
  std::optional<ImuSample> prev;
  prev = it->t_ns == t_start_ns ? *it : interpolateImu(*(it - 1), *it, t_start_ns);
  pre.integrate(*prev);
  for (; it != samples.end() && it->t_ns < t_end_ns; ++it) {
    if (it->t_ns > t_start_ns) {
      feed(*it, prev);
      prev = *it;
    }
  }
  feed(it->t_ns == t_end_ns ? *it : interpolateImu(*(it - 1), *it, t_end_ns), prev);
  return pre;
}

void ImuPreintegration::reset() {
  dt_s_ = 0.0;
  dR_ = Quat::Identity();
  dv_.setZero();
  dp_.setZero();
  cov_.setZero();
  dR_dbg_.setZero();
  dv_dbg_.setZero();
  dv_dba_.setZero();
  dp_dbg_.setZero();
  dp_dba_.setZero();
}

void ImuPreintegration::integrate(const ImuSample& sample) {
  if (!sample.gyro_rad_s.allFinite() || !sample.accel_m_s2.allFinite()) {
    throw Error("ImuPreintegration: non-finite IMU sample at " + formatSeconds(sample.t_ns) + " s");
  }
  if (!samples_.empty()) {
    if (sample.t_ns <= samples_.back().t_ns) {
      throw Error("ImuPreintegration: IMU time not increasing (" + formatSeconds(sample.t_ns) +
                  " s after " + formatSeconds(samples_.back().t_ns) + " s)");
    }
    step(samples_.back(), sample);
  }
  samples_.push_back(sample);
}

void ImuPreintegration::reintegrate(const ImuBias& bias) {
  bias_lin_ = bias;
  reset();
  for (size_t k = 1; k < samples_.size(); ++k) step(samples_[k - 1], samples_[k]);
}

bool ImuPreintegration::needsReintegration(const ImuBias& bias) const {
  return (bias.gyro_rad_s - bias_lin_.gyro_rad_s).norm() > options_.reintegrate_gyro_bias_rad_s ||
         (bias.accel_m_s2 - bias_lin_.accel_m_s2).norm() > options_.reintegrate_accel_bias_m_s2;
}

// One step from sample a to sample b. Error state e = (e_phi, e_v, e_p) with measured = true [+] e
// (so the IMU residual at the truth is -e and has the same covariance). Every line below is the
// exact derivative of the discrete update, which is what the bias-Jacobian test checks.
void ImuPreintegration::step(const ImuSample& a, const ImuSample& b) {
  const double dt = toSeconds(b.t_ns - a.t_ns);
  const double dt2 = dt * dt;
  const bool midpoint = options_.method == ImuIntegrationMethod::kMidpoint;

  const Vec3 w =
      (midpoint ? 0.5 * (a.gyro_rad_s + b.gyro_rad_s) : a.gyro_rad_s) - bias_lin_.gyro_rad_s;
  const Vec3 acc0 = a.accel_m_s2 - bias_lin_.accel_m_s2;
  const Vec3 acc1 = midpoint ? Vec3(b.accel_m_s2 - bias_lin_.accel_m_s2) : acc0;

  const Vec3 phi = w * dt;
  const Quat dR_step = expSO3(phi);
  const Mat3 dR_step_T = dR_step.toRotationMatrix().transpose();
  const Mat3 Jr = rightJacobianSO3(phi);
  const Mat3 R0 = dR_.toRotationMatrix();
  const Quat dR_next = (dR_ * dR_step).normalized();
  const Mat3 R1 = dR_next.toRotationMatrix();

  // Rotated acceleration over the step and its derivatives w.r.t. e_phi at k, e_phi at k+1 and
  // the accelerometer noise/bias.
  Vec3 acc_i;
  Mat3 d_acc_d_phi0, d_acc_d_phi1, d_acc_d_acc;
  if (midpoint) {
    acc_i = 0.5 * (R0 * acc0 + R1 * acc1);
    d_acc_d_phi0 = -0.5 * R0 * hat(acc0);
    d_acc_d_phi1 = -0.5 * R1 * hat(acc1);
    d_acc_d_acc = 0.5 * (R0 + R1);
  } else {
    acc_i = R0 * acc0;
    d_acc_d_phi0 = -R0 * hat(acc0);
    d_acc_d_phi1.setZero();
    d_acc_d_acc = R0;
  }

  // Covariance [F(62)-(63)]: e_{k+1} = A e_k + B_g n_g + B_a n_a, with the discrete noise of a
  // sample averaging over dt: Sigma_d = sigma_c^2 / dt.
  //   A = [Phi 0 0; Av I 0; Ap dt*I I],  B_g = [Jr dt; Gv; Gp],  B_a = [0; Hv; Hp].
  // A Sigma A^T is formed block by block (18 3x3 products instead of two dense 9x9 ones).
  const Mat3& Phi = dR_step_T;
  const Mat3 d_acc_d_e0 = d_acc_d_phi0 + d_acc_d_phi1 * dR_step_T;
  const Mat3 Av = d_acc_d_e0 * dt;
  const Mat3 Ap = 0.5 * d_acc_d_e0 * dt2;
  const Mat3 Gr = Jr * dt;
  const Mat3 Gv = d_acc_d_phi1 * Gr * dt;
  const Mat3 Gp = 0.5 * dt * Gv;
  const Mat3 Hv = d_acc_d_acc * dt;
  const Mat3 Hp = 0.5 * dt * Hv;
  const double var_g = noise_.gyro_noise_density * noise_.gyro_noise_density / dt;
  const double var_a = noise_.accel_noise_density * noise_.accel_noise_density / dt;

  Eigen::Matrix<double, 9, 9> M;  // A Sigma
  for (int c = 0; c < 3; ++c) {
    const auto C0 = cov_.block<3, 3>(0, 3 * c);
    const auto C1 = cov_.block<3, 3>(3, 3 * c);
    const auto C2 = cov_.block<3, 3>(6, 3 * c);
    M.block<3, 3>(0, 3 * c) = Phi * C0;
    M.block<3, 3>(3, 3 * c) = Av * C0 + C1;
    M.block<3, 3>(6, 3 * c) = Ap * C0 + dt * C1 + C2;
  }
  for (int r = 0; r < 3; ++r) {  // (A Sigma) A^T
    const auto M0 = M.block<3, 3>(3 * r, 0);
    const auto M1 = M.block<3, 3>(3 * r, 3);
    const auto M2 = M.block<3, 3>(3 * r, 6);
    cov_.block<3, 3>(3 * r, 0) = M0 * Phi.transpose();
    cov_.block<3, 3>(3 * r, 3) = M0 * Av.transpose() + M1;
    cov_.block<3, 3>(3 * r, 6) = M0 * Ap.transpose() + dt * M1 + M2;
  }
  const Mat3 GrGr = var_g * Gr * Gr.transpose();
  cov_.block<3, 3>(0, 0) += GrGr;
  cov_.block<3, 3>(0, 3) += var_g * Gr * Gv.transpose();
  cov_.block<3, 3>(0, 6) += var_g * Gr * Gp.transpose();
  cov_.block<3, 3>(3, 3) += var_g * Gv * Gv.transpose() + var_a * Hv * Hv.transpose();
  cov_.block<3, 3>(3, 6) += var_g * Gv * Gp.transpose() + var_a * Hv * Hp.transpose();
  cov_.block<3, 3>(6, 6) += var_g * Gp * Gp.transpose() + var_a * Hp * Hp.transpose();
  cov_.block<3, 3>(3, 0) = cov_.block<3, 3>(0, 3).transpose();
  cov_.block<3, 3>(6, 0) = cov_.block<3, 3>(0, 6).transpose();
  cov_.block<3, 3>(6, 3) = cov_.block<3, 3>(3, 6).transpose();

  // Bias Jacobians [F, App. B], old values on the right-hand side.
  const Mat3 dR_dbg_next = dR_step_T * dR_dbg_ - Jr * dt;
  const Mat3 d_acc_d_bg = d_acc_d_phi0 * dR_dbg_ + d_acc_d_phi1 * dR_dbg_next;
  dp_dbg_ += dv_dbg_ * dt + 0.5 * d_acc_d_bg * dt2;
  dp_dba_ += dv_dba_ * dt - 0.5 * d_acc_d_acc * dt2;
  dv_dbg_ += d_acc_d_bg * dt;
  dv_dba_ -= d_acc_d_acc * dt;
  dR_dbg_ = dR_dbg_next;

  // Deltas [F(33)].
  dp_ += dv_ * dt + 0.5 * acc_i * dt2;
  dv_ += acc_i * dt;
  dR_ = dR_next;
  dt_s_ += dt;
}

Mat9 ImuPreintegration::sqrtInformation() const {
  const Mat9 info = cov_.inverse();
  Eigen::LLT<Mat9> llt(0.5 * (info + info.transpose()));
  if (samples_.size() < 2 || llt.info() != Eigen::Success || !info.allFinite()) {
    throw Error("ImuPreintegration: covariance is not positive definite (" +
                std::to_string(samples_.size()) + " samples over " + std::to_string(dt_s_) + " s)");
  }
  return llt.matrixU();
}

Quat ImuPreintegration::correctedDeltaR(const ImuBias& bias) const {
  return dR_ * expSO3(dR_dbg_ * (bias.gyro_rad_s - bias_lin_.gyro_rad_s));
}

Vec3 ImuPreintegration::correctedDeltaV(const ImuBias& bias) const {
  return dv_ + dv_dbg_ * (bias.gyro_rad_s - bias_lin_.gyro_rad_s) +
         dv_dba_ * (bias.accel_m_s2 - bias_lin_.accel_m_s2);
}

Vec3 ImuPreintegration::correctedDeltaP(const ImuBias& bias) const {
  return dp_ + dp_dbg_ * (bias.gyro_rad_s - bias_lin_.gyro_rad_s) +
         dp_dba_ * (bias.accel_m_s2 - bias_lin_.accel_m_s2);
}

NavState ImuPreintegration::predict(const SE3& T_W_B_i, const Vec3& v_W_i,
                                    const ImuBias& bias) const {
  const Quat& q_i = T_W_B_i.quaternion();
  const Vec3& g = options_.gravity_W;
  const double T = dt_s_;
  NavState s;
  s.T_W_B = SE3(q_i * correctedDeltaR(bias),
                T_W_B_i.translation() + v_W_i * T + 0.5 * g * T * T + q_i * correctedDeltaP(bias));
  s.v_W = v_W_i + g * T + q_i * correctedDeltaV(bias);
  return s;
}

}  // namespace quadvio::backend
