#include "quadvio/backend/filters/kalman_filter.hpp"

#include <cmath>
#include <sstream>

#include "quadvio/core/config.hpp"

namespace quadvio::backend {
namespace {

constexpr int kPos = 0, kVel = 1, kAcc = 2;  // offsets inside one axis block of (7.29)
int idx(int axis, int what) {
  return 3 * axis + what;
}

}  // namespace

KalmanFilterOptions KalmanFilterOptions::fromConfig(const ConfigNode& node) {
  node.requireOnlyKeys({"reference_rate_hz", "w_position_m2", "w_velocity_m2_s2",
                        "w_acceleration_m2_s4", "v_vo_m2", "v_accel_m2_s4", "v_ultrasonic_m2",
                        "p0_position_m2", "p0_velocity_m2_s2", "p0_acceleration_m2_s4",
                        "attitude_std_deg", "accel_update"});
  const KalmanFilterOptions d;
  KalmanFilterOptions o;
  o.reference_rate_hz = node.getDoubleOr("reference_rate_hz", d.reference_rate_hz, 0.1, 10000.0);
  // Q may be 0 on a state (then only P0 and the measurements move it); R must be positive.
  o.w_position_m2 = node.getDoubleOr("w_position_m2", d.w_position_m2, 0.0, 1e4);
  o.w_velocity_m2_s2 = node.getDoubleOr("w_velocity_m2_s2", d.w_velocity_m2_s2, 0.0, 1e4);
  o.w_acceleration_m2_s4 =
      node.getDoubleOr("w_acceleration_m2_s4", d.w_acceleration_m2_s4, 0.0, 1e4);
  o.v_vo_m2 = node.getDoubleOr("v_vo_m2", d.v_vo_m2, 1e-12, 1e4);
  o.v_accel_m2_s4 = node.getDoubleOr("v_accel_m2_s4", d.v_accel_m2_s4, 1e-12, 1e4);
  o.v_ultrasonic_m2 = node.getDoubleOr("v_ultrasonic_m2", d.v_ultrasonic_m2, 1e-12, 1e4);
  o.p0_position_m2 = node.getDoubleOr("p0_position_m2", d.p0_position_m2, 1e-12, 1e6);
  o.p0_velocity_m2_s2 = node.getDoubleOr("p0_velocity_m2_s2", d.p0_velocity_m2_s2, 1e-12, 1e6);
  o.p0_acceleration_m2_s4 =
      node.getDoubleOr("p0_acceleration_m2_s4", d.p0_acceleration_m2_s4, 1e-12, 1e6);
  o.attitude_std_deg = node.getDoubleOr("attitude_std_deg", d.attitude_std_deg, 0.0, 180.0);
  o.accel_update = node.getChoiceOr("accel_update", d.accel_update, {"per_sample", "per_vo"});
  return o;
}

std::string KalmanFilterOptions::describe() const {
  std::ostringstream os;
  os << "kalman: reference_rate_hz " << reference_rate_hz << ", w [" << w_position_m2 << ", "
     << w_velocity_m2_s2 << ", " << w_acceleration_m2_s4 << "] per reference step, v_vo_m2 "
     << v_vo_m2 << ", v_accel_m2_s4 " << v_accel_m2_s4 << ", v_ultrasonic_m2 " << v_ultrasonic_m2
     << ", p0 [" << p0_position_m2 << ", " << p0_velocity_m2_s2 << ", " << p0_acceleration_m2_s4
     << "], attitude_std_deg " << attitude_std_deg << ", accel_update " << accel_update << "\n";
  return os.str();
}

KalmanFilter::KalmanFilter(const KalmanFilterOptions& options, const BookFilterInputOptions& inputs)
    : BookFilterBase(inputs), options_(options) {}

std::string KalmanFilter::describe() const {
  return options_.describe() + inputOptions().describe();
}

KalmanFilter::Matrix9 KalmanFilter::transition(double T) {
  Matrix9 Phi = Matrix9::Zero();
  for (int a = 0; a < 3; ++a) {
    // A_{x,y,z} of (7.31).
    Phi.block<3, 3>(3 * a, 3 * a) << 1.0, T, 0.5 * T * T, 0.0, 1.0, T, 0.0, 0.0, 1.0;
  }
  return Phi;
}

KalmanFilter::Matrix9 KalmanFilter::processNoise(const KalmanFilterOptions& o, double dt_s) {
  const double steps = dt_s * o.reference_rate_hz;  // dt in reference (book) steps
  Matrix9 Q = Matrix9::Zero();
  for (int a = 0; a < 3; ++a) {
    Q(idx(a, kPos), idx(a, kPos)) = o.w_position_m2 * steps;
    Q(idx(a, kVel), idx(a, kVel)) = o.w_velocity_m2_s2 * steps;
    Q(idx(a, kAcc), idx(a, kAcc)) = o.w_acceleration_m2_s4 * steps;
  }
  return Q;
}

void KalmanFilter::predictTo(Timestamp t_ns) {
  const double dt = toSeconds(t_ns - t_ns_);
  if (dt <= 0.0) return;  // equal stamps: no motion (earlier stamps are refused by the base)
  // x[k]^- = Phi x[k-1], P[k]^- = Phi P Phi^T + Q (the equations after (7.45)).
  const Matrix9 Phi = transition(dt);
  x_ = Phi * x_;
  P_ = Phi * P_ * Phi.transpose() + processNoise(options_, dt);
  P_ = 0.5 * (P_ + P_.transpose());
  t_ns_ = t_ns;
}

void KalmanFilter::updateScalar(int index, double z, double r) {
  // K = P H^T (H P H^T + R)^-1, x = x + K (z - H x), with H selecting one state.
  const double S = P_(index, index) + r;
  const Vector9 K = P_.col(index) / S;
  x_ += K * (z - x_(index));
  // Joseph form (I - K H) P (I - K H)^T + K R K^T: stays symmetric positive definite.
  Matrix9 IKH = Matrix9::Identity();
  IKH.col(index) -= K;
  P_ = IKH * P_ * IKH.transpose() + r * K * K.transpose();
  P_ = 0.5 * (P_ + P_.transpose());
}

void KalmanFilter::onAccel(Timestamp t_ns, const Vec3& a_W_m_s2) {
  last_a_W_ = a_W_m_s2;
  if (!initialised()) return;
  if (options_.accel_update == "per_vo") {
    accel_sum_W_ += a_W_m_s2;  // used once, at the next VO step (7.45)
    ++accel_count_;
    return;
  }
  predictTo(t_ns);
  for (int a = 0; a < 3; ++a) updateScalar(idx(a, kAcc), a_W_m_s2[a], options_.v_accel_m2_s4);
}

void KalmanFilter::onHeight(Timestamp t_ns, double z_W_m) {
  if (!initialised()) return;
  predictTo(t_ns);
  updateScalar(idx(2, kPos), z_W_m, options_.v_ultrasonic_m2);
}

void KalmanFilter::onVo(Timestamp t_ns, const Vec3& p_W_m, bool /*after_loss*/) {
  if (!initialised()) {
    // Start at the first VO: its position, at rest, with the last measured acceleration.
    markStarted();
    t_ns_ = t_ns;
    x_.setZero();
    P_.setZero();
    for (int a = 0; a < 3; ++a) {
      x_(idx(a, kPos)) = p_W_m[a];
      x_(idx(a, kAcc)) = last_a_W_[a];
      P_(idx(a, kPos), idx(a, kPos)) = options_.p0_position_m2;
      P_(idx(a, kVel), idx(a, kVel)) = options_.p0_velocity_m2_s2;
      P_(idx(a, kAcc), idx(a, kAcc)) = options_.p0_acceleration_m2_s4;
    }
    return;
  }
  // After a VO loss nothing special is needed: P grew during the gap, so the update trusts VO.
  predictTo(t_ns);
  for (int a = 0; a < 3; ++a) updateScalar(idx(a, kPos), p_W_m[a], options_.v_vo_m2);
  if (options_.accel_update == "per_vo" && accel_count_ > 0) {
    // The acceleration rows of the book's z[k] (7.45): the step's mean IMU acceleration in W.
    const Vec3 a_mean = accel_sum_W_ / accel_count_;
    for (int a = 0; a < 3; ++a) updateScalar(idx(a, kAcc), a_mean[a], options_.v_accel_m2_s4);
  }
  accel_sum_W_.setZero();
  accel_count_ = 0;
}

BookFilterBase::FilterOutput KalmanFilter::outputAt(Timestamp t_ns) const {
  // Predicted (without storing) to t_ns, which may be a later attitude sample's time.
  Vector9 x = x_;
  Matrix9 P = P_;
  const double dt = toSeconds(t_ns - t_ns_);
  if (dt > 0.0) {
    const Matrix9 Phi = transition(dt);
    x = Phi * x;
    P = Phi * P * Phi.transpose() + processNoise(options_, dt);
  }
  FilterOutput out;
  StateEstimate::Covariance C = StateEstimate::Covariance::Zero();
  for (int a = 0; a < 3; ++a) {
    out.p_W_m[a] = x(idx(a, kPos));
    out.v_W_m_s[a] = x(idx(a, kVel));
    for (int b = 0; b < 3; ++b) {
      C(a, b) = P(idx(a, kPos), idx(b, kPos));
      C(a, 6 + b) = P(idx(a, kPos), idx(b, kVel));
      C(6 + a, b) = P(idx(a, kVel), idx(b, kPos));
      C(6 + a, 6 + b) = P(idx(a, kVel), idx(b, kVel));
    }
  }
  const double s_rad = options_.attitude_std_deg * M_PI / 180.0;
  C.block<3, 3>(3, 3) = Mat3::Identity() * s_rad * s_rad;
  out.covariance = C;
  return out;
}

double KalmanFilter::altitudeForGate(Timestamp t_ns) const {
  const double dt = toSeconds(t_ns - t_ns_);
  return x_(idx(2, kPos)) + dt * x_(idx(2, kVel)) + 0.5 * dt * dt * x_(idx(2, kAcc));
}

}  // namespace quadvio::backend
