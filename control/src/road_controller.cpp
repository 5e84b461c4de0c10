#include "quadvio/control/road_controller.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "attitude_stage.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::control {

RoadLawParams RoadLawParams::fromConfig(const ConfigNode& node) {
  node.requireOnlyKeys({"attitude_hz", "altitude", "yaw", "longitudinal", "lateral", "max_tilt_deg",
                        "max_integral_tilt_deg"});
  RoadLawParams p;
  p.attitude_rate_hz = node.getDouble("attitude_hz", 50.0, 10000.0);
  const ConfigNode a = node.child("altitude");
  a.requireOnlyKeys({"kp_1_s2", "kd_1_s", "max_acc_m_s2"});
  p.altitude_kp_1_s2 = a.getDouble("kp_1_s2", 1e-6, 1e4);
  p.altitude_kd_1_s = a.getDouble("kd_1_s", 1e-6, 1e4);
  p.max_climb_acc_m_s2 = a.getDouble("max_acc_m_s2", 0.1, 9.0);
  const ConfigNode y = node.child("yaw");
  y.requireOnlyKeys({"k1_1_s2", "k2_1_s"});
  p.yaw_k1_1_s2 = y.getDouble("k1_1_s2", 1e-6, 1e4);
  p.yaw_k2_1_s = y.getDouble("k2_1_s", 1e-6, 1e4);
  const ConfigNode lo = node.child("longitudinal");
  lo.requireOnlyKeys({"k1_rad_s_px", "ki_rad_px", "kii_rad_px_s", "pitch"});
  p.longitudinal_k1_rad_s_px = lo.getDouble("k1_rad_s_px", 1e-9, 1.0);
  p.longitudinal_ki_rad_px = lo.getDouble("ki_rad_px", 0.0, 1.0);
  p.longitudinal_kii_rad_px_s = lo.getDouble("kii_rad_px_s", 0.0, 1.0);
  p.pitch = AnglePdGains::fromConfig(lo.child("pitch"));
  const ConfigNode la = node.child("lateral");
  la.requireOnlyKeys({"k1_rad_px", "k2_rad_s_px", "ki_rad_px_s", "roll"});
  p.lateral_k1_rad_px = la.getDouble("k1_rad_px", 1e-9, 1.0);
  p.lateral_k2_rad_s_px = la.getDouble("k2_rad_s_px", 1e-9, 1.0);
  p.lateral_ki_rad_px_s = la.getDouble("ki_rad_px_s", 0.0, 1.0);
  p.roll = AnglePdGains::fromConfig(la.child("roll"));
  p.max_tilt_rad = node.getDouble("max_tilt_deg", 0.5, 45.0) * M_PI / 180.0;
  p.max_integral_tilt_rad = node.getDouble("max_integral_tilt_deg", 0.0, 45.0) * M_PI / 180.0;
  return p;
}

RoadLawParams RoadLawParams::loadFile(const std::string& path) {
  const ConfigNode root = ConfigNode::loadFile(path);
  root.requireOnlyKeys({"road_controller"});
  return fromConfig(root.child("road_controller"));
}

double roadAltitudeThrust(const RoadLawParams& p, double mass_kg, double gravity_m_s2,
                          double K_im_1_px_m, double inv_omega_1_px, double inv_omega_rate_1_px_s,
                          double inv_omega_ref_1_px, double roll_rad, double pitch_rad,
                          bool* saturated) {
  // (6.131) corrected: k1^omega = kp / K_im, k2^omega = kd / K_im, so that (6.130) becomes
  // z'' = -kp (z - z_ref) - kd z' with 1/omega = K_im z (6.115).
  const double k1 = p.altitude_kp_1_s2 / K_im_1_px_m;
  const double k2 = p.altitude_kd_1_s / K_im_1_px_m;
  const double acc = -k1 * (inv_omega_1_px - inv_omega_ref_1_px) - k2 * inv_omega_rate_1_px_s;
  const double clipped = std::clamp(acc, -p.max_climb_acc_m_s2, p.max_climb_acc_m_s2);
  if (saturated) *saturated = clipped != acc;
  return tiltCompensatedThrust(mass_kg * clipped, mass_kg, gravity_m_s2, roll_rad,
                               pitch_rad);  // (6.128)
}

double roadForwardTiltReference(const RoadLawParams& p, double forward_flow_px_s,
                                double forward_flow_ref_px_s, double integral_rad) {
  return -p.longitudinal_k1_rad_s_px * (forward_flow_px_s - forward_flow_ref_px_s) +
         integral_rad;  // (6.136)
}

double roadLateralTiltReference(const RoadLawParams& p, double varsigma_px,
                                double varsigma_rate_px_s, double varsigma_ref_px,
                                double integral_rad) {
  return -p.lateral_k2_rad_s_px * varsigma_rate_px_s -
         p.lateral_k1_rad_px * (varsigma_px - varsigma_ref_px) + integral_rad;  // (6.143)
}

