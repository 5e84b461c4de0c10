// The sliding window's parts on their own (backend/window/): the IMU buffer and propagator, the
// vibration estimate, the rest tests, the standstill detector and the static start, each against
// hand-made data with a known answer.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "backend_test_util.hpp"
#include "quadvio/backend/sliding_window.hpp"
#include "quadvio/backend/window/imu_buffer.hpp"
#include "quadvio/backend/window/initialiser.hpp"
#include "quadvio/backend/window/rest_tests.hpp"
#include "quadvio/backend/window/standstill_detector.hpp"
#include "quadvio/calib/rig_io.hpp"

namespace quadvio::backend::window {
namespace {

constexpr Duration kPeriod = 5'000'000;  // 200 Hz

// A vehicle at rest, tilted by roll/pitch: gravity up in B plus white noise of the given discrete
// standard deviations, and a constant gyro bias.
std::vector<ImuSample> restImu(Timestamp t0, Timestamp t1, const Mat3& R_W_B, const Vec3& b_g,
                               double gyro_std, double accel_std, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::vector<ImuSample> out;
  for (Timestamp t = t0; t <= t1; t += kPeriod) {
    ImuSample s;
    s.t_ns = t;
    s.gyro_rad_s = b_g + gyro_std * Vec3(n01(rng), n01(rng), n01(rng));
    s.accel_m_s2 = R_W_B.transpose() * Vec3(0, 0, kGravity_m_s2) +
                   accel_std * Vec3(n01(rng), n01(rng), n01(rng));
    out.push_back(s);
  }
  return out;
}

// 30 features at fixed pixels, shifted by shift_px.
FrameTracks frame(Timestamp t_ns, double shift_px = 0.0, int n = 30) {
  FrameTracks f;
  f.t_ns = t_ns;
  for (int i = 0; i < n; ++i) {
    FeatureTrack ft;
    ft.id = static_cast<std::uint64_t>(i + 1);
    ft.left_px = Eigen::Vector2d(20.0 + 10.0 * i + shift_px, 40.0 + 5.0 * i);
    f.features.push_back(ft);
  }
  return f;
}

ImuNoiseParams noise() {
  return quadvio::test::eurocNoise();
}

PreintegrationOptions preOptions() {
  PreintegrationOptions p;
  p.gravity_W = gravityW(kGravity_m_s2);
  return p;
}

TEST(ImuBuffer, KeepsFiniteSamplesInTimeOrderAndPreintegratesLikeTheFreeFunction) {
  ImuBuffer b(noise(), preOptions());
  const auto imu = restImu(0, fromSeconds(1.0), Mat3::Identity(), Vec3(0.01, 0, 0), 1e-3, 1e-2, 1);
  for (const auto& s : imu) EXPECT_TRUE(b.add(s));
  EXPECT_FALSE(b.add(imu[10])) << "out of order";
  ImuSample bad = imu.back();
  bad.t_ns += kPeriod;
  bad.gyro_rad_s.x() = std::nan("");
  EXPECT_FALSE(b.add(bad)) << "not finite";
  EXPECT_EQ(b.samples().size(), imu.size());
  EXPECT_EQ(b.newestNs(), imu.back().t_ns);
  const ImuBias bias{Vec3(0.01, 0, 0), Vec3::Zero()};
  const auto mine = b.preintegrate(fromSeconds(0.2), fromSeconds(0.7), bias);
  const auto ref = ImuPreintegration::between(imu, fromSeconds(0.2), fromSeconds(0.7), noise(),
                                              bias, preOptions());
  EXPECT_LT((mine.deltaP() - ref.deltaP()).norm(), 1e-15);
  EXPECT_LT((mine.covariance() - ref.covariance()).norm(), 1e-15);
  // The rate at a time: the newest sample at or before it, minus the bias.
  EXPECT_LT((b.rateAt(imu[7].t_ns + 1, bias) - (imu[7].gyro_rad_s - bias.gyro_rad_s)).norm(),
            1e-15);
  EXPECT_EQ(b.rateAt(-1, bias), Vec3::Zero());
  // Dropping keeps the last sample before the cut (a span starting there interpolates from it).
  b.dropBefore(imu[20].t_ns + 1);
  EXPECT_EQ(b.samples().front().t_ns, imu[20].t_ns);
}

TEST(ImuBuffer, VibrationRaisesTheDensitiesInUseOnlyAndNeverTheConfiguredOnes) {
  const ImuNoiseParams configured = noise();
  ImuBuffer b(configured, preOptions());
  // Rotor-like vibration: a discrete std of 0.05 rad/s and 0.5 m/s^2 at 200 Hz is a white-noise
  // density of std * sqrt(period) = 3.5e-3 rad/s/sqrt(Hz) and 3.5e-2 m/s^2/sqrt(Hz).
  for (const auto& s : restImu(0, fromSeconds(2.0), Mat3::Identity(), Vec3::Zero(), 0.05, 0.5, 2)) {
    b.add(s);
  }
  const double expected_g = 0.05 * std::sqrt(toSeconds(kPeriod));
  const double expected_a = 0.5 * std::sqrt(toSeconds(kPeriod));
  const auto d = vibrationDensities(b.samples(), 0, fromSeconds(2.0));
  ASSERT_TRUE(d.has_value());
  // The largest of three axes' estimates from 400 differences: a few percent above the truth.
  EXPECT_NEAR(d->gyro / expected_g, 1.0, 0.12);
  EXPECT_NEAR(d->accel / expected_a, 1.0, 0.12);
  b.raiseNoiseToVibration(0, fromSeconds(2.0), 1.5);
  EXPECT_DOUBLE_EQ(b.noise().gyro_noise_density, d->gyro);
  EXPECT_DOUBLE_EQ(b.noise().accel_noise_density, d->accel);
  EXPECT_DOUBLE_EQ(b.noise().gyro_random_walk, configured.gyro_random_walk);
  // A quiet span later never lowers them; fewer than 10 samples say nothing.
  ImuBuffer quiet(configured, preOptions());
  for (const auto& s :
       restImu(0, fromSeconds(1.0), Mat3::Identity(), Vec3::Zero(), 1e-6, 1e-6, 3)) {
    quiet.add(s);
  }
  quiet.raiseNoiseToVibration(0, fromSeconds(1.0), 1.5);
  EXPECT_DOUBLE_EQ(quiet.noise().gyro_noise_density, configured.gyro_noise_density);
  EXPECT_FALSE(vibrationDensities(quiet.samples(), 0, 8 * kPeriod).has_value());
  // Ratio 0: off.
  ImuBuffer off(configured, preOptions());
  for (const auto& s : b.samples()) off.add(s);
  off.raiseNoiseToVibration(0, fromSeconds(2.0), 0.0);
  EXPECT_DOUBLE_EQ(off.noise().gyro_noise_density, configured.gyro_noise_density);
}

TEST(RestTests, ImuMeansAgainstTheBiasAndGravityWithReasonsNamingTheKeys) {
  const RestThresholds th{"standstill", 0.02, 0.3, 1.5, 10};
  const Vec3 b_g(0.05, 0, 0);
  const auto imu = restImu(0, fromSeconds(0.5), Mat3::Identity(), b_g, 0.05, 0.5, 4);
  EXPECT_TRUE(checkImuRest(imu, 0, fromSeconds(0.5), ImuBias{b_g, Vec3::Zero()}, kGravity_m_s2, th)
                  .at_rest);
  // The same data without the bias: a mean rate of 0.05 rad/s, "rotating".
  const RestCheck rot = checkImuRest(imu, 0, fromSeconds(0.5), ImuBias{}, kGravity_m_s2, th);
  EXPECT_FALSE(rot.at_rest);
  EXPECT_NE(rot.reason.find("standstill.max_mean_rate_rad_s"), std::string::npos) << rot.reason;
  // Accelerating: 1 m/s^2 along z on top of gravity.
  auto acc = imu;
  for (auto& s : acc) s.accel_m_s2.z() += 1.0;
  const RestCheck a =
      checkImuRest(acc, 0, fromSeconds(0.5), ImuBias{b_g, Vec3::Zero()}, kGravity_m_s2, th);
  EXPECT_FALSE(a.at_rest);
  EXPECT_NE(a.reason.find("standstill.max_gravity_error_m_s2"), std::string::npos) << a.reason;
  EXPECT_NE(checkImuRest(imu, 0, kPeriod, ImuBias{}, kGravity_m_s2, th).reason.find("need 3"),
            std::string::npos);
}

TEST(RestTests, MedianParallaxOfSharedFeaturesAndTheReferenceFrame) {
  const RestThresholds th{"initialisation", 0.1, 0.5, 1.5, 10};
  EXPECT_TRUE(checkVisualRest(frame(0), frame(fromSeconds(0.3), 1.0), th).at_rest);
  const RestCheck moved = checkVisualRest(frame(0), frame(fromSeconds(0.3), 2.0), th);
  EXPECT_FALSE(moved.at_rest);
  EXPECT_NE(moved.reason.find("initialisation.max_parallax_px"), std::string::npos);
  const RestCheck few = checkVisualRest(frame(0, 0.0, 5), frame(fromSeconds(0.3)), th);
  EXPECT_FALSE(few.at_rest);
  EXPECT_NE(few.reason.find("initialisation.min_features"), std::string::npos);
  // The reference: the oldest frame within window_s, if at least half of it back.
  std::deque<FrameTracks> recent;
  for (int k = 0; k < 10; ++k) recent.push_back(frame(k * fromSeconds(0.05)));
  const FrameTracks* ref = restReference(recent, fromSeconds(0.5), 0.3);
  ASSERT_NE(ref, nullptr);
  EXPECT_EQ(ref->t_ns, fromSeconds(0.2));
  EXPECT_EQ(restReference(recent, fromSeconds(0.5), 2.0), nullptr) << "covers less than half";
}

TEST(StandstillDetector, AtRestUnlessTheImagesMoveTheImuSaysMotionOrTheRangeSaysAirborne) {
  SlidingWindowOptions::Standstill o;
  StandstillDetector d(o, kGravity_m_s2);
  const auto imu = restImu(0, fromSeconds(1.0), Mat3::Identity(), Vec3::Zero(), 0.01, 0.1, 5);
  std::deque<FrameTracks> recent;
  for (int k = 0; k < 20; ++k) recent.push_back(frame(k * fromSeconds(0.05)));
  const FrameTracks f = frame(fromSeconds(1.0), 0.2);
  const auto t0 = d.restSpanStart(f, recent, imu, ImuBias{});
  ASSERT_TRUE(t0.has_value());
  EXPECT_EQ(*t0, fromSeconds(0.7));
  EXPECT_FALSE(d.restSpanStart(frame(fromSeconds(1.0), 5.0), recent, imu, ImuBias{}).has_value());
  EXPECT_FALSE(d.restSpanStart(f, recent, imu, ImuBias{Vec3(0.05, 0, 0), Vec3::Zero()}));
  // A range on the floor (0.1 m) and an invalid one change nothing; 1.2 m within the span does.
  d.addRange({fromSeconds(0.8), 0.1, true});
  d.addRange({fromSeconds(0.85), 3.0, false});
  EXPECT_TRUE(d.restSpanStart(f, recent, imu, ImuBias{}).has_value());
  d.addRange({fromSeconds(0.9), 1.2, true});
  EXPECT_FALSE(d.restSpanStart(f, recent, imu, ImuBias{}).has_value());
}

TEST(Initialiser, StaticStartTakesGravityTheGyroBiasTheGaugeAndTheRangeHeight) {
  const SlidingWindowOptions o;
  const calib::StereoRig rig =
      calib::loadStereoRig(std::string(QUADVIO_SOURCE_DIR) + "/config/rigs/book_uEye_stereo.yaml");
  Initialiser init(o, rig);
  const Mat3 R_W_B = rotationFromRollPitchYaw(0.04, -0.03, 0.0);
  const Vec3 b_g(0.003, -0.002, 0.001);
  ImuBuffer imu(o.imu.noise, preOptions());
  for (const auto& s : restImu(0, fromSeconds(1.0), R_W_B, b_g, 1e-3, 1e-2, 6)) imu.add(s);
  std::deque<FrameTracks> recent;
  for (int k = 0; k < 20; ++k) recent.push_back(frame(k * fromSeconds(0.05)));
  // Too early: the IMU covers 0.1 s of the 0.3 s window.
  EXPECT_FALSE(init.tryStart(frame(fromSeconds(0.1)), {}, imu, {}).has_value());
  EXPECT_NE(init.failure().find("initialisation.window_s"), std::string::npos) << init.failure();
  // The gauge: x, y, z and yaw of the take-off pose; the height from the ranges' median when the
  // ultrasonic sees the floor (0.55 m along a beam 5 cm under the IMU: 0.60 m).
  init.setGauge(SE3(Quat(rotationFromRollPitchYaw(0, 0, 0.7)), Vec3(1.0, 2.0, 0.3)));
  std::deque<RangeSample> ranges;
  for (int k = 0; k < 7; ++k) ranges.push_back({fromSeconds(0.75 + 0.04 * k), 0.55, true});
  const auto s = init.tryStart(frame(fromSeconds(1.0)), recent, imu, ranges);
  ASSERT_TRUE(s.has_value()) << init.failure();
  EXPECT_TRUE(init.failure().empty());
  EXPECT_FALSE(s->moving);
  const Vec3 rpy = rollPitchYawFromRotation(s->x.T_W_B.rotationMatrix());
  EXPECT_NEAR(rpy.x(), 0.04, 2e-4);
  EXPECT_NEAR(rpy.y(), -0.03, 2e-4);
  EXPECT_NEAR(rpy.z(), 0.7, 1e-12);
  EXPECT_NEAR(s->x.T_W_B.translation().x(), 1.0, 1e-12);
  EXPECT_NEAR(s->x.T_W_B.translation().y(), 2.0, 1e-12);
  EXPECT_NEAR(s->x.T_W_B.translation().z(), 0.60, 2e-3);  // tilt moves the beam's foot slightly
  EXPECT_LT((s->bias.gyro_rad_s - b_g).norm(), 3e-4);
  ASSERT_TRUE(s->gravity.has_value());
  EXPECT_GT(s->height_sigma_m, 0.0);
  // No roll/pitch prior at a static start (the gravity factor holds them); height sigma from the
  // ranges.
  const Eigen::VectorXd sigma = init.startSigmas(*s);
  EXPECT_TRUE(std::isinf(sigma(3)) && std::isinf(sigma(4)));
  EXPECT_DOUBLE_EQ(sigma(2), std::max(o.initialisation.sigma_position_m, s->height_sigma_m));
  // Moving images: the static start fails on parallax, and the moving start reports too.
  std::deque<FrameTracks> moving;
  for (int k = 0; k < 20; ++k) moving.push_back(frame(k * fromSeconds(0.05), 2.0 * k));
  EXPECT_FALSE(init.tryStart(frame(fromSeconds(1.0), 40.0), moving, imu, {}).has_value());
  EXPECT_NE(init.failure().find("max_parallax_px"), std::string::npos) << init.failure();
  EXPECT_NE(init.failure().find("moving start"), std::string::npos) << init.failure();
}

// The static start measures the gyro bias as the mean rate over initialisation.window_s; the
// start prior's gyro-bias sigma is that mean's standard error (not the configured
// sigma_gyro_bias_rad_s): over 200 independent starts the bias errors divided by it have unit
// spread, and the sigma is the per-sample noise over the square root of the samples averaged.
TEST(Initialiser, StaticStartGyroBiasSigmaIsTheStandardErrorOfTheMeanRate) {
  const SlidingWindowOptions o;
  const calib::StereoRig rig =
      calib::loadStereoRig(std::string(QUADVIO_SOURCE_DIR) + "/config/rigs/book_uEye_stereo.yaml");
  const Vec3 b_g(0.003, -0.002, 0.001);
  constexpr double kGyroStd = 2.4e-3;  // the book IMU's density at 200 Hz
  std::deque<FrameTracks> recent;
  for (int k = 0; k < 20; ++k) recent.push_back(frame(k * fromSeconds(0.05)));
  const Timestamp t = fromSeconds(1.0);
  // Samples averaged: those stamped in [t - window_s, t].
  const double n = std::floor(o.initialisation.window_s / 5e-3 + 1e-9) + 1.0;
  double sum_z2 = 0.0, sum_ratio = 0.0;
  int count = 0;
  for (std::uint64_t seed = 1; seed <= 200; ++seed) {
    Initialiser init(o, rig);
    ImuBuffer imu(o.imu.noise, preOptions());
    for (const auto& s : restImu(0, t, Mat3::Identity(), b_g, kGyroStd, 1e-2, seed)) imu.add(s);
    const auto s = init.tryStart(frame(t), recent, imu, {});
    ASSERT_TRUE(s.has_value()) << init.failure();
    ASSERT_TRUE(s->gyro_bias_sigma_rad_s.has_value());
    const Eigen::VectorXd sigma = init.startSigmas(*s);
    for (int i = 0; i < 3; ++i) {
      EXPECT_DOUBLE_EQ(sigma(9 + i), (*s->gyro_bias_sigma_rad_s)(i));
      // One draw's sample std of 61 samples: 9 % spread; over all draws the mean ratio.
      EXPECT_NEAR(sigma(9 + i), kGyroStd / std::sqrt(n), 0.5 * kGyroStd / std::sqrt(n));
      sum_ratio += sigma(9 + i) / (kGyroStd / std::sqrt(n));
      const double z = (s->bias.gyro_rad_s(i) - b_g(i)) / sigma(9 + i);
      sum_z2 += z * z;
      ++count;
    }
    // The accelerometer bias is not measured at rest: the configured sigma stays.
    EXPECT_DOUBLE_EQ(sigma(12), o.initialisation.sigma_accel_bias_m_s2);
  }
  // 600 squared z-scores: their mean is 1 within +-0.12 (2 sigma of chi2(600) / 600 is 0.115).
  const double mean_z2 = sum_z2 / count;
  EXPECT_GT(mean_z2, 0.85);
  EXPECT_LT(mean_z2, 1.2);
  EXPECT_NEAR(sum_ratio / count, 1.0, 0.03);
  std::printf(
      "[initialiser] 200 static starts: mean squared z-score of the gyro bias %.3f, "
      "sigma / expected %.3f\n",
      mean_z2, sum_ratio / count);
}

}  // namespace
}  // namespace quadvio::backend::window
