// Visual-inertial alignment for the moving start (visual_inertial_alignment.hpp) on simulated
// streams: sim::ReplaySimulator along a trajectory moving from t = 0, sim::FeatureCamera in the
// indoor room through the book rig. docs/backend.md, "Initialisation".
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "quadvio/backend/visual_inertial_alignment.hpp"
#include "sliding_window_fixtures.hpp"

namespace quadvio::backend {
namespace {

using namespace test_fixtures;

// Collects the simulated frames (with their truth) and IMU samples.
class Collector final : public sim::SensorSink {
 public:
  explicit Collector(sim::FeatureCamera* cam) : cam_(cam) {}
  void onImu(const ImuSample& s) override { imu.push_back(s); }
  void onCameraTrigger(const sim::TrueState& truth) override {
    frames.push_back(cam_->observe(truth));
    truths.push_back(truth);
  }
  std::vector<ImuSample> imu;
  std::vector<FrameTracks> frames;
  std::vector<sim::TrueState> truths;

 private:
  sim::FeatureCamera* cam_;
};

struct Streams {
  std::vector<ImuSample> imu;
  std::vector<FrameTracks> frames;  // the span
  std::vector<sim::TrueState> truths;
  Vec3 bias_gyro = Vec3::Zero();
};

// The frames of [t_from_s, t_from_s + span_s] and all IMU samples, from a run of total_s.
Streams simulate(const sim::SensorSuiteParams& sensors, double pixel_noise_px, std::uint64_t seed,
                 double t_from_s = 0.0, double span_s = 1.0, int max_features = 150) {
  const double total_s = t_from_s + span_s + 0.1;
  const SimSetup setup = makeSimSetup();
  const sim::TrajectorySpline spline(makeMovingTrajectory(total_s), 0.05);
  sim::ReplaySimulator replay(spline, sensors, seed);
  sim::FeatureCamera camera = setup.featureCamera(pixel_noise_px, max_features, seed + 100);
  Collector c(&camera);
  while (!replay.done()) replay.step(&c);
  Streams s;
  s.imu = c.imu;
  for (size_t k = 0; k < c.frames.size(); ++k) {
    const double t = toSeconds(c.frames[k].t_ns);
    if (t >= t_from_s - 1e-9 && t <= t_from_s + span_s + 1e-9) {
      s.frames.push_back(c.frames[k]);
      s.truths.push_back(c.truths[k]);
    }
  }
  s.bias_gyro = sensors.imu.initial_bias_gyro_rad_s;
  return s;
}

struct Errors {
  double gravity_deg = 0.0;       // up direction in B0
  double max_velocity_m_s = 0.0;  // in each frame's body axes (yaw-free)
  double max_position_m = 0.0;    // relative to the first frame, in B0
  double gyro_bias_rad_s = 0.0;
};

Errors errorsOf(const VisualInertialAlignmentResult& r, const Streams& s) {
  Errors e;
  const SE3& T_true0 = s.truths.front().T_W_B;
  const Vec3 up_est = r.frames.front().T_W_B.quaternion().conjugate() * Vec3::UnitZ();
  const Vec3 up_true = T_true0.quaternion().conjugate() * Vec3::UnitZ();
  e.gravity_deg = std::acos(std::clamp(up_est.dot(up_true), -1.0, 1.0)) * kRadToDeg;
  for (size_t k = 0; k < r.frames.size(); ++k) {
    const AlignedFrame& f = r.frames[k];
    const sim::TrueState& t = s.truths[k];
    const Vec3 v_est_B = f.T_W_B.quaternion().conjugate() * f.v_W;
    const Vec3 v_true_B = t.T_W_B.quaternion().conjugate() * t.v_W_m_s;
    e.max_velocity_m_s = std::max(e.max_velocity_m_s, (v_est_B - v_true_B).norm());
    const Vec3 p_est = (r.frames.front().T_W_B.inverse() * f.T_W_B).translation();
    const Vec3 p_true = (T_true0.inverse() * t.T_W_B).translation();
    e.max_position_m = std::max(e.max_position_m, (p_est - p_true).norm());
  }
  e.gyro_bias_rad_s = (r.bias.gyro_rad_s - s.bias_gyro).norm();
  return e;
}

void print(const char* what, const VisualInertialAlignmentResult& r, const Errors& e) {
  int min_inl = 1 << 30;
  for (size_t k = 1; k < r.frames.size(); ++k) min_inl = std::min(min_inl, r.frames[k].inliers);
  std::printf(
      "[alignment] %s: %zu frames, min inliers %d, reprojection RMS %.3f px, |g| before refinement "
      "%.4f m/s^2, residual RMS %.3f, rotation residual RMS %.2e rad; errors: gravity %.5f deg, "
      "velocity max %.5f m/s, "
      "position max %.5f m, gyro bias %.2e rad/s\n",
      what, r.frames.size(), min_inl, r.reprojection_rms_px, r.gravity_norm_before_refinement_m_s2,
      r.residual_rms, r.rotation_residual_rms_rad, e.gravity_deg, e.max_velocity_m_s,
      e.max_position_m, e.gyro_bias_rad_s);
}

sim::SensorSuiteParams noiseFreeSensors() {
  sim::SensorSuiteParams p = makeSimSetup().sensors;
  p.imu.noise = ImuNoiseParams{};
  p.imu.initial_bias_gyro_rad_s = Vec3(0.004, -0.006, 0.003);  // injected, to be recovered
  p.imu.initial_bias_accel_m_s2 = Vec3::Zero();                // the alignment assumes 0
  return p;
}

TEST(VisualInertialAlignment, NoiseFreeMotionGivesGravityVelocityAndGyroBias) {
  const Streams s = simulate(noiseFreeSensors(), 0.0, 3);
  SlidingWindowOptions w = shippedOptions();
  // The simulator's IMU gives point samples (sim/sensors.hpp): the shipped midpoint integration
  // is second order on them (measured gyro bias error 7.9e-6 rad/s at 200 Hz, 2.4e-7 at 1 kHz).
  const VisualInertialAlignmentOptions o = movingStartAlignmentOptions(w);
  const auto r = alignVisualInertial(s.frames, makeSimSetup().rig, s.imu, o);
  ASSERT_TRUE(r.ok) << r.failure;
  const Errors e = errorsOf(r, s);
  print("noise-free, midpoint", r, e);
  EXPECT_EQ(r.frames.size(), s.frames.size());
  EXPECT_LT(e.gravity_deg, 0.001);
  EXPECT_LT(e.max_velocity_m_s, 1e-4);
  EXPECT_LT(e.gyro_bias_rad_s, 2e-5);
  EXPECT_LT(e.max_position_m, 1e-6);
  EXPECT_NEAR(r.gravity_norm_before_refinement_m_s2, w.imu.gravity_m_s2, 1e-3);
  // W: yaw 0 and origin at the first frame.
  EXPECT_LT(std::abs(rollPitchYawFromRotation(r.frames.front().T_W_B.rotationMatrix()).z()), 1e-9);
  EXPECT_LT(r.frames.front().T_W_B.translation().norm(), 1e-12);
  // Euler integration (first order on point samples): reported, looser.
  VisualInertialAlignmentOptions euler = o;
  euler.integration = ImuIntegrationMethod::kEuler;
  const auto re = alignVisualInertial(s.frames, makeSimSetup().rig, s.imu, euler);
  ASSERT_TRUE(re.ok) << re.failure;
  const Errors ee = errorsOf(re, s);
  print("noise-free, euler", re, ee);
  EXPECT_GT(ee.gyro_bias_rad_s, e.gyro_bias_rad_s);
}

// Worst errors over 5 seeds x 2 start times (0 and 0.5 s into the motion).
Errors worstOfTen(const VisualInertialAlignmentOptions& o, double span_s, int max_features,
                  bool verbose) {
  const SimSetup setup = makeSimSetup();
  Errors worst;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    for (double t_from : {0.0, 0.5}) {
      const Streams s = simulate(setup.sensors, setup.sensors.camera.pixel_noise_px, seed, t_from,
                                 span_s, max_features);
      const auto r = alignVisualInertial(s.frames, setup.rig, s.imu, o);
      EXPECT_TRUE(r.ok) << "seed " << seed << ": " << r.failure;
      if (!r.ok) continue;
      const Errors e = errorsOf(r, s);
      if (verbose) {
        const std::string what =
            "seed " + std::to_string(seed) + " from " + std::to_string(t_from).substr(0, 3) + " s";
        print(what.c_str(), r, e);
      }
      worst.gravity_deg = std::max(worst.gravity_deg, e.gravity_deg);
      worst.max_velocity_m_s = std::max(worst.max_velocity_m_s, e.max_velocity_m_s);
      worst.max_position_m = std::max(worst.max_position_m, e.max_position_m);
      worst.gyro_bias_rad_s = std::max(worst.gyro_bias_rad_s, e.gyro_bias_rad_s);
    }
  }
  std::printf(
      "[alignment] shipped noise, span %.1f s, %d features: worst of 10: gravity %.3f deg, "
      "velocity %.4f m/s, position %.4f m, gyro bias %.2e rad/s\n",
      span_s, max_features, worst.gravity_deg, worst.max_velocity_m_s, worst.max_position_m,
      worst.gyro_bias_rad_s);
  return worst;
}

TEST(VisualInertialAlignment, ShippedSensorNoise) {
  // The book's IMU (white noise, random walk, biases (0.002, -0.003, 0.001) rad/s and
  // (0.03, -0.02, 0.05) m/s^2, the latter unknown to the alignment: ~0.2 deg of tilt) and 0.5 px
  // pixel noise, 150 features per frame at ~5 m (the room's far wall).
  const SlidingWindowOptions w = shippedOptions();
  const VisualInertialAlignmentOptions o = movingStartAlignmentOptions(w);
  const Errors worst = worstOfTen(o, w.initialisation.moving_window_s, 150, true);
  // Measured (1.5 s span): 0.33 deg, 4.9 cm/s, 1.6e-3 rad/s.
  EXPECT_LT(worst.gravity_deg, 0.5);
  EXPECT_LT(worst.max_velocity_m_s, 0.07);
  EXPECT_LT(worst.gyro_bias_rad_s, 2.5e-3);
  // How the span and the number of features matter (reported; 1.0 s: 0.65 deg, 6.8 cm/s).
  for (double span : {1.0, 2.0}) worstOfTen(o, span, 150, false);
  worstOfTen(o, w.initialisation.moving_window_s, 300, false);
}

TEST(VisualInertialAlignment, IsDeterministic) {
  const SimSetup setup = makeSimSetup();
  const Streams s = simulate(setup.sensors, 0.5, 4);
  const VisualInertialAlignmentOptions o = movingStartAlignmentOptions(shippedOptions());
  const auto a = alignVisualInertial(s.frames, setup.rig, s.imu, o);
  const auto b = alignVisualInertial(s.frames, setup.rig, s.imu, o);
  ASSERT_TRUE(a.ok) << a.failure;
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (size_t k = 0; k < a.frames.size(); ++k) {
    EXPECT_EQ(a.frames[k].inliers, b.frames[k].inliers);
    EXPECT_EQ(a.frames[k].v_W, b.frames[k].v_W);
    EXPECT_EQ(a.frames[k].T_W_B.translation(), b.frames[k].T_W_B.translation());
  }
}

void expectFailureNames(const VisualInertialAlignmentResult& r, const std::string& key) {
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.failure.find(key), std::string::npos) << r.failure;
  EXPECT_EQ(r.failure.rfind("initialisation: moving start: ", 0), 0u) << r.failure;
  EXPECT_TRUE(r.frames.empty());
  EXPECT_TRUE(r.bias.gyro_rad_s.allFinite());
}

