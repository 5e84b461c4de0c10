#include "quadvio/backend/pad/pad_estimator.hpp"

#include <cmath>

#include "quadvio/core/error.hpp"

namespace quadvio::backend {
namespace {

bool finitePose(const SE3& T) {
  return T.translation().allFinite() && T.quaternion().coeffs().allFinite() &&
         T.quaternion().norm() > 0.5;
}

}  // namespace

PadEstimator::PadEstimator(const PadEstimatorOptions& options, const PadGeometry& geometry)
    : options_(options), geometry_(geometry) {
  if (!finitePose(geometry.T_W_P) || !finitePose(geometry.T_B_C)) {
    throw Error("PadEstimator: non-finite pad or camera pose");
  }
}

Vec3 PadEstimator::bodyPositionFromPad(const PadObservation& pad, const PadGeometry& g,
                                       const Quat& q_W_B) {
  const Vec3 p_W_C = g.T_W_P * pad.T_P_C.translation();
  return p_W_C - q_W_B * g.T_B_C.translation();
}

std::optional<Vec3> PadEstimator::bodyVelocityFromFlow(const FlowMeasurement& flow,
                                                       const PadGeometry& g, const Quat& q_W_B,
                                                       const Vec3& omega_B_rad_s,
                                                       double camera_height_m) {
  const Quat q_W_C = q_W_B * g.T_B_C.quaternion();
  Vec3 v_C;
  if (flow.v_C_m_s && flow.v_C_m_s->allFinite()) {
    v_C = *flow.v_C_m_s;
  } else {
    // Depth of the pad plane along the optical axis: h / cos(angle of z_C from -z_W).
    const double cos_axis = -(q_W_C * Vec3::UnitZ()).z();
    if (!(cos_axis > 0.3) || !(camera_height_m > 0.05) || !flow.pseudo_speed_C_1_s.allFinite()) {
      return std::nullopt;
    }
    v_C = flow.pseudo_speed_C_1_s * (camera_height_m / cos_axis);
  }
  // The camera moves with the body plus omega x lever arm.
  return Vec3(q_W_C * v_C - q_W_B * omega_B_rad_s.cross(g.T_B_C.translation()));
}

void PadEstimator::setStartPose(const SE3& T_W_B0) {
  if (last_t_ns_) throw Error(name() + ": setStartPose after the first measurement");
  if (!finitePose(T_W_B0)) throw Error(name() + ": non-finite start pose");
  start_pose_ = T_W_B0;
}

void PadEstimator::applyStartPose(Timestamp t_ns) {
  // A fix of the take-off point: weak (degraded) and aging like a pad position.
  const Vec3 p = start_pose_->translation();
  pad_t_ns_ = t_ns;
  pad_weak_ = true;
  dead_reckoning_ended_ = false;
  pad_xy_ = p.head<2>();
  z_t_ns_ = t_ns;
  z_m_ = p.z();
  heights_.assign(1, {t_ns, p.z()});
  if (options_.mode == "kalman") {
    const double s = options_.kalman.initial_position_std_m;
    for (int i = 0; i < 3; ++i) initAxis(i, p[i], s * s);
  }
}

void PadEstimator::checkTime(Timestamp t_ns, const char* what) {
  if (!last_t_ns_ && start_pose_) applyStartPose(t_ns);
  if (last_t_ns_ && t_ns < *last_t_ns_) {
    throw Error(name() + ": " + what + " at t_ns " + std::to_string(t_ns) +
                " is earlier than the previous measurement at t_ns " + std::to_string(*last_t_ns_) +
                " (measurements must come in time order)");
  }
  last_t_ns_ = t_ns;
  // Dead reckoning ends once, when past lost_after_s its std or the flow first fails it; only an
  // accepted pad position starts it again (no lost/degraded flicker on a flow gap).
  if (pad_t_ns_ && !dead_reckoning_ended_ && toSeconds(t_ns - *pad_t_ns_) > options_.lost_after_s &&
      !deadReckoning(t_ns)) {
    dead_reckoning_ended_ = true;
  }
}

std::optional<Quat> PadEstimator::attitudeAt(Timestamp t_ns) const {
  return attitudeCarriedTo(attitude_, t_ns, options_.attitude_max_age_s);
}

void PadEstimator::addAttitude(const AttitudeSample& s) {
  checkTime(s.t_ns, "attitude sample");
  if (!usableAttitude(s)) {
    ++diag_.non_finite_dropped;
    return;
  }
  attitude_ = s;
  attitude_->q_W_B.normalize();
}

void PadEstimator::initAxis(int i, double p, double p_var) {
  PadAxisState& a = axes_[i];
  a.initialised = true;
  const double v0 = (flow_t_ns_ ? flow_v_W_[i] : 0.0);
  a.x = Eigen::Vector3d(p, v0, 0.0);
  const PadKalmanOptions& k = options_.kalman;
  a.P = Eigen::Vector3d(p_var, k.initial_velocity_std_m_s * k.initial_velocity_std_m_s,
                        k.initial_bias_std_m_s2 * k.initial_bias_std_m_s2)
            .asDiagonal();
}

bool PadEstimator::update(int i, int k, double z, double var, bool force) {
  return updatePadAxis(k, z, var, options_.kalman.gate_sigma, force, &axes_[i]);
}

void PadEstimator::addImu(const ImuSample& s) {
  checkTime(s.t_ns, "IMU sample");
  if (options_.mode != "kalman") return;
  if (!s.accel_m_s2.allFinite() || !s.gyro_rad_s.allFinite()) {
    ++diag_.non_finite_dropped;
    return;
  }
  const std::optional<Quat> q = attitudeAt(s.t_ns);
  if (!q) {
    ++diag_.no_attitude;
    imu_t_ns_.reset();
    return;
  }
  ++diag_.imu_used;
  const Vec3 a_W = BookFilterBase::worldAcceleration(*q, s.accel_m_s2, options_.gravity_m_s2);
  if (imu_t_ns_) {
    const double dt = toSeconds(s.t_ns - *imu_t_ns_);
    const Eigen::Matrix3d F = padAxisTransition(dt);
    const Eigen::Matrix3d Q = padAxisProcessNoise(dt, options_.kalman.accel_noise_m_s2,
                                                  options_.kalman.accel_bias_walk_m_s3);
    for (int i = 0; i < 3; ++i) {
      if (axes_[i].initialised) predictPadAxis(F, Q, dt, a_W[i], &axes_[i]);
    }
  }
  imu_t_ns_ = s.t_ns;
}

double PadEstimator::currentZ() const {
  if (options_.mode == "kalman" && axes_[2].initialised) return axes_[2].x[0];
  return z_m_;
}

void PadEstimator::setHeight(Timestamp t_ns, double z_m, double std_m) {
  if (options_.mode == "kalman") {
    if (!axes_[2].initialised) {
      initAxis(2, z_m, std_m * std_m);
    } else if (!update(2, 0, z_m, std_m * std_m, false)) {
      return;
    }
  }
  z_t_ns_ = t_ns;
  z_m_ = z_m;
  heights_.push_back({t_ns, z_m});
  // Keep what the backward difference needs: the newest height older than the baseline.
  const Timestamp keep = fromSeconds(options_.altitude_rate_baseline_s);
  while (heights_.size() > 2 && t_ns - heights_[1].first >= keep) heights_.pop_front();
}

double PadEstimator::altitudeRate() const {
  if (heights_.size() < 2) return 0.0;
  const auto& [t0, z0] = heights_.front();
  const auto& [t1, z1] = heights_.back();
  const double dt = toSeconds(t1 - t0);
  if (dt < options_.altitude_rate_baseline_s || dt > 5.0 * options_.altitude_rate_baseline_s) {
    return 0.0;
  }
  return (z1 - z0) / dt;
}

void PadEstimator::addRange(const RangeSample& r) {
  checkTime(r.t_ns, "range sample");
  const UltrasonicOptions& us = options_.ultrasonic;
  if (!us.enabled || options_.altitude_source != "ultrasonic") return;
  if (!r.valid || !std::isfinite(r.range_m) || r.range_m < us.min_range_m ||
      r.range_m > us.max_range_m) {
    ++(std::isfinite(r.range_m) ? diag_.range_rejected : diag_.non_finite_dropped);
    return;
  }
  const std::optional<Quat> q = attitudeAt(r.t_ns);
  if (!q) {
    ++diag_.no_attitude;
    return;
  }
  const std::optional<double> z = BookFilterBase::heightFromRange(*q, r.range_m, us);
  if (!z) {
    ++diag_.range_rejected;
    return;
  }
  // Outliers: gated against the current altitude, unless a run of consistent heights says the
  // estimate is what is off (the book filters' rule).
  if (range_gate_.check(*z, z_t_ns_ ? std::optional<double>(currentZ()) : std::nullopt, us) ==
      RangeHeightGate::Verdict::kRejected) {
    ++diag_.range_rejected;
    return;
  }
  ++diag_.range_used;
  if (options_.mode == "kalman" && axes_[2].initialised && us.max_innovation_m > 0.0 &&
      std::abs(*z - currentZ()) > us.max_innovation_m) {
    // Relocked: the filter's altitude is what is off; restart the axis on the sensor.
    initAxis(2, *z, options_.kalman.ultrasonic_std_m * options_.kalman.ultrasonic_std_m);
  }
  setHeight(r.t_ns, *z, options_.kalman.ultrasonic_std_m);
}

void PadEstimator::addPad(const PadObservation& pad) {
  checkTime(pad.t_ns, "pad observation");
  const bool usable = pad.status == VisionStatus::kOk ||
                      (pad.status == VisionStatus::kDegraded && options_.use_degraded) ||
                      (pad.status == VisionStatus::kPredicted && options_.use_predicted);
  if (!usable) {
    ++diag_.pad_skipped_status;
    return;
  }
  if (!finitePose(pad.T_P_C) || !pad.p_P_C_cov_m2.allFinite()) {
    ++diag_.non_finite_dropped;
    return;
  }
  const std::optional<Quat> q = attitudeAt(pad.t_ns);
  if (!q) {
    ++diag_.no_attitude;
    return;
  }
  const Vec3 p_W_B = bodyPositionFromPad(pad, geometry_, *q);
  const Mat3 R_W_P = geometry_.T_W_P.rotationMatrix();
  const Mat3 cov_W = R_W_P * pad.p_P_C_cov_m2 * R_W_P.transpose();
  const bool past_timeout = pad_t_ns_ && toSeconds(pad.t_ns - *pad_t_ns_) > options_.lost_after_s;
  const bool after_loss = !pad_t_ns_ || (past_timeout && dead_reckoning_ended_);
  const int axes = options_.altitude_source == "pad" ? 3 : 2;
  if (options_.mode == "kalman") {
    const double floor = options_.kalman.pad_position_min_std_m;
    bool any = false;
    for (int i = 0; i < axes; ++i) {
      const double var = std::max(cov_W(i, i), floor * floor);
      if (!axes_[i].initialised || (after_loss && i < 2)) {
        if (axes_[i].initialised) ++diag_.pad_resets;
        initAxis(i, p_W_B[i], var);
        any = true;
      } else if (update(i, 0, p_W_B[i], var, false)) {
        any = true;
      } else if (past_timeout && i < 2) {
        // Back after a dead-reckoned stretch but outside the gate: the dead reckoning drifted
        // (a flow scale error, a wrong take-off pose); the pad wins, as after a loss.
        ++diag_.pad_resets;
        initAxis(i, p_W_B[i], var);
        any = true;
      }
    }
    if (!any) {
      ++diag_.pad_gated;
      return;
    }
  }
  if (axes == 3 && options_.mode != "kalman") {
    setHeight(pad.t_ns, p_W_B.z(), 0.0);
  } else if (axes == 3) {
    z_t_ns_ = pad.t_ns;
    z_m_ = p_W_B.z();
  }
  ++diag_.pad_used;
  pad_t_ns_ = pad.t_ns;
  dead_reckoning_ended_ = false;
  pad_weak_ = pad.status != VisionStatus::kOk;
  pad_xy_ = p_W_B.head<2>();
}

void PadEstimator::addFlow(const FlowMeasurement& flow) {
  checkTime(flow.t_ns, "flow measurement");
  if (!(flow.status == VisionStatus::kOk || flow.status == VisionStatus::kDegraded)) {
    ++diag_.flow_skipped;
    return;
  }
  if (!flow.pseudo_speed_C_1_s.allFinite() || !flow.pseudo_speed_cov.allFinite()) {
    ++diag_.non_finite_dropped;
    return;
  }
  const std::optional<Quat> q = attitudeAt(flow.t_ns);
  if (!q) {
    ++diag_.no_attitude;
    return;
  }
  // The camera's height over the pad plane, from the current altitude.
  const double h =
      currentZ() + (*q * geometry_.T_B_C.translation()).z() - geometry_.T_W_P.translation().z();
  const std::optional<Vec3> v =
      bodyVelocityFromFlow(flow, geometry_, *q, attitude_->omega_B_rad_s, z_t_ns_ ? h : -1.0);
  if (!v || !v->allFinite()) {
    ++diag_.flow_skipped;
    return;
  }
  if (options_.mode == "kalman") {
    // Velocity covariance: the pseudo-speed's times the depth squared, rotated to W, floored.
    const Quat q_W_C = *q * geometry_.T_B_C.quaternion();
    const double depth = flow.depth_m > 0.0 ? flow.depth_m : std::max(h, 0.1);
    const Mat3 R = q_W_C.toRotationMatrix();
    const Mat3 cov_W = depth * depth * R * flow.pseudo_speed_cov * R.transpose();
    const double floor = options_.kalman.flow_velocity_min_std_m_s;
    bool any = false;
    for (int i = 0; i < 3; ++i) {
      if (!axes_[i].initialised) continue;
      any = update(i, 1, (*v)[i], std::max(cov_W(i, i), floor * floor), false) || any;
    }
    if (!any && axes_[0].initialised) {
      ++diag_.flow_skipped;
      return;
    }
  }
  ++diag_.flow_used;
  flow_t_ns_ = flow.t_ns;
  flow_v_W_ = *v;
}

bool PadEstimator::initialised() const {
  return pad_t_ns_.has_value() && z_t_ns_.has_value();
}

bool PadEstimator::deadReckoning(Timestamp t_ns) const {
  const double max_std = options_.kalman.dead_reckoning_max_std_m;
  if (options_.mode != "kalman" || !(max_std > 0.0) || !axes_[0].initialised ||
      !axes_[1].initialised) {
    return false;
  }
  const bool flow_fresh = flow_t_ns_ && toSeconds(t_ns - *flow_t_ns_) <= options_.flow_max_age_s;
  const double var = std::max(axes_[0].P(0, 0), axes_[1].P(0, 0));
  return flow_fresh && std::isfinite(var) && var <= max_std * max_std;
}

std::optional<Eigen::Matrix2d> PadEstimator::axisCovariance(int axis) const {
  if (options_.mode != "kalman" || axis < 0 || axis > 2 || !axes_[axis].initialised) {
    return std::nullopt;
  }
  return Eigen::Matrix2d(axes_[axis].P.topLeftCorner<2, 2>());
}

StateEstimate PadEstimator::estimate() const {
  StateEstimate e =
      attitudeSensorEstimate(last_t_ns_.value_or(0), attitude_, options_.attitude_max_age_s);
  if (!initialised()) return e;
  const Quat q = e.T_W_B.quaternion();
  Vec3 p(pad_xy_.x(), pad_xy_.y(), z_m_);
  Vec3 v = Vec3::Zero();
  const bool flow_fresh = flow_t_ns_ && toSeconds(e.t_ns - *flow_t_ns_) <= options_.flow_max_age_s;
  if (options_.mode == "kalman") {
    // The filter runs at the IMU's time, at most one IMU period behind e.t_ns.
    for (int i = 0; i < 3; ++i) {
      if (!axes_[i].initialised) continue;
      p[i] = axes_[i].x[0];
      v[i] = axes_[i].x[1];
    }
  } else if (flow_fresh) {
    v = flow_v_W_;
  } else {
    // No flow: the vertical velocity from the altitude, so that the altitude PD keeps its
    // damping (without it a take-off from the pad's plain centre overshoots by a metre).
    v.z() = altitudeRate();
  }
  e.T_W_B = SE3(q, p);
  e.v_W_m_s = v;
  const double since_pad_s = toSeconds(e.t_ns - *pad_t_ns_);
  if (since_pad_s > options_.lost_after_s) {
    e.status = !dead_reckoning_ended_ && deadReckoning(e.t_ns) ? StateEstimate::Status::kDegraded
                                                               : StateEstimate::Status::kLost;
  } else if (since_pad_s > options_.degraded_after_s || pad_weak_ || !flow_fresh) {
    e.status = StateEstimate::Status::kDegraded;
  } else {
    e.status = StateEstimate::Status::kTracking;
  }
  if (!e.T_W_B.translation().allFinite() || !e.v_W_m_s.allFinite()) {
    // Never pass a NaN on (cannot happen with finite inputs; defensive).
    e.T_W_B = SE3(q, Vec3::Zero());
    e.v_W_m_s.setZero();
    e.status = StateEstimate::Status::kLost;
  }
  return e;
}

}  // namespace quadvio::backend
