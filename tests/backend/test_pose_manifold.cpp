#include <ceres/manifold_test_utils.h>
#include <gtest/gtest.h>

#include <random>

#include "backend_test_util.hpp"
#include "quadvio/backend/pose_manifold.hpp"
#include "quadvio/backend/state_layout.hpp"

namespace quadvio::backend {
namespace {

using namespace quadvio::test;  // backend_test_util.hpp

Eigen::VectorXd block(const SE3& T) {
  Eigen::VectorXd x(7);
  poseToBlock(T, x.data());
  return x;
}

TEST(PoseManifold, InvariantsHoldAtRandomPoints) {
  using namespace ceres;  // the invariant matchers live there
  std::mt19937_64 rng(7);
  const PoseManifold manifold;
  constexpr double kTolerance = 1e-9;
  for (int trial = 0; trial < 20; ++trial) {
    const SE3 T = randomPose(rng);
    const Eigen::VectorXd x = block(T);
    Eigen::VectorXd delta(6);
    delta << randomVec3(rng, 1.0), randomVec3(rng, 1.0);
    // y near x, so that the shortest rotation from x to y is the one Plus reproduces.
    Eigen::VectorXd d_y(6);
    d_y << randomVec3(rng, 2.0), randomVec3(rng, 1.5);
    const Eigen::VectorXd y = block(boxPlus(T, d_y));
    EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(manifold, x, delta, y, kTolerance);
  }
}

TEST(PoseManifold, PlusIsRightPerturbationWithWorldPosition) {
  std::mt19937_64 rng(8);
  const PoseManifold manifold;
  const SE3 T = randomPose(rng);
  const Vec3 dp = randomVec3(rng, 0.5), dtheta = randomVec3(rng, 0.5);
  Eigen::VectorXd delta(6);
  delta << dp, dtheta;
  Eigen::VectorXd out(7);
  ASSERT_TRUE(manifold.Plus(block(T).data(), delta.data(), out.data()));
  const SE3 got = poseFromBlock(out.data());
  // Core's convention R [+] d = R Exp(d) (docs/conventions.md), position in W.
  EXPECT_LT(angularDistance(got.quaternion(), T.quaternion() * expSO3(dtheta)), 1e-12);
  EXPECT_LT((got.translation() - (T.translation() + dp)).norm(), 1e-12);
  // A body-frame rotation: the body x axis after Plus is R Exp(dtheta) e_x.
  const Vec3 expected_x = T.rotationMatrix() * (expSO3(dtheta) * Vec3::UnitX());
  EXPECT_LT((got.rotationMatrix().col(0) - expected_x).norm(), 1e-12);
}

TEST(PoseManifold, BoxMinusInvertsBoxPlus) {
  std::mt19937_64 rng(9);
  for (int trial = 0; trial < 50; ++trial) {
    const SE3 T = randomPose(rng);
    Vec6 d;
    d << randomVec3(rng, 2.0), randomVec3(rng, 1.7);
    EXPECT_LT((boxMinus(boxPlus(T, d), T) - d).norm(), 1e-10);
  }
}

TEST(PoseManifold, MinusJacobianIgnoresQuaternionScale) {
  // Ceres may differentiate in ambient space along the quaternion's own direction: Minus must not
  // change, and its Jacobian must annihilate that direction.
  std::mt19937_64 rng(10);
  const SE3 T = randomPose(rng);
  const Eigen::VectorXd x = block(T);
  Eigen::Matrix<double, 7, 1> radial = Eigen::Matrix<double, 7, 1>::Zero();
  radial.tail<4>() = x.tail<4>();
  EXPECT_LT((poseMinusJacobian(x.data()) * radial).norm(), 1e-14);
}

TEST(PoseManifold, TangentToAmbientEqualsTheMinusJacobianProduct) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd x = block(randomPose(rng));
    Eigen::Matrix<double, 2, 6> J2;
    Eigen::Matrix<double, 1, 6> J1;
    for (int k = 0; k < 6; ++k) {
      J1(0, k) = n(rng);
      J2(0, k) = n(rng);
      J2(1, k) = n(rng);
    }
    Eigen::Matrix<double, 2, 7, Eigen::RowMajor> A2;
    Eigen::Matrix<double, 1, 7, Eigen::RowMajor> A1;
    poseTangentToAmbient(J2, x.data(), A2.data());
    poseTangentToAmbient(J1, x.data(), A1.data());
    const Eigen::Matrix<double, 6, 7, Eigen::RowMajor> M = poseMinusJacobian(x.data());
    EXPECT_LT((A2 - J2 * M).norm(), 1e-14 * (1.0 + J2.norm()));
    EXPECT_LT((A1 - J1 * M).norm(), 1e-14 * (1.0 + J1.norm()));
    // And the product with PlusJacobian gives the tangent Jacobian back.
    Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
    PoseManifold().PlusJacobian(x.data(), P.data());
    EXPECT_LT((A2 * P - J2).norm(), 1e-12 * (1.0 + J2.norm()));
  }
}

}  // namespace
}  // namespace quadvio::backend
