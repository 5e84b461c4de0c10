// The factors together on a simulated flight: keyframes every 0.5 s tied by IMU and bias
// random-walk factors, an ultrasonic range at each keyframe, the first state held (standing in for
// the window's prior). From perturbed starts Ceres returns every state to the truth within the
// noise, and the ranges measurably tighten the height.
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <gtest/gtest.h>

#include <random>

#include "backend_test_util.hpp"
#include "quadvio/backend/factors/bias_random_walk_factor.hpp"
#include "quadvio/backend/factors/imu_factor.hpp"
#include "quadvio/backend/factors/range_factor.hpp"
#include "quadvio/backend/pose_manifold.hpp"

namespace quadvio::backend {
namespace {

using namespace quadvio::test;  // backend_test_util.hpp

struct Errors {
  double max_pos_m = 0.0, max_rot_rad = 0.0, max_vel_m_s = 0.0, max_z_m = 0.0;
};

Errors solveWindow(bool with_ranges, std::uint64_t seed) {
  constexpr int kKeyframes = 8;
  constexpr Duration kSpacing = 500'000'000;
  const SmoothTrajectory traj;
  const ImuBias bias{Vec3(0.003, -0.002, 0.004), Vec3(0.04, -0.03, 0.05)};
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  const Timestamp t0 = fromSeconds(1.0);
  const auto imu =
      quadvio::test::simulateImu(traj, t0 - 10'000'000, t0 + kKeyframes * kSpacing + 10'000'000,
                                 5'000'000, bias, eurocNoise(), &rng);
  const SE3 T_B_U(Quat(Eigen::AngleAxisd(M_PI, Vec3::UnitX())), Vec3(0.0, 0.0, -0.05));
  constexpr double kRangeSigma = 0.005;

  std::vector<std::array<double, 7>> pose(kKeyframes);
  std::vector<Vec3> vel(kKeyframes);
  std::vector<std::array<double, 6>> b(kKeyframes);
  ceres::Problem problem;
  for (int k = 0; k < kKeyframes; ++k) {
    const double t = toSeconds(t0 + k * kSpacing);
    Vec6 d = Vec6::Zero();
    if (k > 0) d << randomVec3(rng, 0.1), randomVec3(rng, 0.05);
    poseToBlock(boxPlus(traj.pose(t), d), pose[k].data());
    vel[k] = traj.velocity(t) + (k > 0 ? randomVec3(rng, 0.1) : Vec3::Zero());
    biasToBlock(bias, b[k].data());
    problem.AddParameterBlock(pose[k].data(), 7, new PoseManifold);
    if (with_ranges) {
      double h = 0.0;
      EXPECT_TRUE(predictRange(traj.pose(t), T_B_U, &h));
      RangeSample z;
      z.t_ns = t0 + k * kSpacing;
      z.range_m = h + kRangeSigma * n01(rng);
      problem.AddResidualBlock(RangeFactor::Create(z, 1.0 / kRangeSigma, T_B_U),
                               makeRobustLoss(RobustLoss::kHuber, 1.0), pose[k].data());
    }
  }
  for (int k = 0; k + 1 < kKeyframes; ++k) {
    const Timestamp ti = t0 + k * kSpacing, tj = ti + kSpacing;
    const ImuPreintegration pre =
        ImuPreintegration::between(imu, ti, tj, eurocNoise(), biasFromBlock(b[k].data()));
    problem.AddResidualBlock(ImuFactor::Create(pre), nullptr, pose[k].data(), vel[k].data(),
                             b[k].data(), pose[k + 1].data(), vel[k + 1].data());
    problem.AddResidualBlock(BiasRandomWalkFactor::Create(eurocNoise(), toSeconds(tj - ti)),
                             nullptr, b[k].data(), b[k + 1].data());
  }
  problem.SetParameterBlockConstant(pose[0].data());
  problem.SetParameterBlockConstant(vel[0].data());
  problem.SetParameterBlockConstant(b[0].data());
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_SCHUR;
  options.max_num_iterations = 30;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  EXPECT_EQ(summary.termination_type, ceres::CONVERGENCE) << summary.BriefReport();

  Errors e;
  for (int k = 1; k < kKeyframes; ++k) {
    const double t = toSeconds(t0 + k * kSpacing);
    const SE3 est = poseFromBlock(pose[k].data());
    const Vec3 dp = est.translation() - traj.position(t);
    e.max_pos_m = std::max(e.max_pos_m, dp.norm());
    e.max_z_m = std::max(e.max_z_m, std::abs(dp.z()));
    e.max_rot_rad =
        std::max(e.max_rot_rad, angularDistance(est.quaternion(), traj.pose(t).quaternion()));
    e.max_vel_m_s = std::max(e.max_vel_m_s, (vel[k] - traj.velocity(t)).norm());
  }
  return e;
}

TEST(FactorComposition, ImuBiasAndRangeFactorsRecoverASimulatedFlight) {
  double z_imu = 0.0, z_range = 0.0;
  for (std::uint64_t seed : {51u, 52u, 53u}) {
    const Errors imu_only = solveWindow(false, seed);
    const Errors ranged = solveWindow(true, seed);
    // 3.5 s of dead reckoning from a known start with the EuRoC IMU: per axis about 8 mm from
    // accelerometer noise, 13 mm from gyro-noise tilt and 15 mm from the accelerometer bias walk,
    // ~2.2 cm in all; the bounds are ~3 sigma in 3-D.
    EXPECT_LT(imu_only.max_pos_m, 0.08);
    EXPECT_LT(imu_only.max_rot_rad, 3e-3);
    EXPECT_LT(imu_only.max_vel_m_s, 0.05);
    EXPECT_LT(ranged.max_pos_m, 0.08);
    // With 5 mm ranges at every keyframe the height error stays at the range noise.
    EXPECT_LT(ranged.max_z_m, 0.015);
    z_imu += imu_only.max_z_m;
    z_range += ranged.max_z_m;
    std::printf("seed %d: max |dz| IMU only %.2e m, with ranges %.2e m; max |dp| %.2e / %.2e m\n",
                static_cast<int>(seed), imu_only.max_z_m, ranged.max_z_m, imu_only.max_pos_m,
                ranged.max_pos_m);
  }
  EXPECT_LT(z_range, 0.6 * z_imu);
}

}  // namespace
}  // namespace quadvio::backend
