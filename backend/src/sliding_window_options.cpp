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

RobustLoss lossFrom(const ConfigNode& n, const std::string& key) {
  const std::string v = n.getChoice(key, {"none", "huber", "cauchy"});
  if (v == "huber") return RobustLoss::kHuber;
  if (v == "cauchy") return RobustLoss::kCauchy;
  return RobustLoss::kNone;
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
  SlidingWindowOptions o;
  {
    const auto n = node.child("window");
    n.requireOnlyKeys({"size", "keyframe_min_parallax_px", "keyframe_min_tracks",
                       "keyframe_max_interval_s", "max_landmarks", "full_batch",
                       "first_estimate_jacobians"});
    o.window_size = static_cast<int>(n.getInt("size", 2, 200));
    o.keyframe_min_parallax_px = n.getDouble("keyframe_min_parallax_px", 0.0, 1000.0);
    o.keyframe_min_tracks = static_cast<int>(n.getInt("keyframe_min_tracks", 0, 100000));
    o.keyframe_max_interval_s = n.getDouble("keyframe_max_interval_s", 0.01, 100.0);
    o.max_landmarks = static_cast<int>(n.getInt("max_landmarks", 0, 100000));
    o.full_batch = n.getBool("full_batch");
    o.first_estimate_jacobians = n.getBool("first_estimate_jacobians");
  }
  {
    const auto n = node.child("imu");
    n.requireOnlyKeys({"gyroscope_noise_density", "gyroscope_random_walk",
                       "accelerometer_noise_density", "accelerometer_random_walk", "gravity_m_s2",
                       "integration"});
    o.imu_noise.gyro_noise_density = n.getDouble("gyroscope_noise_density", 1e-12, 1.0);
    o.imu_noise.gyro_random_walk = n.getDouble("gyroscope_random_walk", 1e-12, 1.0);
    o.imu_noise.accel_noise_density = n.getDouble("accelerometer_noise_density", 1e-12, 10.0);
    o.imu_noise.accel_random_walk = n.getDouble("accelerometer_random_walk", 1e-12, 10.0);
    o.gravity_m_s2 = n.getDouble("gravity_m_s2", 9.0, 10.5);
    o.integration = n.getChoice("integration", {"midpoint", "euler"}) == "euler"
                        ? ImuIntegrationMethod::kEuler
                        : ImuIntegrationMethod::kMidpoint;
  }
  o.imu_gate = ImuGateOptions::fromConfig(node.child("imu_gate"));
  {
    const auto n = node.child("health");
    n.requireOnlyKeys({"min_tracks", "max_imu_only_s", "recent_fault_s"});
    o.health_min_tracks = static_cast<int>(n.getInt("min_tracks", 0, 100000));
    o.health_max_imu_only_s = n.getDouble("max_imu_only_s", 0.01, 1e4);
    o.health_recent_fault_s = n.getDouble("recent_fault_s", 0.0, 1e4);
  }
  {
    const auto n = node.child("vision");
    n.requireOnlyKeys({"pixel_sigma_px", "loss", "loss_scale_sigma", "min_depth_m", "max_depth_m",
                       "max_reprojection_error_px"});
    o.pixel_sigma_px = n.getDouble("pixel_sigma_px", 1e-3, 100.0);
    o.visual_loss = lossFrom(n, "loss");
    o.visual_loss_scale = n.getDouble("loss_scale_sigma", 1e-3, 100.0);
    o.min_depth_m = n.getDouble("min_depth_m", 1e-3, 1e3);
    o.max_depth_m = n.getDouble("max_depth_m", o.min_depth_m, 1e4);
    o.max_reprojection_error_px = n.getDouble("max_reprojection_error_px", 0.01, 1000.0);
  }
  {
    const auto n = node.child("ultrasonic");
    n.requireOnlyKeys({"enabled", "sigma_m", "loss", "loss_scale_sigma", "min_range_m",
                       "max_range_m", "max_tilt_deg", "gate_chi2", "max_propagation_s", "T_B_U"});
    o.use_range = n.getBool("enabled");
    o.range.sigma_m = n.getDouble("sigma_m", 1e-5, 10.0);
    o.range.loss = lossFrom(n, "loss");
    o.range.loss_scale = n.getDouble("loss_scale_sigma", 1e-3, 100.0);
    o.range.min_range_m = n.getDouble("min_range_m", 0.0, 100.0);
    o.range.max_range_m = n.getDouble("max_range_m", o.range.min_range_m, 100.0);
    if (!(o.range.max_range_m > o.range.min_range_m)) {
      throw ConfigError(n.where("max_range_m") + ": must be above min_range_m");
    }
    o.range.max_tilt_rad = n.getDouble("max_tilt_deg", 0.0, 89.0) * kDegToRad;
    o.range.gate_chi2 = n.getDouble("gate_chi2", 1e-3, 1e6);
    o.range_max_propagation_s = n.getDouble("max_propagation_s", 0.0, 100.0);
    const auto m = n.child("T_B_U");
    m.requireOnlyKeys({"translation_m", "rpy_deg"});
    const auto t = m.getDoubleList("translation_m", 3);
    const auto r = m.getDoubleList("rpy_deg", 3);
    o.T_B_U = SE3(rotationFromRollPitchYaw(r[0] * kDegToRad, r[1] * kDegToRad, r[2] * kDegToRad),
                  Vec3(t[0], t[1], t[2]));
  }
  {
    const auto n = node.child("standstill");
    n.requireOnlyKeys({"zero_velocity", "sigma_m_s", "window_s", "max_parallax_px",
                       "max_mean_rate_rad_s", "max_gravity_error_m_s2", "min_features",
                       "keyframe_interval_s", "pose_sigma_m", "rotation_sigma_deg", "max_range_m"});
    o.zero_velocity = n.getBool("zero_velocity");
    o.zero_velocity_sigma_m_s = n.getDouble("sigma_m_s", 1e-6, 10.0);
    o.standstill_window_s = n.getDouble("window_s", 0.01, 10.0);
    o.standstill_max_parallax_px = n.getDouble("max_parallax_px", 0.0, 100.0);
    o.standstill_max_mean_rate_rad_s = n.getDouble("max_mean_rate_rad_s", 0.0, 10.0);
    o.standstill_max_gravity_error_m_s2 = n.getDouble("max_gravity_error_m_s2", 0.0, 10.0);
    o.standstill_min_features = static_cast<int>(n.getInt("min_features", 1, 100000));
    o.standstill_max_range_m = n.getDouble("max_range_m", 0.0, 100.0);
    o.standstill_keyframe_interval_s = n.getDouble("keyframe_interval_s", 0.01, 100.0);
    o.standstill_pose_sigma_m = n.getDouble("pose_sigma_m", 0.0, 10.0);
    o.standstill_rotation_sigma_rad = n.getDouble("rotation_sigma_deg", 1e-9, 180.0) * kDegToRad;
  }
  {
    const auto n = node.child("initialisation");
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
    o.init_window_s = n.getDouble("window_s", 0.01, 60.0);
    o.init_max_mean_rate_rad_s = n.getDouble("max_mean_rate_rad_s", 0.0, 10.0);
    o.init_max_gravity_error_m_s2 = n.getDouble("max_gravity_error_m_s2", 0.0, 10.0);
    o.init_max_parallax_px = n.getDouble("max_parallax_px", 0.0, 1000.0);
    o.init_min_features = static_cast<int>(n.getInt("min_features", 0, 100000));
    o.init_noise_inflation_ratio = n.getDouble("noise_inflation_ratio", 0.0, 1e6);
    o.init_sigma_position_m = n.getDouble("sigma_position_m", 1e-9, 1e3);
    o.init_sigma_yaw_rad = n.getDouble("sigma_yaw_deg", 1e-9, 180.0) * kDegToRad;
    o.init_sigma_roll_pitch_rad = n.getDouble("sigma_roll_pitch_deg", 1e-9, 180.0) * kDegToRad;
    o.init_sigma_velocity_m_s = n.getDouble("sigma_velocity_m_s", 1e-9, 1e3);
    o.init_sigma_gyro_bias_rad_s = n.getDouble("sigma_gyro_bias_rad_s", 1e-9, 10.0);
    o.init_sigma_accel_bias_m_s2 = n.getDouble("sigma_accel_bias_m_s2", 1e-9, 100.0);
    o.moving_start = n.getBool("moving_start");
    o.moving_window_s = n.getDouble("moving_window_s", 0.05, 60.0);
    o.moving_min_frames = static_cast<int>(n.getInt("moving_min_frames", 3, 100000));
    o.moving_min_features = static_cast<int>(n.getInt("moving_min_features", 3, 100000));
    o.moving_min_inliers = static_cast<int>(n.getInt("moving_min_inliers", 3, 100000));
    o.moving_ransac_threshold_m = n.getDouble("moving_ransac_threshold_m", 1e-6, 100.0);
    o.moving_max_gravity_error_m_s2 = n.getDouble("moving_max_gravity_error_m_s2", 0.0, 10.0);
    o.moving_sigma_velocity_m_s = n.getDouble("moving_sigma_velocity_m_s", 1e-9, 1e3);
    o.moving_sigma_roll_pitch_rad =
        n.getDouble("moving_sigma_roll_pitch_deg", 1e-9, 180.0) * kDegToRad;
  }
  {
    const auto n = node.child("solver");
    n.requireOnlyKeys(
        {"linear_solver", "max_iterations", "function_tolerance", "max_time_s", "covariance"});
    const std::string ls =
        n.getChoice("linear_solver", {"dense_schur", "sparse_schur", "iterative_schur"});
    o.solver = ls == "sparse_schur"      ? SchurSolver::kSparseSchur
               : ls == "iterative_schur" ? SchurSolver::kIterativeSchur
                                         : SchurSolver::kDenseSchur;
    o.max_iterations = static_cast<int>(n.getInt("max_iterations", 1, 1000));
    o.function_tolerance = n.getDouble("function_tolerance", 1e-16, 0.1);
    o.max_solver_time_s = n.getDouble("max_time_s", 0.0, 1e4);
    o.compute_covariance = n.getBool("covariance");
  }
  return o;
}