TEST(VisualInertialAlignment, FailuresNameTheCheckAndTheKey) {
  const SimSetup setup = makeSimSetup();
  const Streams s = simulate(setup.sensors, 0.5, 6);
  const VisualInertialAlignmentOptions o = movingStartAlignmentOptions(shippedOptions());
  ASSERT_TRUE(alignVisualInertial(s.frames, setup.rig, s.imu, o).ok);
  {
    // Too few frames.
    const std::vector<FrameTracks> two(s.frames.begin(), s.frames.begin() + 2);
    const auto r = alignVisualInertial(two, setup.rig, s.imu, o);
    expectFailureNames(r, "2 frames in the span, need initialisation.moving_min_frames 6");
  }
  {
    // Too few stereo features: only 10 right pixels left in one frame.
    std::vector<FrameTracks> f = s.frames;
    for (size_t k = 10; k < f[3].features.size(); ++k) f[3].features[k].right_px.reset();
    expectFailureNames(alignVisualInertial(f, setup.rig, s.imu, o),
                       "stereo features, need initialisation.moving_min_features 20");
  }
  {
    // The IMU ends half way through the span.
    std::vector<ImuSample> imu;
    const Timestamp mid = (s.frames.front().t_ns + s.frames.back().t_ns) / 2;
    for (const auto& x : s.imu) {
      if (x.t_ns <= mid) imu.push_back(x);
    }
    expectFailureNames(alignVisualInertial(s.frames, setup.rig, imu, o),
                       "initialisation.moving_window_s");
    expectFailureNames(alignVisualInertial(s.frames, setup.rig, {}, o), "no IMU samples");
    // A gap of 0.2 s inside the span.
    imu.clear();
    for (const auto& x : s.imu) {
      if (x.t_ns < mid || x.t_ns > mid + fromSeconds(0.2)) imu.push_back(x);
    }
    expectFailureNames(alignVisualInertial(s.frames, setup.rig, imu, o),
                       "the IMU does not cover the span");
  }
  {
    // Fewer inliers than required (more than the features shared).
    VisualInertialAlignmentOptions strict = o;
    strict.min_inliers = 100000;
    expectFailureNames(alignVisualInertial(s.frames, setup.rig, s.imu, strict),
                       "need initialisation.moving_min_inliers 100000");
  }
  {
    // An accelerometer scaled by 1.1: |g| off by ~1 m/s^2.
    std::vector<ImuSample> imu = s.imu;
    for (auto& x : imu) x.accel_m_s2 *= 1.1;
    expectFailureNames(alignVisualInertial(s.frames, setup.rig, imu, o),
                       "above initialisation.moving_max_gravity_error_m_s2 0.3");
  }
  {
    // Non-finite pixels are skipped, not propagated.
    std::vector<FrameTracks> f = s.frames;
    f[2].features[0].left_px = Eigen::Vector2d(std::nan(""), 1.0);
    f[4].features[1].right_px = Eigen::Vector2d(1.0, std::nan(""));
    const auto r = alignVisualInertial(f, setup.rig, s.imu, o);
    ASSERT_TRUE(r.ok) << r.failure;
    for (const auto& af : r.frames) EXPECT_TRUE(af.v_W.allFinite());
  }
}

}  // namespace
}  // namespace quadvio::backend
