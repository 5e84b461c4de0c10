#include "quadvio/backend/road/road_estimator.hpp"

#include <cmath>

#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {

RoadEstimatorOptions RoadEstimatorOptions::loadFile(const std::string& path) {
  const ConfigNode root = ConfigNode::loadFile(path);
  root.requireOnlyKeys({"estimator", "road"});
  if (root.getString("estimator") != "road") {
    throw ConfigError(root.where("estimator") + ": expected 'road'");
  }
  const ConfigNode n = root.childOrEmpty("road");
  n.requireOnlyKeys({"centre_width_m", "rate_filter_tau_s", "hold_s", "flow_max_age_s",
                     "use_degraded", "attitude_max_age_s", "ultrasonic"});
  const RoadEstimatorOptions d;
  RoadEstimatorOptions o;
  o.centre_width_m = n.getDoubleOr("centre_width_m", d.centre_width_m, 0.05, 100.0);
  o.rate_filter_tau_s = n.getDoubleOr("rate_filter_tau_s", d.rate_filter_tau_s, 0.0, 10.0);
  o.hold_s = n.getDoubleOr("hold_s", d.hold_s, 0.0, 10.0);
  o.flow_max_age_s = n.getDoubleOr("flow_max_age_s", d.flow_max_age_s, 0.0, 10.0);
  o.use_degraded = n.getBoolOr("use_degraded", d.use_degraded);
  o.attitude_max_age_s = n.getDoubleOr("attitude_max_age_s", d.attitude_max_age_s, 0.0, 10.0);
  o.ultrasonic = UltrasonicOptions::fromConfig(n.childOrEmpty("ultrasonic"), d.ultrasonic);
  return o;
}

RoadEstimatorOptions loadRoadEstimatorOptions(const std::string& path) {
  return RoadEstimatorOptions::loadFile(path);
}

RoadEstimator::RoadEstimator(const RoadEstimatorOptions& options, const RoadGeometry& geometry)
    : options_(options), geometry_(geometry) {
  if (!(options_.centre_width_m > 0.0)) throw Error("RoadEstimator: centre_width_m must be > 0");
}

void RoadEstimator::addRoad(const RoadObservation& obs) {
  const bool usable = (obs.status == VisionStatus::kOk ||
                       (options_.use_degraded && obs.status == VisionStatus::kDegraded)) &&
                      obs.inv_omega_1_px > 0.0 && std::isfinite(obs.inv_omega_1_px) &&
                      obs.f_px > 0.0 && std::isfinite(obs.varsigma_px) &&
                      std::isfinite(obs.road_angle_rad);
  if (usable) {
    const double K_im = roadKim(obs.f_px, options_.centre_width_m);  // (6.115)
    if (have_road_ && obs.t_ns > last_road_ns_ &&
        toSeconds(obs.t_ns - last_road_ns_) <= options_.hold_s) {
      // d/dt (1/omega) by numerical differentiation (6.128), low-pass filtered.
      const double dt = toSeconds(obs.t_ns - last_road_ns_);
      const double raw = (obs.inv_omega_1_px - state_.inv_omega_1_px) / dt;
      const double a = dt / (options_.rate_filter_tau_s + dt);
      state_.inv_omega_rate_1_px_s += a * (raw - state_.inv_omega_rate_1_px_s);
    } else {
      state_.inv_omega_rate_1_px_s = 0.0;
    }
    if (!have_road_ && T_W_B0_) {
      // Dead reckoning along the road starts from the take-off point's position on it.
      along_m_ = (geometry_.T_W_road.inverse() * (*T_W_B0_ * geometry_.T_B_C).translation()).y();
    }
    state_.K_im_1_px_m = K_im;
    state_.inv_omega_1_px = obs.inv_omega_1_px;
    state_.varsigma_px = obs.varsigma_px;
    state_.road_angle_rad = obs.road_angle_rad;
    state_.status = obs.status;
    f_px_ = obs.f_px;
    R_L_C_ = obs.R_L_C;
    z_cam_m_ = obs.inv_omega_1_px / K_im;
    last_road_ns_ = obs.t_ns;
    have_road_ = true;
  } else if (have_road_) {
    // Held for hold_s (degraded), then lost; the rates stop.
    state_.inv_omega_rate_1_px_s = 0.0;
    state_.status = toSeconds(obs.t_ns - last_road_ns_) <= options_.hold_s ? VisionStatus::kDegraded
                                                                           : VisionStatus::kLost;
  }
  state_.t_ns = std::max(state_.t_ns, obs.t_ns);
  if (!last_flow_ns_ || toSeconds(obs.t_ns - *last_flow_ns_) > options_.flow_max_age_s) {
    state_.flow_valid = false;
  }
}