Eigen::Vector2d roadTiltToBody(const RoadLawParams& p, double forward_ref_rad,
                               double lateral_ref_rad, double road_angle_rad) {
  // Wanted acceleration / g along the road (d) and towards its right border (n), in the body's
  // heading frame (x forward, y left): d = (cos a, -sin a), n = (-sin a, -cos a) for a body
  // turned by a (CCW) from the road. x'' = g theta, y'' = -g phi (6.19), (6.36).
  const double c = std::cos(road_angle_rad), s = std::sin(road_angle_rad);
  const double ax = forward_ref_rad * c - lateral_ref_rad * s;
  const double ay = -forward_ref_rad * s - lateral_ref_rad * c;
  const double roll = std::clamp(-ay, -p.max_tilt_rad, p.max_tilt_rad);
  const double pitch = std::clamp(ax, -p.max_tilt_rad, p.max_tilt_rad);
  return Eigen::Vector2d(roll, pitch);
}

RoadFlightController::RoadFlightController(const RoadLawParams& params,
                                           const VehicleParams& vehicle, double gravity_m_s2)
    : p_(params),
      vehicle_(vehicle),
      g_(gravity_m_s2),
      mixer_(vehicle),
      attitude_period_ns_(static_cast<Duration>(std::llround(1e9 / params.attitude_rate_hz))) {
  if (!(params.attitude_rate_hz > 0.0)) {
    throw Error("RoadFlightController: the attitude rate must be positive");
  }
}

void RoadFlightController::reset() {
  last_t_ns_.reset();
  next_attitude_ns_.reset();
  latched_t_ns_.reset();
  valid_ = false;
  forward_integral_rad_ = 0.0;
  forward_distance_px_ = 0.0;
  forward_distance_integral_rad_ = 0.0;
  lateral_integral_rad_ = 0.0;
  altitude_hold_m_.reset();
  last_ = FlightCommand{};
}

