// SlidingWindowOptions from YAML (docs/config.md, "Estimator files (sliding window)").
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "quadvio/backend/sliding_window.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {

namespace {

constexpr double kDegToRad = M_PI / 180.0;

RobustLoss lossFrom(const ConfigNode& n, const std::string& key, RobustLoss fallback) {
  if (!n.has(key)) return fallback;
  const std::string v = n.getChoice(key, {"none", "huber", "cauchy"});
  if (v == "huber") return RobustLoss::kHuber;
  if (v == "cauchy") return RobustLoss::kCauchy;
  return RobustLoss::kNone;
}

// An angle written in degrees and kept in radians; an omitted key keeps `fallback_rad` exactly.
double radiansOr(const ConfigNode& n, const std::string& key_deg, double fallback_rad,
                 double min_deg, double max_deg) {
  return n.has(key_deg) ? n.getDouble(key_deg, min_deg, max_deg) * kDegToRad : fallback_rad;
}

const char* lossName(RobustLoss l) {
  switch (l) {
    case RobustLoss::kHuber:
      return "huber";
    case RobustLoss::kCauchy:
      return "cauchy";
    case RobustLoss::kNone:
      break;
  }
  return "none";
}

}  // namespace

SlidingWindowOptions SlidingWindowOptions::fromConfig(const ConfigNode& node) {
  node.requireOnlyKeys({"window", "imu", "imu_gate", "health", "vision", "ultrasonic", "standstill",
                        "initialisation", "solver"});
  const SlidingWindowOptions d;
  SlidingWindowOptions o;
  {
    const auto n = node.childOrEmpty("window");
    n.requireOnlyKeys({"size", "keyframe_min_parallax_px", "keyframe_min_tracks",
                       "keyframe_max_interval_s", "anchor_min_shared_tracks", "max_landmarks",
                       "full_batch", "first_estimate_jacobians"});
    o.window.size = static_cast<int>(n.getIntOr("size", d.window.size, 2, 200));
    o.window.keyframe_min_parallax_px =
        n.getDoubleOr("keyframe_min_parallax_px", d.window.keyframe_min_parallax_px, 0.0, 1000.0);
    o.window.keyframe_min_tracks = static_cast<int>(
        n.getIntOr("keyframe_min_tracks", d.window.keyframe_min_tracks, 0, 100000));
    o.window.keyframe_max_interval_s =
        n.getDoubleOr("keyframe_max_interval_s", d.window.keyframe_max_interval_s, 0.01, 100.0);
    o.window.anchor_min_shared_tracks = static_cast<int>(
        n.getIntOr("anchor_min_shared_tracks", d.window.anchor_min_shared_tracks, 0, 100000));
    o.window.max_landmarks =
        static_cast<int>(n.getIntOr("max_landmarks", d.window.max_landmarks, 0, 100000));
    o.window.full_batch = n.getBoolOr("full_batch", d.window.full_batch);
    o.window.first_estimate_jacobians =
        n.getBoolOr("first_estimate_jacobians", d.window.first_estimate_jacobians);
  }
  {
    const auto n = node.childOrEmpty("imu");
    n.requireOnlyKeys({"gyroscope_noise_density", "gyroscope_random_walk",
                       "accelerometer_noise_density", "accelerometer_random_walk", "gravity_m_s2",
                       "integration"});
    o.imu.noise.gyro_noise_density =
        n.getDoubleOr("gyroscope_noise_density", d.imu.noise.gyro_noise_density, 1e-12, 1.0);
    o.imu.noise.gyro_random_walk =
        n.getDoubleOr("gyroscope_random_walk", d.imu.noise.gyro_random_walk, 1e-12, 1.0);
    o.imu.noise.accel_noise_density =
        n.getDoubleOr("accelerometer_noise_density", d.imu.noise.accel_noise_density, 1e-12, 10.0);
    o.imu.noise.accel_random_walk =
        n.getDoubleOr("accelerometer_random_walk", d.imu.noise.accel_random_walk, 1e-12, 10.0);
    o.imu.gravity_m_s2 = n.getDoubleOr("gravity_m_s2", d.imu.gravity_m_s2, 9.0, 10.5);
    if (n.has("integration")) {
      o.imu.integration = n.getChoice("integration", {"midpoint", "euler"}) == "euler"
                              ? ImuIntegrationMethod::kEuler
                              : ImuIntegrationMethod::kMidpoint;
    }
  }
  o.imu_gate = ImuGateOptions::fromConfig(node.childOrEmpty("imu_gate"), d.imu_gate);
  {
    const auto n = node.childOrEmpty("health");
    n.requireOnlyKeys({"min_tracks", "max_imu_only_s", "recent_fault_s"});
    o.health.min_tracks =
        static_cast<int>(n.getIntOr("min_tracks", d.health.min_tracks, 0, 100000));
    o.health.max_imu_only_s = n.getDoubleOr("max_imu_only_s", d.health.max_imu_only_s, 0.01, 1e4);
    o.health.recent_fault_s = n.getDoubleOr("recent_fault_s", d.health.recent_fault_s, 0.0, 1e4);
  }
  {
    const auto n = node.childOrEmpty("vision");
    n.requireOnlyKeys({"pixel_sigma_px", "loss", "loss_scale_sigma", "min_depth_m", "max_depth_m",
                       "max_reprojection_error_px"});
    o.vision.pixel_sigma_px = n.getDoubleOr("pixel_sigma_px", d.vision.pixel_sigma_px, 1e-3, 100.0);
    o.vision.loss = lossFrom(n, "loss", d.vision.loss);
    o.vision.loss_scale_sigma =
        n.getDoubleOr("loss_scale_sigma", d.vision.loss_scale_sigma, 1e-3, 100.0);
    o.vision.min_depth_m = n.getDoubleOr("min_depth_m", d.vision.min_depth_m, 1e-3, 1e3);
    o.vision.max_depth_m =
        n.getDoubleOr("max_depth_m", d.vision.max_depth_m, o.vision.min_depth_m, 1e4);
    o.vision.max_reprojection_error_px = n.getDoubleOr(
        "max_reprojection_error_px", d.vision.max_reprojection_error_px, 0.01, 1000.0);
  }
  {
    const auto n = node.childOrEmpty("ultrasonic");
    n.requireOnlyKeys({"enabled", "sigma_m", "loss", "loss_scale_sigma", "min_range_m",
                       "max_range_m", "max_tilt_deg", "gate_chi2", "max_propagation_s", "T_B_U"});
    o.ultrasonic.enabled = n.getBoolOr("enabled", d.ultrasonic.enabled);
    o.ultrasonic.sigma_m = n.getDoubleOr("sigma_m", d.ultrasonic.sigma_m, 1e-5, 10.0);
    o.ultrasonic.loss = lossFrom(n, "loss", d.ultrasonic.loss);
    o.ultrasonic.loss_scale =
        n.getDoubleOr("loss_scale_sigma", d.ultrasonic.loss_scale, 1e-3, 100.0);
    o.ultrasonic.min_range_m = n.getDoubleOr("min_range_m", d.ultrasonic.min_range_m, 0.0, 100.0);
    o.ultrasonic.max_range_m =
        n.getDoubleOr("max_range_m", d.ultrasonic.max_range_m, o.ultrasonic.min_range_m, 100.0);
    if (!(o.ultrasonic.max_range_m > o.ultrasonic.min_range_m)) {
      throw ConfigError(n.where("max_range_m") + ": must be above min_range_m");
    }
    o.ultrasonic.max_tilt_rad = radiansOr(n, "max_tilt_deg", d.ultrasonic.max_tilt_rad, 0.0, 89.0);
    o.ultrasonic.gate_chi2 = n.getDoubleOr("gate_chi2", d.ultrasonic.gate_chi2, 1e-3, 1e6);
    o.ultrasonic.max_propagation_s =
        n.getDoubleOr("max_propagation_s", d.ultrasonic.max_propagation_s, 0.0, 100.0);
    const auto m = n.childOrEmpty("T_B_U");
    m.requireOnlyKeys({"translation_m", "rpy_deg"});
    Quat q_B_U = d.ultrasonic.T_B_U.quaternion();
    Vec3 t_B_U = d.ultrasonic.T_B_U.translation();
    if (m.has("rpy_deg")) {
      const auto r = m.getDoubleList("rpy_deg", 3);
      q_B_U = Quat(rotationFromRollPitchYaw(r[0] * kDegToRad, r[1] * kDegToRad, r[2] * kDegToRad));
    }
    if (m.has("translation_m")) {
      const auto t = m.getDoubleList("translation_m", 3);
      t_B_U = Vec3(t[0], t[1], t[2]);
    }
    o.ultrasonic.T_B_U = SE3(q_B_U, t_B_U);
  }
  {
    const auto n = node.childOrEmpty("standstill");
    n.requireOnlyKeys({"zero_velocity", "sigma_m_s", "window_s", "max_parallax_px",
                       "max_mean_rate_rad_s", "max_gravity_error_m_s2", "min_features",
                       "keyframe_interval_s", "pose_sigma_m", "rotation_sigma_deg", "max_range_m"});
    o.standstill.zero_velocity = n.getBoolOr("zero_velocity", d.standstill.zero_velocity);
    o.standstill.sigma_m_s = n.getDoubleOr("sigma_m_s", d.standstill.sigma_m_s, 1e-6, 10.0);
    o.standstill.window_s = n.getDoubleOr("window_s", d.standstill.window_s, 0.01, 10.0);
    o.standstill.max_parallax_px =
        n.getDoubleOr("max_parallax_px", d.standstill.max_parallax_px, 0.0, 100.0);
    o.standstill.max_mean_rate_rad_s =
        n.getDoubleOr("max_mean_rate_rad_s", d.standstill.max_mean_rate_rad_s, 0.0, 10.0);
    o.standstill.max_gravity_error_m_s2 =
        n.getDoubleOr("max_gravity_error_m_s2", d.standstill.max_gravity_error_m_s2, 0.0, 10.0);
    o.standstill.min_features =
        static_cast<int>(n.getIntOr("min_features", d.standstill.min_features, 1, 100000));
    o.standstill.max_range_m = n.getDoubleOr("max_range_m", d.standstill.max_range_m, 0.0, 100.0);
    o.standstill.keyframe_interval_s =
        n.getDoubleOr("keyframe_interval_s", d.standstill.keyframe_interval_s, 0.01, 100.0);
    o.standstill.pose_sigma_m = n.getDoubleOr("pose_sigma_m", d.standstill.pose_sigma_m, 0.0, 10.0);
    o.standstill.rotation_sigma_rad =
        radiansOr(n, "rotation_sigma_deg", d.standstill.rotation_sigma_rad, 1e-9, 180.0);
  }
  {
    const auto n = node.childOrEmpty("initialisation");
    // The static start's keys, then the moving start's.
    std::vector<std::string> keys{
        "window_s",           "max_mean_rate_rad_s",   "max_gravity_error_m_s2",
        "max_parallax_px",    "min_features",          "noise_inflation_ratio",
        "sigma_position_m",   "sigma_yaw_deg",         "sigma_roll_pitch_deg",
        "sigma_velocity_m_s", "sigma_gyro_bias_rad_s", "sigma_accel_bias_m_s2"};
    for (const char* k :
         {"moving_start", "moving_window_s", "moving_min_frames", "moving_min_features",
          "moving_min_inliers", "moving_ransac_threshold_m", "moving_max_gravity_error_m_s2",
          "moving_sigma_velocity_m_s", "moving_sigma_roll_pitch_deg"}) {
      keys.emplace_back(k);
    }
    n.requireOnlyKeys(keys);
    o.initialisation.window_s = n.getDoubleOr("window_s", d.initialisation.window_s, 0.01, 60.0);
    o.initialisation.max_mean_rate_rad_s =
        n.getDoubleOr("max_mean_rate_rad_s", d.initialisation.max_mean_rate_rad_s, 0.0, 10.0);
    o.initialisation.max_gravity_error_m_s2 =
        n.getDoubleOr("max_gravity_error_m_s2", d.initialisation.max_gravity_error_m_s2, 0.0, 10.0);
    o.initialisation.max_parallax_px =
        n.getDoubleOr("max_parallax_px", d.initialisation.max_parallax_px, 0.0, 1000.0);
    o.initialisation.min_features =
        static_cast<int>(n.getIntOr("min_features", d.initialisation.min_features, 0, 100000));
    o.initialisation.noise_inflation_ratio =
        n.getDoubleOr("noise_inflation_ratio", d.initialisation.noise_inflation_ratio, 0.0, 1e6);
    o.initialisation.sigma_position_m =
        n.getDoubleOr("sigma_position_m", d.initialisation.sigma_position_m, 1e-9, 1e3);
    o.initialisation.sigma_yaw_rad =
        radiansOr(n, "sigma_yaw_deg", d.initialisation.sigma_yaw_rad, 1e-9, 180.0);
    o.initialisation.sigma_roll_pitch_rad =
        radiansOr(n, "sigma_roll_pitch_deg", d.initialisation.sigma_roll_pitch_rad, 1e-9, 180.0);
    o.initialisation.sigma_velocity_m_s =
        n.getDoubleOr("sigma_velocity_m_s", d.initialisation.sigma_velocity_m_s, 1e-9, 1e3);
    o.initialisation.sigma_gyro_bias_rad_s =
        n.getDoubleOr("sigma_gyro_bias_rad_s", d.initialisation.sigma_gyro_bias_rad_s, 1e-9, 10.0);
    o.initialisation.sigma_accel_bias_m_s2 =
        n.getDoubleOr("sigma_accel_bias_m_s2", d.initialisation.sigma_accel_bias_m_s2, 1e-9, 100.0);
    o.initialisation.moving_start = n.getBoolOr("moving_start", d.initialisation.moving_start);
    o.initialisation.moving_window_s =
        n.getDoubleOr("moving_window_s", d.initialisation.moving_window_s, 0.05, 60.0);
    o.initialisation.moving_min_frames = static_cast<int>(
        n.getIntOr("moving_min_frames", d.initialisation.moving_min_frames, 3, 100000));
    o.initialisation.moving_min_features = static_cast<int>(
        n.getIntOr("moving_min_features", d.initialisation.moving_min_features, 3, 100000));
    o.initialisation.moving_min_inliers = static_cast<int>(
        n.getIntOr("moving_min_inliers", d.initialisation.moving_min_inliers, 3, 100000));
    o.initialisation.moving_ransac_threshold_m = n.getDoubleOr(
        "moving_ransac_threshold_m", d.initialisation.moving_ransac_threshold_m, 1e-6, 100.0);
    o.initialisation.moving_max_gravity_error_m_s2 = n.getDoubleOr(
        "moving_max_gravity_error_m_s2", d.initialisation.moving_max_gravity_error_m_s2, 0.0, 10.0);
    o.initialisation.moving_sigma_velocity_m_s = n.getDoubleOr(
        "moving_sigma_velocity_m_s", d.initialisation.moving_sigma_velocity_m_s, 1e-9, 1e3);
    o.initialisation.moving_sigma_roll_pitch_rad =
        radiansOr(n, "moving_sigma_roll_pitch_deg", d.initialisation.moving_sigma_roll_pitch_rad,
                  1e-9, 180.0);
  }
  {
    const auto n = node.childOrEmpty("solver");
    n.requireOnlyKeys(
        {"linear_solver", "max_iterations", "function_tolerance", "max_time_s", "covariance"});
    if (n.has("linear_solver")) {
      const std::string ls =
          n.getChoice("linear_solver", {"dense_schur", "sparse_schur", "iterative_schur"});
      o.solver.linear_solver = ls == "sparse_schur"      ? SchurSolver::kSparseSchur
                               : ls == "iterative_schur" ? SchurSolver::kIterativeSchur
                                                         : SchurSolver::kDenseSchur;
    }
    o.solver.max_iterations =
        static_cast<int>(n.getIntOr("max_iterations", d.solver.max_iterations, 1, 1000));
    o.solver.function_tolerance =
        n.getDoubleOr("function_tolerance", d.solver.function_tolerance, 1e-16, 0.1);
    o.solver.max_time_s = n.getDoubleOr("max_time_s", d.solver.max_time_s, 0.0, 1e4);
    o.solver.covariance = n.getBoolOr("covariance", d.solver.covariance);
  }
  return o;
}

