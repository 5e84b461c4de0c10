#pragma once
// Schur-complement steps of the sliding window's marginalisation and covariance (docs/backend.md,
// "Marginalisation"), pure functions on Eigen matrices (no Ceres types). For a symmetric system
// H dx = -g split into eliminated variables m and kept variables k,
//   H* = H_kk - H_km H_mm^+ H_mk,   g* = g_k - H_km H_mm^+ g_m
// is the information of the kept variables with the others marginalised out (its inverse the
// marginal covariance when H is positive definite; a null direction of H, such as the gauge, stays
// a null direction of H*). H_mm^+ is the pseudo-inverse over the eigenvalues above rel_eps of its
// largest, so an unobservable eliminated direction adds nothing instead of a NaN.
//   eliminatePointBlocks             - landmarks (3x3 blocks, not coupled to each other) out of a
//                                      sparse system
//   eliminatePointBlocksFromJacobian - the same from the row-compressed Jacobian, without H
//   PointBlockAccumulator            - one landmark's rows folded into a dense system
//   eliminateLeading                 - the leading variables (the oldest state) out of a dense
//   system factorInformation                - H, g into J, r0 with J^T J = H and J^T r0 = g
//   (pivoted LDLT)
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Sparse>

namespace quadvio::backend {

/// A dense symmetric system H dx = -g (information and gradient).
struct InformationSystem {
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
};

/// Eliminates the variables after `dense_size` from a sparse symmetric H (both triangles stored),
/// which must be 3x3 point blocks not coupled to each other (no entry between two points):
/// H* = H_dd - sum_l H_dl H_ll^+ H_ld, g* = g_d - sum_l H_dl H_ll^+ g_l (pseudo-inverse over the
/// eigenvalues above rel_eps of the block's largest). Throws quadvio::Error on a coupling between
/// point blocks or a size mismatch.
InformationSystem eliminatePointBlocks(const Eigen::SparseMatrix<double>& H,
                                       const Eigen::VectorXd& g, int dense_size,
                                       double rel_eps = 1e-12);

/// The same from the least-squares Jacobian J (row-compressed: row_start[rows + 1], cols, values)
/// and residual r without forming the sparse H: the rows touching a point are grouped, each
/// point's rows give H_ll, H_dl and their part of H_dd, and the rows touching no point (IMU,
/// prior, ranges) are accumulated by one dense product. Every row may touch one point at most
/// (reprojections); throws quadvio::Error otherwise.
InformationSystem eliminatePointBlocksFromJacobian(int num_cols, const std::vector<int>& row_start,
                                                   const std::vector<int>& cols,
                                                   const std::vector<double>& values,
                                                   const Eigen::VectorXd& r, int dense_size,
                                                   double rel_eps = 1e-12);

/// One point's rows, each on one pose's 6 consecutive tangent columns of a dense system and the
/// point's 3 columns (reprojections): per pose fixed-size 6x6 / 6x3 sums, then the point's Schur
/// complement folded into the dense system block by block. Used by
/// eliminatePointBlocksFromJacobian and by the window's covariance, which feeds it from each
/// residual block's own evaluation.
class PointBlockAccumulator {
 public:
  /// Starts a new point.
  void clear();
  /// Rows J_s (on columns col0..col0+5), J_l (the point) with residuals r.
  template <int Rows>
  void add(int col0, const Eigen::Matrix<double, Rows, 6, Eigen::RowMajor>& J_s,
           const Eigen::Matrix<double, Rows, 3, Eigen::RowMajor>& J_l,
           const Eigen::Matrix<double, Rows, 1>& r) {
    PoseBlock& b = block(col0);
    b.A.noalias() += J_s.transpose() * J_s;
    b.B.noalias() += J_s.transpose() * J_l;
    b.g.noalias() += J_s.transpose() * r;
    Hll_.noalias() += J_l.transpose() * J_l;
    gl_.noalias() += J_l.transpose() * r;
  }
  /// H -= B_a H_ll^+ B_b^T over the point's pose pairs (plus their own A), g likewise
  /// (pseudo-inverse over the eigenvalues above rel_eps of H_ll's largest).
  void eliminateInto(InformationSystem* out, double rel_eps) const;

 private:
  struct PoseBlock {
    int col0;
    Eigen::Matrix<double, 6, 6> A;
    Eigen::Matrix<double, 6, 3> B;
    Eigen::Matrix<double, 6, 1> g;
  };
  PoseBlock& block(int col0);
  std::vector<PoseBlock> blocks_;
  Eigen::Matrix3d Hll_ = Eigen::Matrix3d::Zero();
  Eigen::Vector3d gl_ = Eigen::Vector3d::Zero();
};

/// Eliminates the first m variables of a dense system by the Schur complement with the
/// pseudo-inverse of H_mm (eigenvalues above rel_eps of its largest).
InformationSystem eliminateLeading(const InformationSystem& s, int m, double rel_eps = 1e-12);

/// J, r0 with J^T J = H and J^T r0 = g from a pivoted LDLT of H, keeping the pivots above rel_eps
/// of the largest (directions below, e.g. the gauge, carry no information and are dropped); the
/// eigen-decomposition is the fallback if the LDLT fails.
void factorInformation(const InformationSystem& s, double rel_eps, Eigen::MatrixXd* J,
                       Eigen::VectorXd* r0);

}  // namespace quadvio::backend
