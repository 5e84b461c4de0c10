// The sliding window's options: the shipped files, strict keys and one truth for the defaults.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <vector>

#include "../frontend/frontend_fixtures.hpp"
#include "quadvio/backend/sliding_window.hpp"
#include "quadvio/calib/rig_io.hpp"
#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/frontend/stereo_frontend.hpp"
#include "quadvio/sim/feature_camera.hpp"
#include "quadvio/sim/replay.hpp"
#include "quadvio/sim/scene.hpp"
#include "quadvio/sim/sensors.hpp"
#include "quadvio/sim/trajectory_spline.hpp"
#include "sliding_window_fixtures.hpp"
#include "test_util.hpp"

namespace quadvio::backend {
namespace {

using namespace test_fixtures;

TEST(SlidingWindowOptions, ShippedFullBatchDiffersFromTheWindowInTheBatchKeysOnly) {
  // config/estimators/full_batch.yaml (the `full_batch` estimator of `quadvio compare`) is the
  // window's file with nothing marginalised, every landmark, and a solve to convergence.
  const SlidingWindowOptions w =
      loadSlidingWindowOptions(sourcePath("config/estimators/sliding_window.yaml"));
  const SlidingWindowOptions b =
      loadSlidingWindowOptions(sourcePath("config/estimators/full_batch.yaml"));
  EXPECT_FALSE(w.window.full_batch);
  EXPECT_TRUE(b.window.full_batch);
  EXPECT_EQ(b.window.max_landmarks, 0);
  EXPECT_EQ(b.solver.max_iterations, 10);
  EXPECT_DOUBLE_EQ(b.solver.function_tolerance, 1e-6);
  EXPECT_DOUBLE_EQ(b.solver.max_time_s, 0.0);  // no wall-clock budget: deterministic
  SlidingWindowOptions patched = w;
  patched.window.full_batch = b.window.full_batch;
  patched.window.max_landmarks = b.window.max_landmarks;
  patched.solver.max_iterations = b.solver.max_iterations;
  patched.solver.function_tolerance = b.solver.function_tolerance;
  EXPECT_EQ(patched.describe(), b.describe());
}

TEST(SlidingWindowOptions, ShippedFileLoadsAndIsStrict) {
  const auto o = shippedOptions();
  EXPECT_EQ(o.window.size, 10);
  EXPECT_FALSE(o.describe().empty());
  const std::string text = test::readFile(sourcePath("config/estimators/sliding_window.yaml"));
  // A misspelt key fails, naming the key (an omitted one takes its default:
  // test_option_key_policy.cpp).
  std::string bad = text;
  bad.replace(bad.find("max_iterations"), 14, "max_iteratoins");
  try {
    SlidingWindowOptions::fromConfig(
        ConfigNode::fromString(bad, "bad.yaml").child("sliding_window"));
    ADD_FAILURE() << "misspelt key accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("max_iteratoins"), std::string::npos) << e.what();
  }
}

// One truth for the options: SlidingWindowOptions{} is the shipped estimator, field by field (a
// field added to the struct but not here fails the size check below).
TEST(SlidingWindowOptions, DefaultsInCodeEqualTheShippedFile) {
  const SlidingWindowOptions f = shippedOptions();
  const SlidingWindowOptions d;
#define QV_EQ(field) EXPECT_EQ(d.field, f.field) << #field
#define QV_NEAR(field) EXPECT_DOUBLE_EQ(d.field, f.field) << #field
  QV_EQ(window.size);
  QV_NEAR(window.keyframe_min_parallax_px);
  QV_EQ(window.keyframe_min_tracks);
  QV_EQ(window.anchor_min_shared_tracks);
  QV_NEAR(window.keyframe_max_interval_s);
  QV_EQ(window.max_landmarks);
  QV_EQ(window.full_batch);
  QV_EQ(window.first_estimate_jacobians);
  QV_NEAR(imu.noise.gyro_noise_density);
  QV_NEAR(imu.noise.gyro_random_walk);
  QV_NEAR(imu.noise.accel_noise_density);
  QV_NEAR(imu.noise.accel_random_walk);
  QV_NEAR(imu.gravity_m_s2);
  QV_EQ(imu.integration);
  QV_EQ(imu_gate.enabled);
  QV_EQ(imu_gate.past_samples);
  QV_EQ(imu_gate.max_spike_samples);
  QV_NEAR(imu_gate.threshold_mad);
  QV_NEAR(imu_gate.min_gyro_jump_rad_s);
  QV_NEAR(imu_gate.min_accel_jump_m_s2);
  QV_NEAR(imu_gate.gyro_range_rad_s);
  QV_NEAR(imu_gate.accel_range_m_s2);
  QV_NEAR(imu_gate.saturation_margin);
  QV_EQ(health.min_tracks);
  QV_NEAR(health.max_imu_only_s);
  QV_NEAR(health.recent_fault_s);
  QV_NEAR(vision.pixel_sigma_px);
  QV_EQ(vision.loss);
  QV_NEAR(vision.loss_scale_sigma);
  QV_NEAR(vision.min_depth_m);
  QV_NEAR(vision.max_depth_m);
  QV_NEAR(vision.max_reprojection_error_px);
  QV_EQ(ultrasonic.enabled);
  QV_NEAR(ultrasonic.sigma_m);
  QV_EQ(ultrasonic.loss);
  QV_NEAR(ultrasonic.loss_scale);
  QV_NEAR(ultrasonic.min_range_m);
  QV_NEAR(ultrasonic.max_range_m);
  QV_NEAR(ultrasonic.max_tilt_rad);
  QV_NEAR(ultrasonic.gate_chi2);
  QV_NEAR(ultrasonic.max_propagation_s);
  EXPECT_LT((d.ultrasonic.T_B_U.matrix() - f.ultrasonic.T_B_U.matrix()).norm(), 1e-12);
  QV_EQ(standstill.zero_velocity);
  QV_NEAR(standstill.sigma_m_s);
  QV_NEAR(standstill.window_s);
  QV_NEAR(standstill.max_parallax_px);
  QV_NEAR(standstill.max_mean_rate_rad_s);
  QV_NEAR(standstill.max_gravity_error_m_s2);
  QV_EQ(standstill.min_features);
  QV_NEAR(standstill.max_range_m);
  QV_NEAR(standstill.keyframe_interval_s);
  QV_NEAR(standstill.pose_sigma_m);
  QV_NEAR(standstill.rotation_sigma_rad);
  QV_NEAR(initialisation.window_s);
  QV_NEAR(initialisation.max_mean_rate_rad_s);
  QV_NEAR(initialisation.max_gravity_error_m_s2);
  QV_NEAR(initialisation.max_parallax_px);
  QV_EQ(initialisation.min_features);
  QV_NEAR(initialisation.noise_inflation_ratio);
  QV_NEAR(initialisation.sigma_position_m);
  QV_NEAR(initialisation.sigma_yaw_rad);
  QV_NEAR(initialisation.sigma_roll_pitch_rad);
  QV_NEAR(initialisation.sigma_velocity_m_s);
  QV_NEAR(initialisation.sigma_gyro_bias_rad_s);
  QV_NEAR(initialisation.sigma_accel_bias_m_s2);
  QV_EQ(initialisation.moving_start);
  QV_NEAR(initialisation.moving_window_s);
  QV_EQ(initialisation.moving_min_frames);
  QV_EQ(initialisation.moving_min_features);
  QV_EQ(initialisation.moving_min_inliers);
  QV_NEAR(initialisation.moving_ransac_threshold_m);
  QV_NEAR(initialisation.moving_max_gravity_error_m_s2);
  QV_NEAR(initialisation.moving_sigma_velocity_m_s);
  QV_NEAR(initialisation.moving_sigma_roll_pitch_rad);
  QV_EQ(solver.linear_solver);
  QV_EQ(solver.max_iterations);
  QV_NEAR(solver.function_tolerance);
  QV_NEAR(solver.max_time_s);
  QV_EQ(solver.covariance);
#undef QV_EQ
#undef QV_NEAR
  // Every field is compared above: the sections' sizes are those of the fields listed (a new
  // field changes a size and fails here until it is added to the comparison).
  EXPECT_EQ(sizeof(SlidingWindowOptions::Window), 48u);
  EXPECT_EQ(sizeof(SlidingWindowOptions::Imu), 48u);
  EXPECT_EQ(sizeof(SlidingWindowOptions::Vision), 48u);
  EXPECT_EQ(sizeof(SlidingWindowOptions::Health), 24u);
  EXPECT_EQ(sizeof(ImuGateOptions), 64u);
  EXPECT_EQ(sizeof(SlidingWindowOptions::Standstill), 88u);
  EXPECT_EQ(sizeof(SlidingWindowOptions::Initialisation), 160u);
  EXPECT_EQ(sizeof(SlidingWindowOptions::Solver), 32u);
  EXPECT_EQ(d.describe(), f.describe());
}

}  // namespace
}  // namespace quadvio::backend
