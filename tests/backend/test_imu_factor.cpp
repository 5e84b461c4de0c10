#include <ceres/gradient_checker.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "backend_test_util.hpp"
#include "imu_factor_reference.hpp"
#include "quadvio/backend/factors/imu_factor.hpp"
#include "quadvio/backend/pose_manifold.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {
namespace {

using namespace quadvio::test;  // backend_test_util.hpp

struct Fixture {
  ImuPreintegration pre{eurocNoise(), ImuBias{Vec3(0.01, -0.02, 0.005), Vec3(0.1, 0.0, -0.1)}};
  SE3 T_i, T_j;
  Vec3 v_i, v_j;
  ImuBias b_i;
};

// States near (not at) consistency, with a bias away from the linearisation point, so that every
// term of every Jacobian is exercised.
Fixture makeFixture(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Fixture f;
  const quadvio::test::SmoothTrajectory traj;
  const auto samples =
      quadvio::test::simulateImu(traj, fromSeconds(1.0), fromSeconds(1.6), 5'000'000,
                                 f.pre.linearisationBias(), eurocNoise(), &rng);
  for (const auto& s : samples) f.pre.integrate(s);
  f.T_i = randomPose(rng);
  f.v_i = randomVec3(rng, 2.0);
  f.b_i = {f.pre.linearisationBias().gyro_rad_s + randomVec3(rng, 2e-3),
           f.pre.linearisationBias().accel_m_s2 + randomVec3(rng, 0.05)};
  const NavState j = f.pre.predict(f.T_i, f.v_i, f.b_i);
  Vec6 d;
  d << randomVec3(rng, 0.05), randomVec3(rng, 0.05);
  f.T_j = boxPlus(j.T_W_B, d);
  f.v_j = j.v_W + randomVec3(rng, 0.05);
  return f;
}

// The fixture's states as the factor's Ceres parameter blocks (pose_i, v_i, bias_i, pose_j, v_j).
struct FactorBlocks {
  explicit FactorBlocks(const Fixture& f) : v_i(f.v_i), v_j(f.v_j) {
    poseToBlock(f.T_i, pose_i);
    poseToBlock(f.T_j, pose_j);
    biasToBlock(f.b_i, bias_i);
  }
  FactorBlocks(const FactorBlocks&) = delete;  // params point into the object
  FactorBlocks& operator=(const FactorBlocks&) = delete;
  double pose_i[7], pose_j[7], bias_i[6];
  Vec3 v_i, v_j;
  const double* params[5] = {pose_i, v_i.data(), bias_i, pose_j, v_j.data()};
};

TEST(ImuFactor, AnalyticJacobiansMatchCentralDifferences) {
  for (std::uint64_t seed : {1u, 2u, 3u, 4u, 5u}) {
    const Fixture f = makeFixture(seed);
    ImuResidualJacobians J;
    imuResidual(f.pre, f.T_i, f.v_i, f.b_i, f.T_j, f.v_j, &J);
    using quadvio::test::centralDifferences;
    const auto bias_plus = [&](const Eigen::VectorXd& d) {
      return ImuBias{f.b_i.gyro_rad_s + d.head<3>(), f.b_i.accel_m_s2 + d.tail<3>()};
    };
    const auto num_pose_i = centralDifferences(
        [&](const Eigen::VectorXd& d) {
          return Eigen::VectorXd(imuResidual(f.pre, boxPlus(f.T_i, d), f.v_i, f.b_i, f.T_j, f.v_j));
        },
        6);
    const auto num_vel_i = centralDifferences(
        [&](const Eigen::VectorXd& d) {
          return Eigen::VectorXd(imuResidual(f.pre, f.T_i, f.v_i + d, f.b_i, f.T_j, f.v_j));
        },
        3);
    const auto num_bias_i = centralDifferences(
        [&](const Eigen::VectorXd& d) {
          return Eigen::VectorXd(imuResidual(f.pre, f.T_i, f.v_i, bias_plus(d), f.T_j, f.v_j));
        },
        6);
    const auto num_pose_j = centralDifferences(
        [&](const Eigen::VectorXd& d) {
          return Eigen::VectorXd(imuResidual(f.pre, f.T_i, f.v_i, f.b_i, boxPlus(f.T_j, d), f.v_j));
        },
        6);
    const auto num_vel_j = centralDifferences(
        [&](const Eigen::VectorXd& d) {
          return Eigen::VectorXd(imuResidual(f.pre, f.T_i, f.v_i, f.b_i, f.T_j, f.v_j + d));
        },
        3);
    EXPECT_LT(relativeError(J.d_pose_i, num_pose_i), 1e-6) << J.d_pose_i << "\n\n" << num_pose_i;
    EXPECT_LT(relativeError(J.d_vel_i, num_vel_i), 1e-6);
    EXPECT_LT(relativeError(J.d_bias_i, num_bias_i), 1e-6) << J.d_bias_i << "\n\n" << num_bias_i;
    EXPECT_LT(relativeError(J.d_pose_j, num_pose_j), 1e-6) << J.d_pose_j << "\n\n" << num_pose_j;
    EXPECT_LT(relativeError(J.d_vel_j, num_vel_j), 1e-6);
  }
}

// The Ceres adapter's Jacobians, taken to tangent space through PoseManifold, equal the AutoDiff
// reference's.
TEST(ImuFactor, CeresAdapterMatchesAutoDiffReference) {
  const PoseManifold manifold;
  for (std::uint64_t seed : {6u, 7u, 8u}) {
    const Fixture f = makeFixture(seed);
    const Mat9 S = f.pre.sqrtInformation();
    std::unique_ptr<ceres::CostFunction> analytic(ImuFactor::Create(f.pre, S));
    std::unique_ptr<ceres::CostFunction> autodiff(
        quadvio::test::ImuFactorReference::Create(f.pre, S));
    const FactorBlocks b(f);
    const double* const* params = b.params;
    const int sizes[5] = {7, 3, 6, 7, 3};
    Vec9 r_a, r_b;
    std::vector<Eigen::Matrix<double, 9, Eigen::Dynamic, Eigen::RowMajor>> J_a(5), J_b(5);
    double* jac_a[5];
    double* jac_b[5];
    for (int k = 0; k < 5; ++k) {
      J_a[k].resize(9, sizes[k]);
      J_b[k].resize(9, sizes[k]);
      jac_a[k] = J_a[k].data();
      jac_b[k] = J_b[k].data();
    }
    ASSERT_TRUE(analytic->Evaluate(params, r_a.data(), jac_a));
    ASSERT_TRUE(autodiff->Evaluate(params, r_b.data(), jac_b));
    EXPECT_LT((r_a - r_b).norm(), 1e-9 * r_b.norm());
    EXPECT_GT(r_b.norm(), 1.0);  // away from consistency: the comparison is not trivial
    for (int k = 0; k < 5; ++k) {
      Eigen::MatrixXd local_a = J_a[k], local_b = J_b[k];
      if (sizes[k] == 7) {
        Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
        manifold.PlusJacobian(params[k], P.data());
        local_a = J_a[k] * P;
        local_b = J_b[k] * P;
      }
      EXPECT_LT(relativeError(local_a, local_b), 1e-9) << "block " << k << "\n"
                                                       << local_a << "\n\n"
                                                       << local_b;
    }
  }
}

TEST(ImuFactor, PassesCeresGradientChecker) {
  const Fixture f = makeFixture(9);
  std::unique_ptr<ImuFactor> factor(ImuFactor::Create(f.pre));
  const PoseManifold manifold;
  const std::vector<const ceres::Manifold*> manifolds = {&manifold, nullptr, nullptr, &manifold,
                                                         nullptr};
  ceres::NumericDiffOptions options;
  ceres::GradientChecker checker(factor.get(), &manifolds, options);
  const FactorBlocks b(f);
  const double* const* params = b.params;
  ceres::GradientChecker::ProbeResults results;
  // Probe's own verdict is per entry without an absolute floor, so an entry of 5e-14 against a
  // numeric -5e-11 (both zero next to entries of 1e3) fails it; compare whole blocks instead.
  checker.Probe(params, 1e-7, &results);
  ASSERT_EQ(results.local_jacobians.size(), 5u);
  for (size_t k = 0; k < 5; ++k) {
    EXPECT_LT(relativeError(results.local_jacobians[k], results.local_numeric_jacobians[k]), 1e-7)
        << "block " << k << "\n"
        << results.error_log;
  }
}

// A tiny problem: with state i and the bias held, the optimum of the IMU factor alone is the
// preintegrated prediction, reached from a perturbed start.
TEST(ImuFactor, SolveRecoversThePrediction) {
  const Fixture f = makeFixture(10);
  FactorBlocks b(f);
  ceres::Problem problem;
  problem.AddResidualBlock(ImuFactor::Create(f.pre), nullptr, b.pose_i, b.v_i.data(), b.bias_i,
                           b.pose_j, b.v_j.data());
  problem.SetManifold(b.pose_i, new PoseManifold);
  problem.SetManifold(b.pose_j, new PoseManifold);
  problem.SetParameterBlockConstant(b.pose_i);
  problem.SetParameterBlockConstant(b.v_i.data());
  problem.SetParameterBlockConstant(b.bias_i);
  ceres::Solver::Options options;
  options.max_num_iterations = 20;
  options.function_tolerance = 1e-20;
  options.gradient_tolerance = 1e-20;
  options.parameter_tolerance = 1e-20;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  const NavState expected = f.pre.predict(f.T_i, f.v_i, f.b_i);
  const SE3 got = poseFromBlock(b.pose_j);
  EXPECT_LT(angularDistance(got.quaternion(), expected.T_W_B.quaternion()), 1e-9)
      << summary.FullReport();
  EXPECT_LT((got.translation() - expected.T_W_B.translation()).norm(), 1e-9);
  EXPECT_LT((b.v_j - expected.v_W).norm(), 1e-9);
}

TEST(ImuFactor, RejectsBadInput) {
  const Fixture f = makeFixture(11);
  Mat9 S = f.pre.sqrtInformation();
  S(2, 3) = std::nan("");
  EXPECT_THROW(ImuFactor::Create(f.pre, S), Error);
  const ImuPreintegration empty(eurocNoise(), ImuBias{});
  EXPECT_THROW(ImuFactor::Create(empty, Mat9::Identity()), Error);
}

}  // namespace
}  // namespace quadvio::backend
