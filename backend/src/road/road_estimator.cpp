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
  const ConfigNode n = root.child("road");
  n.requireOnlyKeys(
      {"centre_width_m", "rate_filter_tau_s", "hold_s", "flow_max_age_s", "use_degraded"});
  RoadEstimatorOptions o;
  o.centre_width_m = n.getDouble("centre_width_m", 0.05, 100.0);
  o.rate_filter_tau_s = n.getDouble("rate_filter_tau_s", 0.0, 10.0);
  o.hold_s = n.getDouble("hold_s", 0.0, 10.0);
  o.flow_max_age_s = n.getDouble("flow_max_age_s", 0.0, 10.0);
  o.use_degraded = n.getBool("use_degraded");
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

std::optional<RoadState> RoadEstimator::roadState() const {
  if (!have_road_) return std::nullopt;
  return state_;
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
  return e;
}

}  // namespace quadvio::backend