void RoadEstimator::addFlow(const FlowMeasurement& flow) {
  const bool usable =
      have_road_ && f_px_ > 0.0 &&
      (flow.status == VisionStatus::kOk || flow.status == VisionStatus::kDegraded) &&
      flow.dt_ns > 0 && flow.pseudo_speed_C_1_s.allFinite();
  if (!usable) {
    state_.flow_valid = false;
    state_.varsigma_rate_px_s = 0.0;
    state_.forward_flow_px_s = 0.0;
    return;
  }
  // The camera's pseudo-speed (V / z, 1/s) in the level camera, then along the road's normal n
  // and its direction d there: n = (cos a, sin a), d = (sin a, -cos a) for the road angle a.
  const Vec3 v = R_L_C_ * flow.pseudo_speed_C_1_s;
  const double a = state_.road_angle_rad;
  state_.varsigma_rate_px_s = f_px_ * (std::cos(a) * v.x() + std::sin(a) * v.y());  // (6.125)
  state_.forward_flow_px_s = f_px_ * (std::sin(a) * v.x() - std::cos(a) * v.y());   // (6.126)
  state_.flow_valid = true;
  last_flow_ns_ = flow.t_ns;
  state_.t_ns = std::max(state_.t_ns, flow.t_ns);
  along_m_ += state_.forward_flow_px_s / f_px_ * z_cam_m_ * toSeconds(flow.dt_ns);
}

void RoadEstimator::addRange(const RangeSample& r) {
  const UltrasonicOptions& us = options_.ultrasonic;
  if (!us.enabled || !r.valid || !std::isfinite(r.range_m) || r.range_m < us.min_range_m ||
      r.range_m > us.max_range_m || (range_t_ns_ && r.t_ns <= *range_t_ns_)) {
    return;
  }
  const std::optional<Quat> q = attitudeCarriedTo(attitude_, r.t_ns, options_.attitude_max_age_s);
  if (!q) return;
  const std::optional<double> z = BookFilterBase::heightFromRange(*q, r.range_m, us);
  if (!z) return;  // too tilted: the echo is not the floor below
  // Gated against the road's altitude while it is seen, else against the last height.
  std::optional<double> reference;
  if (roadSeen()) {
    reference = visionBodyHeight(*q);
  } else if (range_t_ns_) {
    reference = state_.range_height_m;
  }
  if (range_gate_.check(*z, reference, us) == RangeHeightGate::Verdict::kRejected) return;
  // Its rate by numerical differentiation, low-pass filtered as d/dt (1/omega) is ((6.128)).
  if (range_t_ns_ && toSeconds(r.t_ns - *range_t_ns_) <= us.max_age_s) {
    const double dt = toSeconds(r.t_ns - *range_t_ns_);
    const double raw = (*z - state_.range_height_m) / dt;
    state_.range_rate_m_s += dt / (options_.rate_filter_tau_s + dt) * (raw - state_.range_rate_m_s);
  } else {
    state_.range_rate_m_s = 0.0;
  }
  state_.range_height_m = *z;
  range_t_ns_ = r.t_ns;
}

double RoadEstimator::visionBodyHeight(const Quat& q_W_B) const {
  const Vec3 p_road_C(0.0, 0.0, z_cam_m_);
  return (geometry_.T_W_road * p_road_C).z() - (q_W_B * geometry_.T_B_C.translation()).z();
}

std::optional<RoadState> RoadEstimator::roadState() const {
  if (!have_road_) return std::nullopt;
  RoadState s = state_;
  s.range_valid =
      range_t_ns_ && toSeconds(state_.t_ns - *range_t_ns_) <= options_.ultrasonic.max_age_s;
  if (!s.range_valid) s.range_rate_m_s = 0.0;
  return s;
}

StateEstimate RoadEstimator::estimate() const {
  StateEstimate e;
  e.t_ns = state_.t_ns;
  const Quat q = attitude_ ? attitude_->q_W_B : Quat::Identity();
  if (attitude_) e.omega_B_rad_s = attitude_->omega_B_rad_s;
  if (!have_road_) {
    e.status = StateEstimate::Status::kNotInitialised;
    e.T_W_B = T_W_B0_ ? *T_W_B0_ : SE3();
    return e;
  }
  e.status = state_.status == VisionStatus::kOk         ? StateEstimate::Status::kTracking
             : state_.status == VisionStatus::kDegraded ? StateEstimate::Status::kDegraded
                                                        : StateEstimate::Status::kLost;
  // The camera in the road frame: x from varsigma (6.116), y along the road, z from 1/omega.
  const double z = z_cam_m_;
  const Vec3 p_road_C(0.5 * geometry_.road_width_m + state_.varsigma_px * z / f_px_, along_m_, z);
  const Vec3 p_W_C = geometry_.T_W_road * p_road_C;
  e.T_W_B = SE3(q, p_W_C - q * geometry_.T_B_C.translation());
  const Vec3 v_road(state_.varsigma_rate_px_s * z / f_px_, state_.forward_flow_px_s * z / f_px_,
                    state_.inv_omega_rate_1_px_s / state_.K_im_1_px_m);
  e.v_W_m_s = geometry_.T_W_road.quaternion() * v_road;
  const RoadState now = *roadState();
  if (state_.status == VisionStatus::kLost && now.range_valid) {
    // The road lost: the altitude is the altimeter's (as every estimator here does).
    e.T_W_B =
        SE3(q, Vec3(e.T_W_B.translation().x(), e.T_W_B.translation().y(), now.range_height_m));
    e.v_W_m_s.z() = now.range_rate_m_s;
  }
  return e;
}

}  // namespace quadvio::backend