std::string SlidingWindowOptions::describe() const {
  std::ostringstream os;
  const Vec3 rpy = rollPitchYawFromRotation(T_B_U.rotationMatrix()) / kDegToRad;
  os << "sliding_window:\n"
     << "  window: size " << window_size << ", keyframe when parallax > "
     << keyframe_min_parallax_px << " px or shared tracks < " << keyframe_min_tracks << " or after "
     << keyframe_max_interval_s << " s; landmarks seen by >= 2 states, at most "
     << (max_landmarks > 0 ? std::to_string(max_landmarks) : std::string("all")) << "; "
     << (full_batch ? "full batch (nothing marginalised)" : "oldest keyframe marginalised")
     << (first_estimate_jacobians ? ", first-estimate Jacobians" : "") << "\n"
     << "  imu: gyro " << imu_noise.gyro_noise_density << " rad/s/sqrt(Hz), rw "
     << imu_noise.gyro_random_walk << "; accel " << imu_noise.accel_noise_density
     << " m/s^2/sqrt(Hz), rw " << imu_noise.accel_random_walk << "; g " << gravity_m_s2
     << " m/s^2; " << (integration == ImuIntegrationMethod::kEuler ? "euler" : "midpoint") << "\n"
     << "  " << imu_gate.describe() << "\n"
     << "  health: camera outage below " << health_min_tracks
     << " features, IMU only for <= " << health_max_imu_only_s
     << " s then lost and restarted; faults within " << health_recent_fault_s << " s: degraded\n"
     << "  vision: sigma " << pixel_sigma_px << " px, " << lossName(visual_loss) << " at "
     << visual_loss_scale << " sigma, depth [" << min_depth_m << ", " << max_depth_m
     << "] m, outliers above " << max_reprojection_error_px << " px\n"
     << "  ultrasonic: " << (use_range ? "on" : "off") << ", sigma " << range.sigma_m << " m, "
     << lossName(range.loss) << " at " << range.loss_scale << " sigma, [" << range.min_range_m
     << ", " << range.max_range_m << "] m, tilt <= " << range.max_tilt_rad / kDegToRad
     << " deg, gate chi2 " << range.gate_chi2
     << ", tied to the state before over <= " << range_max_propagation_s << " s, T_B_U t ["
     << T_B_U.translation().transpose() << "] m rpy [" << rpy.transpose() << "] deg\n"
     << "  standstill: zero velocity " << (zero_velocity ? "on" : "off") << " (sigma "
     << zero_velocity_sigma_m_s << " m/s) when over " << standstill_window_s
     << " s median parallax <= " << standstill_max_parallax_px
     << " px (>= " << standstill_min_features
     << " features), |mean gyro - b_g| <= " << standstill_max_mean_rate_rad_s
     << " rad/s, | |mean accel - b_a| - g | <= " << standstill_max_gravity_error_m_s2
     << " m/s^2, no valid range above " << standstill_max_range_m << " m (0: off); keyframes every "
     << standstill_keyframe_interval_s << " s at rest; no-motion factor to the last keyframe sigma "
     << standstill_pose_sigma_m << " m, " << standstill_rotation_sigma_rad / kDegToRad << " deg\n"
     << "  initialisation: static over " << init_window_s
     << " s, |mean gyro| <= " << init_max_mean_rate_rad_s
     << " rad/s, | |mean accel| - g | <= " << init_max_gravity_error_m_s2
     << " m/s^2, median parallax <= " << init_max_parallax_px << " px (>= " << init_min_features
     << " features); IMU densities raised to the measured vibration above "
     << init_noise_inflation_ratio << " x; prior sigmas pos " << init_sigma_position_m << " m, yaw "
     << init_sigma_yaw_rad / kDegToRad << " deg, roll/pitch "
     << init_sigma_roll_pitch_rad / kDegToRad << " deg, vel " << init_sigma_velocity_m_s
     << " m/s, bg " << init_sigma_gyro_bias_rad_s << " rad/s, ba " << init_sigma_accel_bias_m_s2
     << " m/s^2; moving start " << (moving_start ? "on" : "off") << " over " << moving_window_s
     << " s (>= " << moving_min_frames << " frames, >= " << moving_min_features
     << " stereo points each, >= " << moving_min_inliers << " RANSAC inliers at "
     << moving_ransac_threshold_m
     << " m x depth^2, | |g| - g | <= " << moving_max_gravity_error_m_s2
     << " m/s^2), prior sigmas vel " << moving_sigma_velocity_m_s << " m/s, roll/pitch "
     << moving_sigma_roll_pitch_rad / kDegToRad << " deg\n"
     << "  solver: "
     << (solver == SchurSolver::kDenseSchur    ? "dense_schur"
         : solver == SchurSolver::kSparseSchur ? "sparse_schur"
                                               : "iterative_schur")
     << ", <= " << max_iterations << " iterations (converged at a relative cost decrease below "
     << function_tolerance << "), ";
  if (max_solver_time_s > 0.0) {
    os << "<= " << max_solver_time_s << " s";
  } else {
    os << "no time limit";
  }
  os << ", covariance " << (compute_covariance ? "on" : "off") << "\n";
  return os.str();
}