FlightCommand RoadFlightController::update(Timestamp t_ns, const RoadState& state,
                                           const AttitudeState& attitude, const RoadSetpoint& sp) {
  if (last_t_ns_ && t_ns < *last_t_ns_) {
    throw Error("RoadFlightController::update: time went back");
  }
  last_t_ns_ = t_ns;
  bool latched_now = false;
  if (!latched_t_ns_ || state.t_ns != *latched_t_ns_) {
    const bool had_previous = valid_ && latched_t_ns_.has_value();
    const Timestamp previous = had_previous ? *latched_t_ns_ : 0;
    latched_t_ns_ = state.t_ns;
    latched_ = state;
    const bool finite =
        std::isfinite(state.inv_omega_1_px) && std::isfinite(state.inv_omega_rate_1_px_s) &&
        std::isfinite(state.varsigma_px) && std::isfinite(state.varsigma_rate_px_s) &&
        std::isfinite(state.forward_flow_px_s) && std::isfinite(state.road_angle_rad) &&
        std::isfinite(state.K_im_1_px_m) && state.K_im_1_px_m > 0.0 && state.inv_omega_1_px > 0.0;
    valid_ =
        finite && (state.status == VisionStatus::kOk || state.status == VisionStatus::kDegraded);
    need_yaw_at_latch_ = true;
    latched_now = true;
    if (valid_) {
      altitude_hold_m_.reset();
    } else if (state.range_valid && std::isfinite(state.range_height_m) &&
               std::isfinite(state.range_rate_m_s) && !altitude_hold_m_) {
      altitude_hold_m_ = state.range_height_m;
    }
    if (!valid_) {
      forward_integral_rad_ = 0.0;
      forward_distance_px_ = 0.0;
      forward_distance_integral_rad_ = 0.0;
      lateral_integral_rad_ = 0.0;
    } else if (had_previous && state.t_ns > previous) {
      const double dt_s = toSeconds(state.t_ns - previous);
      const double imax = p_.max_integral_tilt_rad;
      if (state.flow_valid) {
        const double dv = state.forward_flow_px_s - sp.forward_flow_px_s;
        forward_integral_rad_ =
            std::clamp(forward_integral_rad_ - p_.longitudinal_ki_rad_px * dv * dt_s,
                       -p_.max_tilt_rad, p_.max_tilt_rad);
        // The distance stops where the ki term is clipped (the two describe one distance).
        const double d_max = p_.longitudinal_ki_rad_px > 0.0
                                 ? p_.max_tilt_rad / p_.longitudinal_ki_rad_px
                                 : std::numeric_limits<double>::infinity();
        forward_distance_px_ = std::clamp(forward_distance_px_ + dv * dt_s, -d_max, d_max);
        // Rectangle rule on the distance at this latch (the loop's 15 Hz); held, as the ki term
        // is, while the flow is not valid (nothing measures the motion then).
        forward_distance_integral_rad_ =
            std::clamp(forward_distance_integral_rad_ -
                           p_.longitudinal_kii_rad_px_s * forward_distance_px_ * dt_s,
                       -imax, imax);
      }
      // The same rule on varsigma.
      lateral_integral_rad_ =
          std::clamp(lateral_integral_rad_ -
                         p_.lateral_ki_rad_px_s * (state.varsigma_px - sp.varsigma_px) * dt_s,
                     -imax, imax);
    }
  }
  if (!detail::due(&next_attitude_ns_, t_ns, attitude_period_ns_)) {
    return detail::heldCommand(last_, latched_now);
  }
  if (!attitude.q_W_B.coeffs().allFinite() || !attitude.omega_B_rad_s.allFinite()) {
    throw Error("RoadFlightController::update: non-finite attitude");
  }
  FlightCommand out;
  out.attitude_updated = true;
  out.position_updated = latched_now;
  out.estimate_valid = valid_;
  out.estimate_age_ns = t_ns - latched_.t_ns;
  const detail::EulerAttitude euler = detail::eulerAttitude(attitude);
  const Vec3& rpy = euler.rpy_rad;
  const Vec3& eta_d = euler.rates_rad_s;
  out.rpy_rad = rpy;
  if (need_yaw_at_latch_) {
    yaw_at_latch_rad_ = rpy.z();
    need_yaw_at_latch_ = false;
  }
  double yaw_acc = -p_.yaw_k2_1_s * eta_d.z();
  Eigen::Vector2d ref = Eigen::Vector2d::Zero();
  bool alt_sat = false;
  bool tilt_limited = false;
  if (valid_) {
    out.thrust_cmd_N = roadAltitudeThrust(p_, vehicle_.mass_kg, g_, latched_.K_im_1_px_m,
                                          latched_.inv_omega_1_px, latched_.inv_omega_rate_1_px_s,
                                          sp.inv_omega_1_px, rpy.x(), rpy.y(), &alt_sat);
    // The road's angle now: the latched vision angle advanced by the attitude's yaw since.
    const double psi = wrapAngle(latched_.road_angle_rad + wrapAngle(rpy.z() - yaw_at_latch_rad_));
    yaw_acc = -p_.yaw_k2_1_s * eta_d.z() - p_.yaw_k1_1_s2 * wrapAngle(psi - sp.road_angle_rad);
    // (6.132)
    const double fwd_integrals = forward_integral_rad_ + forward_distance_integral_rad_;
    const double fwd = latched_.flow_valid
                           ? roadForwardTiltReference(p_, latched_.forward_flow_px_s,
                                                      sp.forward_flow_px_s, fwd_integrals)
                           : fwd_integrals;
    const double lat = roadLateralTiltReference(
        p_, latched_.varsigma_px, latched_.flow_valid ? latched_.varsigma_rate_px_s : 0.0,
        sp.varsigma_px, lateral_integral_rad_);
    ref = roadTiltToBody(p_, fwd, lat, psi);
    out.saturation.tilt_law =
        std::abs(ref.x()) >= p_.max_tilt_rad || std::abs(ref.y()) >= p_.max_tilt_rad;
  } else {
    // The road lost: level attitude (ref 0) and, while the altimeter reads, the altitude held on
    // it by the PD of (6.128) in metres (the same kp, kd); without it, the hover thrust.
    double acc = 0.0;
    if (altitude_hold_m_ && latched_.range_valid && std::isfinite(latched_.range_height_m) &&
        std::isfinite(latched_.range_rate_m_s)) {
      const double raw = -p_.altitude_kp_1_s2 * (latched_.range_height_m - *altitude_hold_m_) -
                         p_.altitude_kd_1_s * latched_.range_rate_m_s;
      acc = std::clamp(raw, -p_.max_climb_acc_m_s2, p_.max_climb_acc_m_s2);
      alt_sat = acc != raw;
    }
    out.thrust_cmd_N = tiltCompensatedThrust(vehicle_.mass_kg * acc, vehicle_.mass_kg, g_, rpy.x(),
                                             rpy.y(), &tilt_limited);
  }
  out.z_ref_m = !valid_ && altitude_hold_m_
                    ? *altitude_hold_m_
                    : sp.inv_omega_1_px / std::max(latched_.K_im_1_px_m, 1e-12);
  out.rpy_ref_rad = Vec3(ref.x(), ref.y(), sp.road_angle_rad);
  out.euler_acc_cmd_rad_s2 = Vec3(anglePd(p_.roll, rpy.x() - ref.x(), eta_d.x()),   // (6.145)
                                  anglePd(p_.pitch, rpy.y() - ref.y(), eta_d.y()),  // (6.138)
                                  yaw_acc);
  detail::torqueAndMix(mixer_, vehicle_.inertia_kg_m2, attitude.omega_B_rad_s, &out);
  out.saturation.altitude = alt_sat;
  out.saturation.tilt_compensation = tilt_limited;
  last_ = out;
  return out;
}

}  // namespace quadvio::control