std::string SlidingWindowOptions::describe() const {
  std::ostringstream os;
  const Vec3 rpy = rollPitchYawFromRotation(ultrasonic.T_B_U.rotationMatrix()) / kDegToRad;
  os << "sliding_window:\n"
     << "  window: size " << window.size << ", keyframe when parallax > "
     << window.keyframe_min_parallax_px << " px or shared tracks < " << window.keyframe_min_tracks
     << " or after " << window.keyframe_max_interval_s
     << " s; landmarks seen by >= 2 states, at most "
     << (window.max_landmarks > 0 ? std::to_string(window.max_landmarks) : std::string("all"))
     << "; "
     << (window.full_batch ? "full batch (nothing marginalised)"
         : window.anchor_min_shared_tracks > 0
             ? "oldest keyframe marginalised unless it shares >= " +
                   std::to_string(window.anchor_min_shared_tracks) +
                   " landmarks with the newest (then the second oldest)"
             : std::string("oldest keyframe marginalised"))
     << (window.first_estimate_jacobians ? ", first-estimate Jacobians" : "") << "\n"
     << "  imu: gyro " << imu.noise.gyro_noise_density << " rad/s/sqrt(Hz), rw "
     << imu.noise.gyro_random_walk << "; accel " << imu.noise.accel_noise_density
     << " m/s^2/sqrt(Hz), rw " << imu.noise.accel_random_walk << "; g " << imu.gravity_m_s2
     << " m/s^2; " << (imu.integration == ImuIntegrationMethod::kEuler ? "euler" : "midpoint")
     << "\n"
     << "  " << imu_gate.describe() << "\n"
     << "  health: camera outage below " << health.min_tracks
     << " features, IMU only for <= " << health.max_imu_only_s
     << " s then lost and restarted; faults within " << health.recent_fault_s << " s: degraded\n"
     << "  vision: sigma " << vision.pixel_sigma_px << " px, " << lossName(vision.loss) << " at "
     << vision.loss_scale_sigma << " sigma, depth [" << vision.min_depth_m << ", "
     << vision.max_depth_m << "] m, outliers above " << vision.max_reprojection_error_px << " px\n"
     << "  ultrasonic: " << (ultrasonic.enabled ? "on" : "off") << ", sigma " << ultrasonic.sigma_m
     << " m, " << lossName(ultrasonic.loss) << " at " << ultrasonic.loss_scale << " sigma, ["
     << ultrasonic.min_range_m << ", " << ultrasonic.max_range_m
     << "] m, tilt <= " << ultrasonic.max_tilt_rad / kDegToRad << " deg, gate chi2 "
     << ultrasonic.gate_chi2
     << ", tied to the state before over <= " << ultrasonic.max_propagation_s
     << " s, ultrasonic.T_B_U t [" << ultrasonic.T_B_U.translation().transpose() << "] m rpy ["
     << rpy.transpose() << "] deg\n"
     << "  standstill: zero velocity " << (standstill.zero_velocity ? "on" : "off") << " (sigma "
     << standstill.sigma_m_s << " m/s) when over " << standstill.window_s
     << " s median parallax <= " << standstill.max_parallax_px
     << " px (>= " << standstill.min_features
     << " features), |mean gyro - b_g| <= " << standstill.max_mean_rate_rad_s
     << " rad/s, | |mean accel - b_a| - g | <= " << standstill.max_gravity_error_m_s2
     << " m/s^2, no valid ultrasonic above " << standstill.max_range_m
     << " m (0: off); keyframes every " << standstill.keyframe_interval_s
     << " s at rest; no-motion factor to the last keyframe sigma " << standstill.pose_sigma_m
     << " m, " << standstill.rotation_sigma_rad / kDegToRad << " deg\n"
     << "  initialisation: static over " << initialisation.window_s
     << " s, |mean gyro| <= " << initialisation.max_mean_rate_rad_s
     << " rad/s, | |mean accel| - g | <= " << initialisation.max_gravity_error_m_s2
     << " m/s^2, median parallax <= " << initialisation.max_parallax_px
     << " px (>= " << initialisation.min_features
     << " features); IMU densities raised to the measured vibration above "
     << initialisation.noise_inflation_ratio << " x; prior sigmas pos "
     << initialisation.sigma_position_m << " m, yaw " << initialisation.sigma_yaw_rad / kDegToRad
     << " deg, roll/pitch " << initialisation.sigma_roll_pitch_rad / kDegToRad << " deg, vel "
     << initialisation.sigma_velocity_m_s << " m/s, bg " << initialisation.sigma_gyro_bias_rad_s
     << " rad/s, ba " << initialisation.sigma_accel_bias_m_s2 << " m/s^2; moving start "
     << (initialisation.moving_start ? "on" : "off") << " over " << initialisation.moving_window_s
     << " s (>= " << initialisation.moving_min_frames
     << " frames, >= " << initialisation.moving_min_features
     << " stereo points each, >= " << initialisation.moving_min_inliers << " RANSAC inliers at "
     << initialisation.moving_ransac_threshold_m
     << " m x depth^2, | |g| - g | <= " << initialisation.moving_max_gravity_error_m_s2
     << " m/s^2), prior sigmas vel " << initialisation.moving_sigma_velocity_m_s
     << " m/s, roll/pitch " << initialisation.moving_sigma_roll_pitch_rad / kDegToRad << " deg\n"
     << "  solver.linear_solver: "
     << (solver.linear_solver == SchurSolver::kDenseSchur    ? "dense_schur"
         : solver.linear_solver == SchurSolver::kSparseSchur ? "sparse_schur"
                                                             : "iterative_schur")
     << ", <= " << solver.max_iterations
     << " iterations (converged at a relative cost decrease below " << solver.function_tolerance
     << "), ";
  if (solver.max_time_s > 0.0) {
    os << "<= " << solver.max_time_s << " s";
  } else {
    os << "no time limit";
  }
  os << ", covariance " << (solver.covariance ? "on" : "off") << "\n";
  return os.str();
}

