// The Schur-complement steps (schur_complement.hpp) against dense inverses of random systems with
// the window's structure: the reduced system's inverse is the marginal covariance (the inverse's
// block), a null direction (gauge) survives the elimination, an unobservable point direction is
// dropped by the pseudo-inverse.
#include <gtest/gtest.h>

#include <random>
#include <utility>

#include "backend_test_util.hpp"
#include "quadvio/backend/schur_complement.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {
namespace {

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

TEST(SchurComplement, PointEliminationEqualsTheDenseSchurComplement) {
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
TEST(SchurComplement, PoseBlockPathEqualsTheDenseSchurComplement) {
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

TEST(SchurComplement, CoupledPointBlocksAreRejected) {
  Eigen::MatrixXd H = Eigen::MatrixXd::Identity(9, 9);
  H(4, 7) = H(7, 4) = 0.5;  // point 0 (columns 3-5) and point 1 (6-8) coupled
  try {
    eliminatePointBlocks(H.sparseView(), Eigen::VectorXd::Zero(9), 3);
    ADD_FAILURE() << "coupled points accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("coupled"), std::string::npos) << e.what();
  }
}

TEST(SchurComplement, LeadingEliminationAndFactorisationKeepTheLinearModel) {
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

// A random symmetric positive definite matrix (A^T A + a small ridge) of size n.
Eigen::MatrixXd randomSpd(std::mt19937_64& rng, int n) {
  std::normal_distribution<double> nd(0.0, 1.0);
  Eigen::MatrixXd A(n + 3, n);
  for (int i = 0; i < A.rows(); ++i) {
    for (int j = 0; j < n; ++j) A(i, j) = nd(rng);
  }
  return A.transpose() * A + 0.1 * Eigen::MatrixXd::Identity(n, n);
}

// For any split, the kept variables' reduced information is the inverse of the covariance's block
// (the marginal), and the reduced gradient gives the kept part of the full solution.
TEST(SchurComplement, MarginalOfARandomSpdSystemIsTheInversesBlock) {
  std::mt19937_64 rng(64);
  const int n = 24;
  for (int m : {1, 6, 15, 23}) {
    InformationSystem s{randomSpd(rng, n), Eigen::VectorXd::Random(n)};
    const InformationSystem kept = eliminateLeading(s, m);
    ASSERT_EQ(kept.H.rows(), n - m);
    ASSERT_EQ(kept.g.size(), n - m);
    const Eigen::MatrixXd cov = s.H.inverse();
    EXPECT_LT(relativeError(Eigen::MatrixXd(kept.H.inverse()), cov.bottomRightCorner(n - m, n - m)),
              1e-9)
        << "m " << m;
    const Eigen::VectorXd dx = -s.H.ldlt().solve(s.g);
    EXPECT_LT(relativeError(Eigen::VectorXd(-kept.H.ldlt().solve(kept.g)), dx.tail(n - m)), 1e-9);
    EXPECT_EQ(kept.H, kept.H.transpose());  // symmetrised exactly
  }
  // Eliminating everything leaves an empty system; more than all is an error.
  InformationSystem s{randomSpd(rng, 5), Eigen::VectorXd::Zero(5)};
  EXPECT_EQ(eliminateLeading(s, 5).H.size(), 0);
  // Eliminating nothing returns the system itself (it crashed on the empty block before).
  EXPECT_EQ(eliminateLeading(s, 0).H, s.H);
  EXPECT_THROW(eliminateLeading(s, 6), Error);
  EXPECT_THROW(eliminateLeading(s, -1), Error);
}

// A system with a null direction v (H v = 0: the window's unobservable gauge, here a common shift
// of every variable's first coordinate) keeps v's kept part as a null direction of the reduced
// system, from the dense and from the point-block elimination alike, and factorInformation drops
// exactly that direction: marginalisation makes no gauge observable.
TEST(SchurComplement, NullSpaceIsKept) {
  std::mt19937_64 rng(65);
  std::normal_distribution<double> nd(0.0, 1.0);
  const int dense = 12, points = 6, n = dense + 3 * points;
  // Each row touches three random dense columns and one point's columns, its point's first
  // coordinate set so that row . v = 0 for the shift v = (1, 0, 0, 1, 0, 0, ...).
  Eigen::VectorXd v = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < n; i += 3) v[i] = 1.0;
  std::uniform_int_distribution<int> dc(0, dense - 1);
  std::vector<Eigen::RowVectorXd> rows;
  for (int r = 0; r < 4 * n; ++r) {
    Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(n);
    const int p = dense + 3 * (r % points);
    for (int k = 0; k < 3; ++k) row[dc(rng)] = nd(rng);
    for (int k = 1; k < 3; ++k) row[p + k] = nd(rng);
    row[p] = -row.dot(v);
    rows.push_back(row);
  }
  Eigen::MatrixXd J(static_cast<int>(rows.size()), n);
  for (size_t i = 0; i < rows.size(); ++i) J.row(static_cast<int>(i)) = rows[i];
  ASSERT_LT((J * v).norm(), 1e-12);
  const Eigen::MatrixXd H = J.transpose() * J;
  const Eigen::VectorXd g = J.transpose() * Eigen::VectorXd::Random(J.rows());
  const Eigen::VectorXd v_kept = v.head(dense);
  const double scale = H.norm();
  // Points out (their blocks are invertible: each has 4 n / points rows).
  const InformationSystem sp = eliminatePointBlocks(H.sparseView(), g, dense);
  EXPECT_LT((sp.H * v_kept).norm(), 1e-10 * scale);
  EXPECT_LT(std::abs(sp.g.dot(v_kept)), 1e-10 * scale);  // no gradient along the gauge
  // Then the leading 6 dense variables out as well.
  const InformationSystem sl = eliminateLeading(sp, 6);
  EXPECT_LT((sl.H * v_kept.tail(6)).norm(), 1e-10 * scale);
  // The factorisation drops exactly the null direction.
  Eigen::MatrixXd Jp;
  Eigen::VectorXd r0;
  factorInformation(sp, 1e-10, &Jp, &r0);
  EXPECT_EQ(Jp.rows(), dense - 1);
  EXPECT_LT(relativeError(Eigen::MatrixXd(Jp.transpose() * Jp), sp.H), 1e-9);
  EXPECT_LT((Jp * v_kept).norm(), 1e-8 * std::sqrt(scale));
}

// A point seen along one direction only (its 3x3 block of rank 1): the pseudo-inverse drops the
// unobservable directions, and the result equals the dense formula with H_ll^+ (no NaN).
TEST(SchurComplement, RankDeficientPointBlockUsesThePseudoInverse) {
  std::mt19937_64 rng(66);
  std::normal_distribution<double> nd(0.0, 1.0);
  const int dense = 6, n = dense + 3;
  const Eigen::Vector3d dir(0.3, -0.5, 0.8);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(20, n);
  for (int i = 0; i < J.rows(); ++i) {
    for (int c = 0; c < dense; ++c) J(i, c) = nd(rng);
    J.block<1, 3>(i, dense) = nd(rng) * dir.transpose();  // every row sees the point along dir
  }
  const Eigen::MatrixXd H = J.transpose() * J;
  const Eigen::VectorXd g = J.transpose() * Eigen::VectorXd::Random(J.rows());
  const InformationSystem s = eliminatePointBlocks(H.sparseView(), g, dense);
  ASSERT_TRUE(s.H.allFinite());
  const Eigen::Matrix3d Hll = H.bottomRightCorner(3, 3);
  const Eigen::Matrix3d Hll_pinv = Hll.completeOrthogonalDecomposition().pseudoInverse();
  const Eigen::MatrixXd Hdl = H.topRightCorner(dense, 3);
  const Eigen::MatrixXd ref_H = H.topLeftCorner(dense, dense) - Hdl * Hll_pinv * Hdl.transpose();
  const Eigen::VectorXd ref_g = g.head(dense) - Hdl * Hll_pinv * g.tail(3);
  EXPECT_LT(relativeError(s.H, ref_H), 1e-8);
  EXPECT_LT(relativeError(s.g, ref_g), 1e-8);
}

}  // namespace
}  // namespace quadvio::backend
