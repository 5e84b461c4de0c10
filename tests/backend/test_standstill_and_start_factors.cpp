// The no-motion factor of a standstill and the static start's gravity factor: values against
// hand-computed cases, Jacobians (AutoDiff through PoseManifold) against central differences of
// the manifold's Plus.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include "backend_test_util.hpp"
#include "quadvio/backend/factors/no_motion_factor.hpp"
#include "quadvio/backend/factors/static_gravity_factor.hpp"
#include "quadvio/backend/pose_manifold.hpp"
#include "quadvio/backend/state_layout.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {
namespace {

using namespace quadvio::test;  // backend_test_util.hpp

// The tangent Jacobians of a cost function: ambient Jacobian (row-major, n x 7) times PlusJacobian.
Eigen::MatrixXd tangentJacobian(const double* J_ambient, int rows, const double* pose) {
  PoseManifold m;
  Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
  m.PlusJacobian(pose, P.data());
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 7, Eigen::RowMajor>> J(J_ambient,
                                                                                      rows, 7);
  return J * P;
}

std::array<double, 7> plus(const double* pose, const Eigen::VectorXd& d) {
  PoseManifold m;
  std::array<double, 7> out{};
  m.Plus(pose, d.data(), out.data());
  return out;
}

TEST(NoMotionFactor, ZeroAtEqualPosesAndTheSmallAngleDifferenceOtherwise) {
  std::mt19937_64 rng(41);
  const SE3 T = randomPose(rng);
  double a[7], b[7];
  poseToBlock(T, a);
  poseToBlock(T, b);
  EXPECT_LT(noMotionResidual(a, b, 1e-3, 1e-3).norm(), 1e-12);
  // The same rotation with the opposite quaternion sign is no motion.
  for (int k = 3; k < 7; ++k) b[k] = -b[k];
  EXPECT_LT(noMotionResidual(a, b, 1e-3, 1e-3).norm(), 1e-12);
  // 2 mm along x_W and 0.01 rad about the body's y axis: (2, 0, 0) and 2 sin(0.005) (0, 1, 0),
  // divided by the sigmas.
  const double angle = 0.01;
  const SE3 Tj(T.quaternion() * Quat(Eigen::AngleAxisd(angle, Vec3::UnitY())),
               T.translation() + Vec3(2e-3, 0, 0));
  poseToBlock(Tj, b);
  const auto r = noMotionResidual(a, b, 1e-3, 2e-3);
  EXPECT_NEAR(r[0], 2.0, 1e-9);
  EXPECT_NEAR(r[1], 0.0, 1e-9);
  EXPECT_NEAR(r[2], 0.0, 1e-9);
  EXPECT_NEAR(r[3], 0.0, 1e-9);
  EXPECT_NEAR(r[4], 2.0 * std::sin(0.5 * angle) / 2e-3, 1e-9);
  EXPECT_NEAR(r[5], 0.0, 1e-9);
}

TEST(NoMotionFactor, TangentJacobiansMatchCentralDifferences) {
  std::mt19937_64 rng(42);
  for (int trial = 0; trial < 5; ++trial) {
    const SE3 Ti = randomPose(rng);
    const SE3 Tj(Ti.quaternion() * expSO3(randomVec3(rng, 0.05)),
                 Ti.translation() + randomVec3(rng, 0.01));
    double pi[7], pj[7];
    poseToBlock(Ti, pi);
    poseToBlock(Tj, pj);
    const double sp = 1e-3, st = 2e-3;
    std::unique_ptr<ceres::CostFunction> f(createNoMotionFactor(sp, st));
    const double* params[2] = {pi, pj};
    double r[6], Ji[6 * 7], Jj[6 * 7];
    double* jac[2] = {Ji, Jj};
    ASSERT_TRUE(f->Evaluate(params, r, jac));
    EXPECT_LT(
        (Eigen::Map<Eigen::Matrix<double, 6, 1>>(r) - noMotionResidual(pi, pj, sp, st)).norm(),
        1e-12);
    const auto num_i = quadvio::test::centralDifferences(
        [&](const Eigen::VectorXd& d) {
          const auto x = plus(pi, d);
          return Eigen::VectorXd(noMotionResidual(x.data(), pj, sp, st));
        },
        6);
    const auto num_j = quadvio::test::centralDifferences(
        [&](const Eigen::VectorXd& d) {
          const auto x = plus(pj, d);
          return Eigen::VectorXd(noMotionResidual(pi, x.data(), sp, st));
        },
        6);
    EXPECT_LT(relativeError(tangentJacobian(Ji, 6, pi), num_i), 1e-6) << trial;
    EXPECT_LT(relativeError(tangentJacobian(Jj, 6, pj), num_j), 1e-6) << trial;
  }
}

TEST(NoMotionFactor, RejectsNonPositiveSigmas) {
  EXPECT_THROW(createNoMotionFactor(0.0, 1e-3), Error);
  EXPECT_THROW(createNoMotionFactor(1e-3, -1.0), Error);
  EXPECT_THROW(createNoMotionFactor(1e-3, std::nan("")), Error);
}

TEST(StaticGravityFactor, ZeroAtTheTrueAttitudeAndBiasAndGTimesTheTiltOtherwise) {
  std::mt19937_64 rng(43);
  const double g = 9.81;
  const SE3 T(expSO3(randomVec3(rng, 0.3)), randomVec3(rng, 1.0));
  const Vec3 b_a = randomVec3(rng, 0.05);
  const Vec3 f_B = T.rotationMatrix().transpose() * Vec3(0, 0, g) + b_a;
  const Vec3 sigma(0.01, 0.02, 0.04);
  const StaticGravityResidual m = makeStaticGravityResidual(f_B, sigma, g);
  double pose[7], bias[6];
  poseToBlock(T, pose);
  biasToBlock(ImuBias{Vec3::Zero(), b_a}, bias);
  EXPECT_LT(staticGravityResidual(m, pose, bias).norm(), 1e-9);
  // A small body-frame tilt d about x: up_B changes by -d x up_B = g (0, d u_z, -d u_y) to first
  // order, so r = -(that) / sigma.
  const double d = 1e-5;
  const SE3 Tt(T.quaternion() * Quat(Eigen::AngleAxisd(d, Vec3::UnitX())), T.translation());
  poseToBlock(Tt, pose);
  const Vec3 up_B = T.rotationMatrix().transpose() * Vec3(0, 0, g);
  const Vec3 expected = -(-Vec3(d, 0, 0).cross(up_B)).cwiseQuotient(sigma);
  EXPECT_LT((staticGravityResidual(m, pose, bias) - expected).norm(),
            1e-6 * expected.norm() + 1e-8);
}

TEST(StaticGravityFactor, TangentJacobiansMatchCentralDifferences) {
  std::mt19937_64 rng(44);
  for (int trial = 0; trial < 5; ++trial) {
    const SE3 T = randomPose(rng);
    const StaticGravityResidual m =
        makeStaticGravityResidual(randomVec3(rng, 10.0), Vec3(0.01, 0.02, 0.03), 9.81);
    double pose[7], bias[6];
    poseToBlock(T, pose);
    biasToBlock(ImuBias{randomVec3(rng, 0.01), randomVec3(rng, 0.1)}, bias);
    std::unique_ptr<ceres::CostFunction> f(createStaticGravityFactor(m));
    const double* params[2] = {pose, bias};
    double r[3], Jp[3 * 7], Jb[3 * 6];
    double* jac[2] = {Jp, Jb};
    ASSERT_TRUE(f->Evaluate(params, r, jac));
    EXPECT_LT((Eigen::Map<Vec3>(r) - staticGravityResidual(m, pose, bias)).norm(), 1e-12);
    const auto num_p = quadvio::test::centralDifferences(
        [&](const Eigen::VectorXd& d) {
          const auto x = plus(pose, d);
          return Eigen::VectorXd(staticGravityResidual(m, x.data(), bias));
        },
        6);
    const auto num_b = quadvio::test::centralDifferences(
        [&](const Eigen::VectorXd& d) {
          double b[6];
          for (int k = 0; k < 6; ++k) b[k] = bias[k] + d[k];
          return Eigen::VectorXd(staticGravityResidual(m, pose, b));
        },
        6);
    EXPECT_LT(relativeError(tangentJacobian(Jp, 3, pose), num_p), 1e-6) << trial;
    const Eigen::Map<Eigen::Matrix<double, 3, 6, Eigen::RowMajor>> Jbm(Jb);
    EXPECT_LT(relativeError(Jbm, num_b), 1e-6) << trial;
  }
}

TEST(StaticGravityFactor, RejectsNonPositiveOrNonFiniteInput) {
  EXPECT_THROW(makeStaticGravityResidual(Vec3(0, 0, 9.81), Vec3(0.01, 0.0, 0.01), 9.81), Error);
  EXPECT_THROW(makeStaticGravityResidual(Vec3(0, std::nan(""), 9.81), Vec3::Constant(0.01), 9.81),
               Error);
}

}  // namespace
}  // namespace quadvio::backend