SlidingWindowOptions loadSlidingWindowOptions(const std::string& path) {
  const ConfigNode root = ConfigNode::loadFile(path);
  root.requireOnlyKeys({"estimator", "sliding_window"});
  if (root.getChoice("estimator", {"sliding_window"}) != "sliding_window") {
    throw ConfigError(root.where("estimator") + ": expected sliding_window");
  }
  return SlidingWindowOptions::fromConfig(root.childOrEmpty("sliding_window"));
}

VisualInertialAlignmentOptions movingStartAlignmentOptions(const SlidingWindowOptions& w) {
  VisualInertialAlignmentOptions o;
  o.min_frames = w.initialisation.moving_min_frames;
  o.min_stereo_features = w.initialisation.moving_min_features;
  o.min_inliers = w.initialisation.moving_min_inliers;
  o.ransac_threshold_m = w.initialisation.moving_ransac_threshold_m;
  o.max_gravity_error_m_s2 = w.initialisation.moving_max_gravity_error_m_s2;
  o.min_depth_m = w.vision.min_depth_m;
  o.max_depth_m = w.vision.max_depth_m;
  o.max_reprojection_error_px = w.vision.max_reprojection_error_px;
  o.pixel_sigma_px = w.vision.pixel_sigma_px;
  o.imu_noise = w.imu.noise;
  o.gravity_m_s2 = w.imu.gravity_m_s2;
  o.integration = w.imu.integration;
  return o;
}

}  // namespace quadvio::backend
