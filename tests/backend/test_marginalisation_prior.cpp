// The marginalisation prior (factors/marginalisation_prior.hpp): the factor's residual and
// Jacobians against central differences in tangent space. Its Schur-complement steps:
// test_schur_complement.cpp.
#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "backend_test_util.hpp"
#include "quadvio/backend/factors/marginalisation_prior.hpp"
#include "quadvio/backend/pose_manifold.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {
namespace {

using namespace quadvio::test;  // backend_test_util.hpp

TEST(MarginalisationPrior, ResidualIsZeroAtTheLinearisationPointAndJacobiansMatchNumeric) {
  std::mt19937_64 rng(63);
  const int n = 3;
  std::vector<std::array<double, 16>> x(n);
  MarginalisationPrior p;
  for (int i = 0; i < n; ++i) {
    poseToBlock(randomPose(rng), x[i].data());
    Eigen::Map<Vec3>(x[i].data() + 7) = randomVec3(rng, 1.0);
    Eigen::Map<Vec3>(x[i].data() + 10) = randomVec3(rng, 0.01);
    Eigen::Map<Vec3>(x[i].data() + 13) = randomVec3(rng, 0.1);
    p.x_lin.push_back(x[i]);
  }
  p.J = Eigen::MatrixXd::Random(30, 15 * n);
  p.r0 = Eigen::VectorXd::Random(30);
  auto blocks = [](std::vector<std::array<double, 16>>& v) {
    std::vector<const double*> b;
    for (auto& s : v) {
      b.push_back(s.data());
      b.push_back(s.data() + 7);
      b.push_back(s.data() + 10);
    }
    return b;
  };
  EXPECT_LT((marginalisationPriorResidual(p, blocks(x)) - p.r0).norm(), 1e-12);
  // Move away from x_lin, then compare the tangent Jacobian with central differences.
  std::vector<std::array<double, 16>> y = x;
  for (int i = 0; i < n; ++i) {
    Vec6 d;
    d << randomVec3(rng, 0.1), randomVec3(rng, 0.2);
    poseToBlock(boxPlus(poseFromBlock(y[i].data()), d), y[i].data());
    Eigen::Map<Vec3>(y[i].data() + 7) += randomVec3(rng, 0.1);
  }
  Eigen::MatrixXd J;
  marginalisationPriorResidual(p, blocks(y), &J);
  const auto num = quadvio::test::centralDifferences(
      [&](const Eigen::VectorXd& d) {
        std::vector<std::array<double, 16>> z = y;
        for (int i = 0; i < n; ++i) {
          poseToBlock(boxPlus(poseFromBlock(z[i].data()), d.segment<6>(15 * i)), z[i].data());
          for (int k = 0; k < 9; ++k) z[i][7 + k] += d[15 * i + 6 + k];
        }
        return marginalisationPriorResidual(p, blocks(z));
      },
      15 * n);
  EXPECT_LT(relativeError(J, num), 1e-6);
  // The Ceres adapter: ambient Jacobians times PlusJacobian give the tangent ones.
  std::unique_ptr<MarginalisationPriorFactor> f(MarginalisationPriorFactor::Create(p));
  const auto b = blocks(y);
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> jac;
  std::vector<double*> jp;
  for (int i = 0; i < 3 * n; ++i) {
    jac.emplace_back(30, i % 3 == 0 ? 7 : (i % 3 == 1 ? 3 : 6));
  }
  for (auto& m : jac) jp.push_back(m.data());
  Eigen::VectorXd r(30);
  ASSERT_TRUE(f->Evaluate(b.data(), r.data(), jp.data()));
  EXPECT_LT((r - marginalisationPriorResidual(p, b)).norm(), 1e-12);
  PoseManifold manifold;
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix<double, 7, 6, Eigen::RowMajor> plus;
    manifold.PlusJacobian(b[3 * i], plus.data());
    EXPECT_LT(relativeError(Eigen::MatrixXd(jac[3 * i] * plus), J.middleCols<6>(15 * i)), 1e-9);
    EXPECT_LT(relativeError(Eigen::MatrixXd(jac[3 * i + 1]), J.middleCols<3>(15 * i + 6)), 1e-12);
    EXPECT_LT(relativeError(Eigen::MatrixXd(jac[3 * i + 2]), J.middleCols<6>(15 * i + 9)), 1e-12);
  }
  // Malformed priors fail loudly.
  MarginalisationPrior bad = p;
  bad.J = Eigen::MatrixXd::Zero(30, 14);
  EXPECT_THROW(MarginalisationPriorFactor::Create(bad), Error);
}

}  // namespace
}  // namespace quadvio::backend
