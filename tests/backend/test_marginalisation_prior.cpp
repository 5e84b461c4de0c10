// The marginalisation prior and its Schur-complement steps (factors/marginalisation_prior.hpp):
// against dense inverses of random systems with the window's structure, and the factor's
// Jacobians against central differences in tangent space.
#include <gtest/gtest.h>

#include <memory>
#include <random>
#include <utility>

#include "backend_test_util.hpp"
#include "quadvio/backend/factors/marginalisation_prior.hpp"
#include "quadvio/backend/pose_manifold.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {
namespace {

using quadvio::test::randomPose;
using quadvio::test::randomVec3;
using quadvio::test::relativeError;

// A random least-squares Jacobian with the window's structure: `dense` state columns, then
// `points` 3-column landmarks, each observed by rows touching it and a few random state columns.
Eigen::MatrixXd randomWindowJacobian(std::mt19937_64& rng, int dense, int points) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_int_distribution<int> col(0, dense - 1);
  const int cols = dense + 3 * points;
  std::vector<Eigen::RowVectorXd> rows;
  // State-only rows (IMU, prior): make the dense part well conditioned on its own.
  for (int r = 0; r < 2 * dense; ++r) {
    Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(cols);
    for (int k = 0; k < 4; ++k) row[col(rng)] = n(rng);
    row[r % dense] += 2.0;
    rows.push_back(row);
  }
  for (int p = 0; p < points; ++p) {
    for (int obs = 0; obs < 4; ++obs) {
      for (int k = 0; k < 2; ++k) {  // two residuals per observation
        Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(cols);
        for (int c = 0; c < 3; ++c) row[dense + 3 * p + c] = n(rng);
        for (int c = 0; c < 6; ++c) row[col(rng)] = n(rng);
        rows.push_back(row);
      }
    }
  }
  Eigen::MatrixXd J(static_cast<int>(rows.size()), cols);
  for (size_t i = 0; i < rows.size(); ++i) J.row(static_cast<int>(i)) = rows[i];
  return J;
}

// Dense reference: H_dd - H_dp H_pp^-1 H_pd and its gradient.
std::pair<Eigen::MatrixXd, Eigen::VectorXd> denseSchurComplement(const Eigen::MatrixXd& H,
                                                                 const Eigen::VectorXd& g,
                                                                 int dense) {
  const int m = static_cast<int>(H.rows()) - dense;
  const Eigen::MatrixXd Hpp_inv = H.bottomRightCorner(m, m).inverse();
  return {H.topLeftCorner(dense, dense) -
              H.topRightCorner(dense, m) * Hpp_inv * H.bottomLeftCorner(m, dense),
          g.head(dense) - H.topRightCorner(dense, m) * Hpp_inv * g.tail(m)};
}

// eliminatePointBlocksFromJacobian on J's nonzeros, row-compressed as the window passes them.
InformationSystem eliminateFromDenseJacobian(const Eigen::MatrixXd& J, const Eigen::VectorXd& r,
                                             int dense) {
  std::vector<int> row_start = {0}, cols;
  std::vector<double> values;
  for (int i = 0; i < J.rows(); ++i) {
    for (int c = 0; c < J.cols(); ++c) {
      if (J(i, c) != 0.0) {
        cols.push_back(c);
        values.push_back(J(i, c));
      }
    }
    row_start.push_back(static_cast<int>(cols.size()));
  }
  return eliminatePointBlocksFromJacobian(static_cast<int>(J.cols()), row_start, cols, values, r,
                                          dense);
}

TEST(MarginalisationPrior, PointEliminationEqualsTheDenseSchurComplement) {
  std::mt19937_64 rng(61);
  const int dense = 45, points = 40;
  const Eigen::MatrixXd J = randomWindowJacobian(rng, dense, points);
  Eigen::VectorXd r(J.rows());
  for (int i = 0; i < r.size(); ++i) r[i] = std::normal_distribution<double>(0, 1)(rng);
  const Eigen::MatrixXd H = J.transpose() * J;
  const Eigen::VectorXd g = J.transpose() * r;
  const InformationSystem s = eliminatePointBlocks(H.sparseView(), g, dense);
  const auto [ref_H, ref_g] = denseSchurComplement(H, g, dense);
  EXPECT_LT(relativeError(s.H, ref_H), 1e-10);
  EXPECT_LT(relativeError(s.g, ref_g), 1e-10);
  // The same straight from J (row-compressed), as the window calls it.
  const InformationSystem sj = eliminateFromDenseJacobian(J, r, dense);
  EXPECT_LT(relativeError(sj.H, ref_H), 1e-10);
  EXPECT_LT(relativeError(sj.g, ref_g), 1e-10);
  // The marginal covariance of the states is the inverse of the reduced system.
  EXPECT_LT(relativeError(s.H.inverse(), H.inverse().topLeftCorner(dense, dense)), 1e-8);
}

