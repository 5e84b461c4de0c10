#include "quadvio/control/flight_controller.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "attitude_stage.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::control {
namespace {

Duration periodNs(double rate_hz) {
  return static_cast<Duration>(std::llround(1e9 / rate_hz));
}

}  // namespace

FlightControllerConfig flightControllerConfigFromNode(const ConfigNode& root) {
  const std::vector<std::string> names = positionControllerNames();
  const std::string law = root.getChoice("controller", names);
  root.requireOnlyKeys({"controller", "rates", "altitude", "yaw", law});
  FlightControllerConfig c;
  const ConfigNode rates = root.child("rates");
  rates.requireOnlyKeys({"attitude_hz", "position_hz"});
  c.attitude_rate_hz = rates.getDouble("attitude_hz", 50.0, 10000.0);
  c.position_rate_hz = rates.getDouble("position_hz", 1.0, 1000.0);
  if (c.position_rate_hz > c.attitude_rate_hz) {
    throw ConfigError(rates.where("position_hz") + ": must not exceed attitude_hz");
  }
  c.altitude = AltitudePdParams::fromConfig(root.child("altitude"));
  c.yaw = AnglePdGains::fromConfig(root.child("yaw"));
  c.law = positionLawFromConfig(law, root.child(law));
  return c;
}

FlightControllerConfig loadFlightControllerConfig(const std::string& path) {
  return flightControllerConfigFromNode(ConfigNode::loadFile(path));
}

std::string FlightControllerConfig::describe() const {
  std::ostringstream os;
  os << "controller: " << lawName() << "\n"
     << "rates: attitude_hz " << attitude_rate_hz << ", position_hz " << position_rate_hz << "\n"
     << "altitude: kp_N_m " << altitude.kp_N_m << ", kv_N_s_m " << altitude.kv_N_s_m
     << ", asymmetric " << (altitude.asymmetric.enabled ? "on" : "off") << " (up "
     << altitude.asymmetric.up_limit_m_s2 << ", down " << altitude.asymmetric.down_limit_m_s2
     << " m/s^2)\n"
     << "yaw: kp_1_s2 " << yaw.kp_1_s2 << ", kv_1_s " << yaw.kv_1_s << "\n";
  if (const auto* p = std::get_if<HierarchicalPdParams>(&law)) {
    const char* axis_name[2] = {"x/pitch", "y/roll"};
    for (size_t i = 0; i < 2; ++i) {
      os << "pd " << axis_name[i] << ": kp_rad_m " << p->axis[i].kp_rad_m << ", kd_rad_s_m "
         << p->axis[i].kd_rad_s_m << ", attitude kp_1_s2 " << p->axis[i].attitude.kp_1_s2
         << ", kv_1_s " << p->axis[i].attitude.kv_1_s << "\n";
    }
    os << "pd max_tilt_deg: " << p->max_tilt_rad * 180.0 / M_PI << "\n";
  } else if (const auto* n = std::get_if<NestedSaturationParams>(&law)) {
    os << "nested_saturation: k_1_s [" << n->k_1_s[0] << ", " << n->k_1_s[1] << ", " << n->k_1_s[2]
       << ", " << n->k_1_s[3] << "], b_rad_s2 [" << n->b_rad_s2[0] << ", " << n->b_rad_s2[1] << ", "
       << n->b_rad_s2[2] << ", " << n->b_rad_s2[3] << "]\n";
  } else if (const auto* b = std::get_if<BacksteppingParams>(&law)) {
    os << "backstepping: k_bar [" << b->k_bar[0] << ", " << b->k_bar[1] << ", " << b->k_bar[2]
       << ", " << b->k_bar[3] << "]\n";
  } else if (const auto* s = std::get_if<SlidingModeParams>(&law)) {
    os << "sliding_mode: c0_rad_s_m " << s->c0_rad_s_m << ", c1_rad_m " << s->c1_rad_m
       << ", c2_1_s " << s->c2_1_s << ", B_rad_s2 " << s->B_rad_s2 << ", epsilon_rad_s "
       << s->epsilon_rad_s << "\n";
  }
  return os.str();
}

FlightController::FlightController(const FlightControllerConfig& config,
                                   const VehicleParams& vehicle)
    : config_(config),
      vehicle_(vehicle),
      mixer_(vehicle),
      position_(config.law, config.gravity_m_s2),
      attitude_period_ns_(periodNs(config.attitude_rate_hz)),
      position_period_ns_(periodNs(config.position_rate_hz)) {
  if (!(config.attitude_rate_hz > 0.0) || !(config.position_rate_hz > 0.0)) {
    throw Error("FlightController: loop rates must be positive");
  }
}

void FlightController::reset() {
  last_t_ns_.reset();
  next_attitude_ns_.reset();
  next_position_ns_.reset();
  position_.setHorizontalState(HorizontalState{});
  altitude_term_ = AltitudePdTerm{};
  estimate_valid_ = false;
  estimate_age_ns_ = 0;
  last_ = FlightCommand{};
}

