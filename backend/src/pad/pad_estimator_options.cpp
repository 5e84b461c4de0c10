// The pad estimator's options (pad_estimator.hpp): the `pad:` mapping of
// config/estimators/pad*.yaml (docs/config.md), and their one-line description.
#include <sstream>

#include "quadvio/backend/pad/pad_estimator.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {

PadEstimatorOptions PadEstimatorOptions::fromConfig(const ConfigNode& node) {
  node.requireOnlyKeys({"mode", "gravity_m_s2", "attitude_max_age_s", "altitude_source",
                        "use_predicted", "use_degraded", "degraded_after_s", "lost_after_s",
                        "flow_max_age_s", "altitude_rate_baseline_s", "ultrasonic", "kalman"});
  const PadEstimatorOptions d;
  PadEstimatorOptions o;
  o.mode = node.getChoiceOr("mode", d.mode, {"direct", "kalman"});
  o.gravity_m_s2 = node.getDoubleOr("gravity_m_s2", d.gravity_m_s2, 9.0, 10.5);
  o.attitude_max_age_s = node.getDoubleOr("attitude_max_age_s", d.attitude_max_age_s, 1e-3, 1.0);
  o.altitude_source = node.getChoiceOr("altitude_source", d.altitude_source, {"ultrasonic", "pad"});
  o.use_predicted = node.getBoolOr("use_predicted", d.use_predicted);
  o.use_degraded = node.getBoolOr("use_degraded", d.use_degraded);
  o.degraded_after_s = node.getDoubleOr("degraded_after_s", d.degraded_after_s, 0.01, 60.0);
  o.lost_after_s = node.getDoubleOr("lost_after_s", d.lost_after_s, 0.01, 600.0);
  if (o.lost_after_s <= o.degraded_after_s) {
    throw ConfigError(node.where("lost_after_s") + ": must exceed degraded_after_s");
  }
  o.flow_max_age_s = node.getDoubleOr("flow_max_age_s", d.flow_max_age_s, 1e-3, 10.0);
  o.altitude_rate_baseline_s =
      node.getDoubleOr("altitude_rate_baseline_s", d.altitude_rate_baseline_s, 0.01, 10.0);
  o.ultrasonic = UltrasonicOptions::fromConfig(node.childOrEmpty("ultrasonic"), d.ultrasonic);
  const UltrasonicOptions& u = o.ultrasonic;
  if (o.altitude_source == "ultrasonic" && !u.enabled) {
    throw ConfigError(node.where("altitude_source") +
                      ": 'ultrasonic' needs ultrasonic.enabled: true");
  }
  const ConfigNode k = node.childOrEmpty("kalman");
  k.requireOnlyKeys({"accel_noise_m_s2", "accel_bias_walk_m_s3", "pad_position_min_std_m",
                     "flow_velocity_min_std_m_s", "ultrasonic_std_m", "initial_position_std_m",
                     "initial_velocity_std_m_s", "initial_bias_std_m_s2", "gate_sigma",
                     "dead_reckoning_max_std_m"});
  PadKalmanOptions& kf = o.kalman;
  kf.accel_noise_m_s2 = k.getDoubleOr("accel_noise_m_s2", d.kalman.accel_noise_m_s2, 1e-4, 100.0);
  kf.accel_bias_walk_m_s3 =
      k.getDoubleOr("accel_bias_walk_m_s3", d.kalman.accel_bias_walk_m_s3, 0.0, 10.0);
  kf.pad_position_min_std_m =
      k.getDoubleOr("pad_position_min_std_m", d.kalman.pad_position_min_std_m, 1e-5, 10.0);
  kf.flow_velocity_min_std_m_s =
      k.getDoubleOr("flow_velocity_min_std_m_s", d.kalman.flow_velocity_min_std_m_s, 1e-5, 10.0);
  kf.ultrasonic_std_m = k.getDoubleOr("ultrasonic_std_m", d.kalman.ultrasonic_std_m, 1e-5, 10.0);
  kf.initial_position_std_m =
      k.getDoubleOr("initial_position_std_m", d.kalman.initial_position_std_m, 1e-5, 100.0);
  kf.initial_velocity_std_m_s =
      k.getDoubleOr("initial_velocity_std_m_s", d.kalman.initial_velocity_std_m_s, 1e-5, 100.0);
  kf.initial_bias_std_m_s2 =
      k.getDoubleOr("initial_bias_std_m_s2", d.kalman.initial_bias_std_m_s2, 0.0, 100.0);
  kf.gate_sigma = k.getDoubleOr("gate_sigma", d.kalman.gate_sigma, 0.0, 1000.0);
  kf.dead_reckoning_max_std_m =
      k.getDoubleOr("dead_reckoning_max_std_m", d.kalman.dead_reckoning_max_std_m, 0.0, 100.0);
  return o;
}

std::string PadEstimatorOptions::describe() const {
  std::ostringstream os;
  const UltrasonicOptions& u = ultrasonic;
  const PadKalmanOptions& k = kalman;
  os << "pad: mode " << mode << ", gravity_m_s2 " << gravity_m_s2 << ", attitude_max_age_s "
     << attitude_max_age_s << ", altitude_source " << altitude_source << "\n"
     << "pad observations: use_predicted " << (use_predicted ? "yes" : "no") << ", use_degraded "
     << (use_degraded ? "yes" : "no") << ", degraded_after_s " << degraded_after_s
     << ", lost_after_s " << lost_after_s << ", flow_max_age_s " << flow_max_age_s
     << ", altitude_rate_baseline_s " << altitude_rate_baseline_s << "\n"
     << "ultrasonic: " << (u.enabled ? "on" : "off") << ", t_B_U_m [" << u.t_B_U_m.transpose()
     << "], floor_z_W_m " << u.floor_z_W_m << ", range_m [" << u.min_range_m << ", "
     << u.max_range_m << "], max_tilt_deg " << u.max_tilt_deg << ", max_innovation_m "
     << u.max_innovation_m << " (relock after " << u.relock_after_samples << " within "
     << u.relock_consistency_m << " m), max_age_s " << u.max_age_s << "\n";
  if (mode == "kalman") {
    os << "kalman: accel_noise_m_s2 " << k.accel_noise_m_s2 << ", accel_bias_walk_m_s3 "
       << k.accel_bias_walk_m_s3 << ", pad_position_min_std_m " << k.pad_position_min_std_m
       << ", flow_velocity_min_std_m_s " << k.flow_velocity_min_std_m_s << ", ultrasonic_std_m "
       << k.ultrasonic_std_m << ", initial_position_std_m " << k.initial_position_std_m
       << ", initial_velocity_std_m_s " << k.initial_velocity_std_m_s << ", initial_bias_std_m_s2 "
       << k.initial_bias_std_m_s2 << ", gate_sigma " << k.gate_sigma
       << ", dead_reckoning_max_std_m " << k.dead_reckoning_max_std_m << "\n";
  }
  return os.str();
}

PadEstimatorOptions padEstimatorOptionsFromNode(const ConfigNode& root) {
  root.requireOnlyKeys({"estimator", "pad"});
  root.getChoice("estimator", {"pad"});
  return PadEstimatorOptions::fromConfig(root.childOrEmpty("pad"));
}

PadEstimatorOptions loadPadEstimatorOptions(const std::string& path) {
  return padEstimatorOptionsFromNode(ConfigNode::loadFile(path));
}

}  // namespace quadvio::backend
