#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "backend_test_util.hpp"
#include "quadvio/backend/factors/propagated_range_factor.hpp"
#include "quadvio/backend/factors/range_factor.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {
namespace {

using namespace quadvio::test;  // backend_test_util.hpp

SE3 mounting() {
  return SE3(Quat(Eigen::AngleAxisd(M_PI, Vec3::UnitX())), Vec3(0.03, -0.02, -0.08));
}

struct Scenario {
  SmoothTrajectory traj;
  ImuBias bias{Vec3(0.004, -0.003, 0.01), Vec3(0.05, -0.08, 0.02)};
  Timestamp t_i = fromSeconds(2.0);
  Timestamp t = fromSeconds(2.0) + 73'000'000;  // between IMU samples: interpolated end
  ImuPreintegration pre;
  Scenario()
      : pre(ImuPreintegration::between(
            quadvio::test::simulateImu(traj, t_i - 10'000'000, t_i + 200'000'000, 5'000'000, bias,
                                       eurocNoise()),
            t_i, t, eurocNoise(), bias)) {}
};

TEST(PropagatedRangeFactor, ResidualVanishesAtTheTrueMotion) {
  const Scenario s;
  double h = 0.0;
  ASSERT_TRUE(predictRange(s.traj.pose(toSeconds(s.t)), mounting(), &h));
  double r = 1.0;
  ASSERT_TRUE(propagatedRangeResidual(s.pre, s.traj.pose(toSeconds(s.t_i)),
                                      s.traj.velocity(toSeconds(s.t_i)), s.bias, mounting(), h,
                                      &r));
  // Only the midpoint step's discretisation error (sub-micrometre over 73 ms) remains.
  EXPECT_LT(std::abs(r), 1e-6);
}

TEST(PropagatedRangeFactor, JacobiansMatchCentralDifferences) {
  const Scenario s;
  std::mt19937_64 rng(41);
  for (int trial = 0; trial < 5; ++trial) {
    const SE3 T_i = boxPlus(s.traj.pose(toSeconds(s.t_i)),
                            (Vec6() << randomVec3(rng, 0.1), randomVec3(rng, 0.2)).finished());
    const Vec3 v_i = s.traj.velocity(toSeconds(s.t_i)) + randomVec3(rng, 0.2);
    const ImuBias b{s.bias.gyro_rad_s + randomVec3(rng, 2e-3),
                    s.bias.accel_m_s2 + randomVec3(rng, 0.03)};
    const double z = 1.3;
    double r = 0.0;
    PropagatedRangeJacobians J;
    ASSERT_TRUE(propagatedRangeResidual(s.pre, T_i, v_i, b, mounting(), z, &r, &J));
    const auto res = [&](const SE3& T, const Vec3& v, const ImuBias& bb) {
      double out = 0.0;
      EXPECT_TRUE(propagatedRangeResidual(s.pre, T, v, bb, mounting(), z, &out));
      return Eigen::VectorXd::Constant(1, out);
    };
    using quadvio::test::centralDifferences;
    const auto num_pose = centralDifferences(
        [&](const Eigen::VectorXd& d) { return res(boxPlus(T_i, d), v_i, b); }, 6);
    const auto num_vel =
        centralDifferences([&](const Eigen::VectorXd& d) { return res(T_i, v_i + d, b); }, 3);
    const auto num_bias = centralDifferences(
        [&](const Eigen::VectorXd& d) {
          return res(T_i, v_i, ImuBias{b.gyro_rad_s + d.head<3>(), b.accel_m_s2 + d.tail<3>()});
        },
        6);
    EXPECT_LT(relativeError(J.d_pose_i, num_pose), 1e-6) << J.d_pose_i << "\n" << num_pose;
    EXPECT_LT(relativeError(J.d_vel_i, num_vel), 1e-6);
    EXPECT_LT(relativeError(J.d_bias_i, num_bias), 1e-6) << J.d_bias_i << "\n" << num_bias;

    // The adapter agrees with RangeFactor evaluated at the predicted pose.
    RangeSample sample;
    sample.t_ns = s.t;
    sample.range_m = z;
    std::unique_ptr<PropagatedRangeFactor> f(
        PropagatedRangeFactor::Create(sample, 50.0, mounting(), s.pre));
    std::unique_ptr<RangeFactor> direct(RangeFactor::Create(sample, 50.0, mounting()));
    double pose[7], bias[6], pose_t[7];
    poseToBlock(T_i, pose);
    biasToBlock(b, bias);
    poseToBlock(s.pre.predict(T_i, v_i, b).T_W_B, pose_t);
    const double* params[3] = {pose, v_i.data(), bias};
    const double* params_t[1] = {pose_t};
    double r_f = 0.0, r_d = 0.0;
    ASSERT_TRUE(f->Evaluate(params, &r_f, nullptr));
    ASSERT_TRUE(direct->Evaluate(params_t, &r_d, nullptr));
    EXPECT_NEAR(r_f, r_d, 1e-12);
    EXPECT_NEAR(r_f, 50.0 * r, 1e-12);
  }
}

TEST(PropagatedRangeFactor, WhitenedResidualsHaveUnitVariance) {
  const Scenario s;
  std::mt19937_64 rng(42);
  std::normal_distribution<double> n01(0.0, 1.0);
  double h = 0.0;
  ASSERT_TRUE(predictRange(s.traj.pose(toSeconds(s.t)), mounting(), &h));
  double pose[7], bias[6];
  poseToBlock(s.traj.pose(toSeconds(s.t_i)), pose);
  biasToBlock(s.bias, bias);
  Vec3 v = s.traj.velocity(toSeconds(s.t_i));
  const double* params[3] = {pose, v.data(), bias};
  constexpr double kSigma = 0.02;
  constexpr int kRuns = 10000;
  double sum2 = 0.0;
  for (int run = 0; run < kRuns; ++run) {
    RangeSample z;
    z.t_ns = s.t;
    z.range_m = h + kSigma * n01(rng);
    std::unique_ptr<PropagatedRangeFactor> f(
        PropagatedRangeFactor::Create(z, 1.0 / kSigma, mounting(), s.pre));
    double r = 0.0;
    ASSERT_TRUE(f->Evaluate(params, &r, nullptr));
    sum2 += r * r;
  }
  EXPECT_NEAR(sum2 / kRuns, 1.0, 0.05);  // standard error sqrt(2 / N) = 0.014
}

TEST(PropagatedRangeFactor, RejectsAMismatchedPreintegration) {
  const Scenario s;
  RangeSample z;
  z.t_ns = s.t + 1;
  z.range_m = 1.0;
  EXPECT_THROW(PropagatedRangeFactor::Create(z, 50.0, mounting(), s.pre), Error);
  z.t_ns = s.t;
  EXPECT_THROW(PropagatedRangeFactor::Create(z, -1.0, mounting(), s.pre), Error);
}

}  // namespace
}  // namespace quadvio::backend