void FlightController::latchPosition(Timestamp t_ns, const StateEstimate& est,
                                     const PositionSetpoint& sp) {
  z_ref_m_ = sp.p_W_m.z();
  const bool finite = est.T_W_B.translation().allFinite() &&
                      est.T_W_B.quaternion().coeffs().allFinite() && est.v_W_m_s.allFinite();
  estimate_valid_ = finite && (est.status == StateEstimate::Status::kTracking ||
                               est.status == StateEstimate::Status::kDegraded);
  if (finite && est.status == StateEstimate::Status::kLost) {
    // Lost (e.g. the landing pad out of view past its timeout, §6.1.3.3): the horizontal state is
    // not known, so hold level attitude (zero error and velocity: the laws' reference tilt is 0,
    // "setting the reference pitch angle to zero equals to stop the latter displacement", §6.1.4.2)
    // rather than the last latched tilt, which would keep accelerating the vehicle; the altitude
    // PD keeps running on the estimate's z and v_z, which every estimator here still takes from
    // its altitude sensor (ultrasonic) when vision is lost.
    position_.setHorizontalState(HorizontalState{});
    tilt_ref_rad_ = position_.tiltReference();
    altitude_term_ = altitudePdTerm(config_.altitude, vehicle_.mass_kg,
                                    est.T_W_B.translation().z() - sp.p_W_m.z(), est.v_W_m_s.z());
    return;
  }
  if (!estimate_valid_) return;  // not initialised or not finite: hold what we had
  estimate_age_ns_ = t_ns - est.t_ns;
  // Heading frame of the estimate's yaw: (6.13)-(6.14) reduce to (6.17)-(6.18) there.
  const Mat3 R_W_B = est.T_W_B.rotationMatrix();
  const double yaw = rollPitchYawFromRotation(R_W_B).z();
  const double c = std::cos(yaw), s = std::sin(yaw);
  Eigen::Matrix2d R_H_W;
  R_H_W << c, s, -s, c;
  const Vec3 e_W = est.T_W_B.translation() - sp.p_W_m;
  HorizontalState h;
  h.error_H_m = R_H_W * e_W.head<2>();
  h.vel_H_m_s = R_H_W * est.v_W_m_s.head<2>();
  position_.setHorizontalState(h);
  // The held tilt depends only on the latched state: solve for it here, at the position rate,
  // not at every attitude step (it was the largest cost of a feature-mode sim run).
  tilt_ref_rad_ = position_.tiltReference();
  altitude_term_ = altitudePdTerm(config_.altitude, vehicle_.mass_kg, e_W.z(), est.v_W_m_s.z());
}

FlightCommand FlightController::update(Timestamp t_ns, const StateEstimate& estimate,
                                       const AttitudeState& attitude,
                                       const PositionSetpoint& setpoint) {
  if (last_t_ns_ && t_ns < *last_t_ns_) {
    throw Error("FlightController::update: time went back from " + std::to_string(*last_t_ns_) +
                " to " + std::to_string(t_ns) + " ns");
  }
  last_t_ns_ = t_ns;
  const bool position_due = detail::due(&next_position_ns_, t_ns, position_period_ns_);
  if (position_due) latchPosition(t_ns, estimate, setpoint);
  if (!detail::due(&next_attitude_ns_, t_ns, attitude_period_ns_)) {
    return detail::heldCommand(last_, position_due);
  }

  FlightCommand out;
  out.attitude_updated = true;
  out.position_updated = position_due;
  out.estimate_valid = estimate_valid_;
  out.estimate_age_ns = estimate_age_ns_;
  out.z_ref_m = z_ref_m_;

  if (!attitude.q_W_B.coeffs().allFinite() || !attitude.omega_B_rad_s.allFinite()) {
    throw Error("FlightController::update: non-finite attitude at t = " + std::to_string(t_ns) +
                " ns");
  }
  const detail::EulerAttitude euler = detail::eulerAttitude(attitude);
  const Vec3& rpy = euler.rpy_rad;
  const Vec3& eta_d = euler.rates_rad_s;
  out.rpy_rad = rpy;

  TiltState tilt;
  tilt.roll_rad = rpy.x();
  tilt.pitch_rad = rpy.y();
  tilt.roll_rate_rad_s = eta_d.x();
  tilt.pitch_rate_rad_s = eta_d.y();
  const TiltCommand tc = position_.command(tilt);
  const double yaw_acc =
      anglePd(config_.yaw, wrapAngle(rpy.z() - setpoint.yaw_rad), eta_d.z());  // (6.12)
  out.euler_acc_cmd_rad_s2 = Vec3(tc.roll_acc_rad_s2, tc.pitch_acc_rad_s2, yaw_acc);
  out.rpy_ref_rad = Vec3(tilt_ref_rad_.x(), tilt_ref_rad_.y(), setpoint.yaw_rad);

  bool tilt_limited = false;
  out.thrust_cmd_N = tiltCompensatedThrust(altitude_term_.force_N, vehicle_.mass_kg,
                                           config_.gravity_m_s2, rpy.x(), rpy.y(),
                                           &tilt_limited);  // (6.11)
  detail::torqueAndMix(mixer_, vehicle_.inertia_kg_m2, attitude.omega_B_rad_s, &out);
  out.saturation.tilt_law = tc.saturated;
  out.saturation.altitude = altitude_term_.saturated;
  out.saturation.tilt_compensation = tilt_limited;
  last_ = out;
  return out;
}

}  // namespace quadvio::control