SlidingWindowOptions loadSlidingWindowOptions(const std::string& path) {
  const ConfigNode root = ConfigNode::loadFile(path);
  root.requireOnlyKeys({"estimator", "sliding_window"});
  if (root.getChoice("estimator", {"sliding_window"}) != "sliding_window") {
    throw ConfigError(root.where("estimator") + ": expected sliding_window");
  }
  return SlidingWindowOptions::fromConfig(root.child("sliding_window"));
}

VisualInertialAlignmentOptions movingStartAlignmentOptions(const SlidingWindowOptions& w) {
  VisualInertialAlignmentOptions o;
  o.min_frames = w.moving_min_frames;
  o.min_stereo_features = w.moving_min_features;
  o.min_inliers = w.moving_min_inliers;
  o.ransac_threshold_m = w.moving_ransac_threshold_m;
  o.max_gravity_error_m_s2 = w.moving_max_gravity_error_m_s2;
  o.min_depth_m = w.min_depth_m;
  o.max_depth_m = w.max_depth_m;
  o.max_reprojection_error_px = w.max_reprojection_error_px;
  o.pixel_sigma_px = w.pixel_sigma_px;
  o.imu_noise = w.imu_noise;
  o.gravity_m_s2 = w.gravity_m_s2;
  o.integration = w.integration;
  return o;
}

}  // namespace quadvio::backend
