#include <ceres/autodiff_cost_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "backend_test_util.hpp"
#include "quadvio/backend/factors/range_factor.hpp"
#include "quadvio/backend/pose_manifold.hpp"
#include "quadvio/backend/state_layout.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {
namespace {

using namespace quadvio::test;  // backend_test_util.hpp

// A sensor 10 cm below and 5 cm ahead of the IMU, beam tilted 5 degrees off the body's -z.
SE3 mounting() {
  const Quat q_B_U = Quat(Eigen::AngleAxisd(M_PI, Vec3::UnitX())) *
                     Quat(Eigen::AngleAxisd(5.0 * M_PI / 180.0, Vec3::UnitY()));
  return SE3(q_B_U, Vec3(0.05, 0.0, -0.10));
}

// A flying pose: height 0.5..2.5 m, roll and pitch up to ~17 degrees, any yaw.
SE3 flyingPose(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Mat3 R = rotationFromRollPitchYaw(0.3 * u(rng), 0.3 * u(rng), M_PI * u(rng));
  return SE3(R, Vec3(3.0 * u(rng), 3.0 * u(rng), 1.5 + u(rng)));
}

TEST(RangeFactor, PredictionHitsTheFloorAlongTheBeam) {
  std::mt19937_64 rng(21);
  const SE3 T_B_U = mounting();
  for (int trial = 0; trial < 100; ++trial) {
    const SE3 T_W_B = flyingPose(rng);
    double h = 0.0;
    ASSERT_TRUE(predictRange(T_W_B, T_B_U, &h));
    // Independent check: the point at range h along U's +z, mapped to W, lies on z = 0.
    const Vec3 hit_W = (T_W_B * T_B_U) * Vec3(0.0, 0.0, h);
    EXPECT_NEAR(hit_W.z(), 0.0, 1e-12);
    EXPECT_GT(h, 0.0);
    // Level vehicle: the range is the sensor height divided by cos(beam tilt).
  }
  const SE3 level(Quat::Identity(), Vec3(0.3, -0.2, 1.0));
  double h = 0.0;
  ASSERT_TRUE(predictRange(level, T_B_U, &h));
  EXPECT_NEAR(h, 0.9 / std::cos(5.0 * M_PI / 180.0), 1e-12);
}

TEST(RangeFactor, ResidualIsZeroAtTruthAndJacobianMatchesCentralDifferences) {
  std::mt19937_64 rng(22);
  const SE3 T_B_U = mounting();
  for (int trial = 0; trial < 20; ++trial) {
    const SE3 T_W_B = flyingPose(rng);
    double h = 0.0;
    Eigen::Matrix<double, 1, 6> J;
    ASSERT_TRUE(predictRange(T_W_B, T_B_U, &h, &J));
    RangeSample z;
    z.range_m = h;
    std::unique_ptr<RangeFactor> factor(RangeFactor::Create(z, 1.0 / 0.02, T_B_U));
    double pose[7];
    poseToBlock(T_W_B, pose);
    const double* params[1] = {pose};
    double r = 1.0;
    Eigen::Matrix<double, 1, 7> J_amb;
    double* jac[1] = {J_amb.data()};
    ASSERT_TRUE(factor->Evaluate(params, &r, jac));
    EXPECT_NEAR(r, 0.0, 1e-12);

    const auto num = quadvio::test::centralDifferences(
        [&](const Eigen::VectorXd& d) {
          double hd = 0.0;
          EXPECT_TRUE(predictRange(boxPlus(T_W_B, d), T_B_U, &hd));
          return Eigen::VectorXd::Constant(1, hd);
        },
        6);
    EXPECT_LT(relativeError(J, num), 1e-6) << J << "\n" << num;
    // Through the adapter and the manifold: sqrt-information times the same tangent Jacobian.
    Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
    PoseManifold().PlusJacobian(pose, P.data());
    EXPECT_LT(relativeError(J_amb * P, J / 0.02), 1e-12);
  }
}

TEST(RangeFactor, WhitenedResidualsHaveUnitVariance) {
  std::mt19937_64 rng(23);
  std::normal_distribution<double> n01(0.0, 1.0);
  const SE3 T_B_U = mounting();
  constexpr double kSigma = 0.02;
  constexpr int kRuns = 20000;
  double sum = 0.0, sum2 = 0.0;
  double pose[7];
  for (int run = 0; run < kRuns; ++run) {
    const SE3 T_W_B = flyingPose(rng);
    double h = 0.0;
    ASSERT_TRUE(predictRange(T_W_B, T_B_U, &h));
    RangeSample z;
    z.range_m = h + kSigma * n01(rng);
    std::unique_ptr<RangeFactor> factor(RangeFactor::Create(z, 1.0 / kSigma, T_B_U));
    poseToBlock(T_W_B, pose);
    const double* params[1] = {pose};
    double r = 0.0;
    ASSERT_TRUE(factor->Evaluate(params, &r, nullptr));
    sum += r;
    sum2 += r * r;
  }
  // Standard errors: mean 1 / sqrt(N) = 0.007, variance sqrt(2 / N) = 0.01.
  EXPECT_NEAR(sum / kRuns, 0.0, 0.03);
  EXPECT_NEAR(sum2 / kRuns, 1.0, 0.04);
}

TEST(RangeFactor, GatingFlagsOutliersAndSaysWhy) {
  const SE3 T_B_U = mounting();
  const SE3 T_W_B(Quat::Identity(), Vec3(0.0, 0.0, 1.2));
  RangeFactorOptions o;
  double h = 0.0;
  ASSERT_TRUE(predictRange(T_W_B, T_B_U, &h));
  RangeSample z;
  z.range_m = h + 1.5 * o.sigma_m;  // within the gate
  RangeGate g = gateRange(z, T_W_B, T_B_U, o);
  EXPECT_FALSE(g.outlier) << g.reason;
  EXPECT_NEAR(g.normalised_innovation_squared, 2.25, 1e-9);
  EXPECT_TRUE(g.reason.empty());

  z.range_m = h + 4.0 * o.sigma_m;  // 16 > 6.63
  g = gateRange(z, T_W_B, T_B_U, o);
  EXPECT_TRUE(g.outlier);
  EXPECT_NE(g.reason.find("normalised innovation"), std::string::npos) << g.reason;
  // The same reading is no outlier once the pose itself is uncertain by 10 cm in z.
  Mat6 P = Mat6::Zero();
  P(2, 2) = 0.1 * 0.1;
  EXPECT_FALSE(isRangeOutlier(z, T_W_B, T_B_U, o, &P));

  z.range_m = h;
  z.valid = false;
  EXPECT_TRUE(isRangeOutlier(z, T_W_B, T_B_U, o));
  z.valid = true;
  z.range_m = 0.0;
  EXPECT_NE(gateRange(z, T_W_B, T_B_U, o).reason.find("outside"), std::string::npos);
  z.range_m = 7.0;
  EXPECT_TRUE(isRangeOutlier(z, T_W_B, T_B_U, o));

  // Tilted 45 degrees: beyond max_tilt_rad (0.6 rad).
  const SE3 tilted(Quat(Eigen::AngleAxisd(M_PI / 4.0, Vec3::UnitX())), Vec3(0.0, 0.0, 1.2));
  z.range_m = 1.5;
  EXPECT_NE(gateRange(z, tilted, T_B_U, o).reason.find("tilt"), std::string::npos);
  // Upside down: no floor hit at all, and the factor refuses to evaluate.
  const SE3 flipped(Quat(Eigen::AngleAxisd(M_PI, Vec3::UnitX())), Vec3(0.0, 0.0, 1.2));
  EXPECT_TRUE(isRangeOutlier(z, flipped, T_B_U, o));
  std::unique_ptr<RangeFactor> factor(RangeFactor::Create(z, 50.0, T_B_U));
  double pose[7];
  poseToBlock(flipped, pose);
  const double* params[1] = {pose};
  double r = 0.0;
  EXPECT_FALSE(factor->Evaluate(params, &r, nullptr));
}

TEST(RangeFactor, BadInputThrows) {
  RangeFactorOptions bad;
  bad.sigma_m = 0.0;
  RangeSample ok;
  ok.range_m = 1.0;
  EXPECT_THROW(gateRange(ok, SE3(Quat::Identity(), Vec3(0, 0, 1.1)), mounting(), bad), Error);

  RangeSample z;
  z.range_m = 1.0;
  EXPECT_THROW(RangeFactor::Create(z, 0.0, mounting()), Error);
  z.valid = false;
  EXPECT_THROW(RangeFactor::Create(z, 50.0, mounting()), Error);
}

// Holds the attitude of a pose block (the test's stand-in for the window's other factors): on its
// own a range is one equation in six unknowns and the solver may trade height for tilt.
struct AttitudePrior {
  explicit AttitudePrior(const Quat& q0) : q0_(q0) {}
  template <typename T>
  bool operator()(const T* pose, T* r) const {
    for (int k = 0; k < 4; ++k) r[k] = T(1e4) * (pose[3 + k] - T(q0_.coeffs()[k]));
    return true;
  }
  Quat q0_;
};

// A range reading pulls a wrong height back and leaves the horizontal position alone (dh/dp_x =
// dh/dp_y = 0): the factor observes height only.
TEST(RangeFactor, SolveFixesHeightOnly) {
  const SE3 T_B_U = mounting();
  const SE3 truth(Quat(Eigen::AngleAxisd(0.1, Vec3::UnitY())), Vec3(0.4, -0.3, 1.3));
  double h = 0.0;
  ASSERT_TRUE(predictRange(truth, T_B_U, &h));
  const Vec3 start = truth.translation() + Vec3(0.2, -0.1, 0.25);
  double pose[7];
  poseToBlock(SE3(truth.quaternion(), start), pose);
  ceres::Problem problem;
  RangeSample z;
  z.range_m = h;
  problem.AddResidualBlock(RangeFactor::Create(z, 50.0, T_B_U),
                           makeRobustLoss(RobustLoss::kHuber, 1.0), pose);
  problem.AddResidualBlock(
      new ceres::AutoDiffCostFunction<AttitudePrior, 4, 7>(new AttitudePrior(truth.quaternion())),
      nullptr, pose);
  problem.SetManifold(pose, new PoseManifold);
  ceres::Solver::Options options;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  double h_after = 0.0;
  ASSERT_TRUE(predictRange(poseFromBlock(pose), T_B_U, &h_after));
  EXPECT_NEAR(h_after, h, 1e-6) << summary.FullReport();
  EXPECT_NEAR(pose[2], truth.translation().z(), 1e-5);
  EXPECT_NEAR(pose[0], start.x(), 1e-12);
  EXPECT_NEAR(pose[1], start.y(), 1e-12);
}

}  // namespace
}  // namespace quadvio::backend