// The window's own layout: states of 15 columns whose first 6 are the pose tangent, reprojection
// rows touching one pose's 6 consecutive columns and one point (eliminatePointBlocksFromJacobian's
// block path), mixed with points whose rows touch scattered columns (its generic path).
TEST(MarginalisationPrior, PoseBlockPathEqualsTheDenseSchurComplement) {
  std::mt19937_64 rng(63);
  std::normal_distribution<double> n(0.0, 1.0);
  const int states = 6, dense = 15 * states, points = 30;
  const int cols = dense + 3 * points;
  std::vector<Eigen::RowVectorXd> rows;
  for (int r = 0; r < 2 * dense; ++r) {  // IMU-like rows: the states alone are well conditioned
    Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(cols);
    for (int k = 0; k < 4; ++k) row[std::uniform_int_distribution<int>(0, dense - 1)(rng)] = n(rng);
    row[r % dense] += 2.0;
    rows.push_back(row);
  }
  for (int p = 0; p < points; ++p) {
    const bool scattered = p % 5 == 4;  // every fifth point: the generic path
    for (int s = 0; s < states; ++s) {
      if ((p + s) % 3 == 0) continue;  // not every state observes every point
      for (int k = 0; k < 4; ++k) {    // left and right pixel rows
        Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(cols);
        for (int c = 0; c < 3; ++c) row[dense + 3 * p + c] = n(rng);
        for (int c = 0; c < 6; ++c) row[15 * s + (scattered ? 2 * c + 1 : c)] = n(rng);
        rows.push_back(row);
      }
    }
  }
  Eigen::MatrixXd J(static_cast<int>(rows.size()), cols);
  for (size_t i = 0; i < rows.size(); ++i) J.row(static_cast<int>(i)) = rows[i];
  Eigen::VectorXd r(J.rows());
  for (int i = 0; i < r.size(); ++i) r[i] = n(rng);
  const Eigen::MatrixXd H = J.transpose() * J;
  const Eigen::VectorXd g = J.transpose() * r;
  const auto [ref_H, ref_g] = denseSchurComplement(H, g, dense);
  const InformationSystem sj = eliminateFromDenseJacobian(J, r, dense);
  EXPECT_LT(relativeError(sj.H, ref_H), 1e-10);
  EXPECT_LT(relativeError(sj.g, ref_g), 1e-10);
}

TEST(MarginalisationPrior, CoupledPointBlocksAreRejected) {
  Eigen::MatrixXd H = Eigen::MatrixXd::Identity(9, 9);
  H(4, 7) = H(7, 4) = 0.5;  // point 0 (columns 3-5) and point 1 (6-8) coupled
  try {
    eliminatePointBlocks(H.sparseView(), Eigen::VectorXd::Zero(9), 3);
    ADD_FAILURE() << "coupled points accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("coupled"), std::string::npos) << e.what();
  }
}

TEST(MarginalisationPrior, LeadingEliminationAndFactorisationKeepTheLinearModel) {
  std::mt19937_64 rng(62);
  const Eigen::MatrixXd J = randomWindowJacobian(rng, 60, 0);
  Eigen::VectorXd r(J.rows());
  for (int i = 0; i < r.size(); ++i) r[i] = std::normal_distribution<double>(0, 1)(rng);
  InformationSystem full{J.transpose() * J, J.transpose() * r};
  const InformationSystem kept = eliminateLeading(full, 15);
  // The kept variables' marginal covariance and their part of the least-squares solution.
  const Eigen::MatrixXd cov = full.H.inverse();
  EXPECT_LT(relativeError(kept.H.inverse(), cov.bottomRightCorner(45, 45)), 1e-8);
  const Eigen::VectorXd dx = -full.H.ldlt().solve(full.g);
  EXPECT_LT(relativeError(Eigen::VectorXd(-kept.H.ldlt().solve(kept.g)), dx.tail(45)), 1e-8);
  Eigen::MatrixXd Jp;
  Eigen::VectorXd r0;
  factorInformation(kept, 1e-12, &Jp, &r0);
  EXPECT_LT(relativeError(Eigen::MatrixXd(Jp.transpose() * Jp), kept.H), 1e-10);
  EXPECT_LT(relativeError(Eigen::VectorXd(Jp.transpose() * r0), kept.g), 1e-10);
  // A rank-deficient system (a gauge direction): that direction is dropped, the rest kept.
  Eigen::MatrixXd Jd = J.leftCols(45);
  Jd.col(0).setZero();
  InformationSystem deficient{Jd.transpose() * Jd, Eigen::VectorXd::Zero(45)};
  factorInformation(deficient, 1e-10, &Jp, &r0);
  EXPECT_EQ(Jp.rows(), 44);
  EXPECT_LT(relativeError(Eigen::MatrixXd(Jp.transpose() * Jp), deficient.H), 1e-10);
}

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
