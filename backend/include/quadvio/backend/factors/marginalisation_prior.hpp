#pragma once
// The marginalisation prior of the sliding window (docs/backend.md, "Marginalisation"): a linear
// residual r = r0 + J (x [-] x_lin) over full states (pose 6, velocity 3, bias 6 in tangent space,
// pose by boxMinus), J and x_lin held fixed (first-estimate Jacobians: every state keeps the
// linearisation point at which it first entered a prior). Plus the Schur-complement steps that
// build it, as pure functions on Eigen matrices (no Ceres types):
//   eliminatePointBlocks  - landmarks (3x3 blocks, not coupled to each other) out of a sparse
//   system eliminateLeading      - the leading variables (the oldest state) out of a dense system
//   factorInformation     - H, g into J, r0 with J^T J = H and J^T r0 = g (pivoted LDLT)
// Blocks of the cost: (pose [7], vel [3], bias [6]) per state, in the prior's state order.
#include <ceres/cost_function.h>

#include <array>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Sparse>

#include "quadvio/backend/state_layout.hpp"

namespace quadvio::backend {

/// A state's three blocks copied into one array (pose 7, vel 3, bias 6).
using StateValues = std::array<double, kStateAmbientSize>;
StateValues stateValues(const double* pose, const double* vel, const double* bias);

/// The tangent difference x [-] x_lin of one state: (boxMinus of the poses, v - v_lin,
/// b - b_lin); optionally Jr^-1 of the rotation difference (d dx_theta / d theta).
Eigen::Matrix<double, kStateTangentSize, 1> stateMinus(const double* pose, const double* vel,
                                                       const double* bias, const StateValues& lin,
                                                       Mat3* jr_inv = nullptr);

struct MarginalisationPrior {
  std::vector<StateValues> x_lin;  ///< one per state, in the order of J's column blocks
  Eigen::MatrixXd J;               ///< rows x (15 * states)
  Eigen::VectorXd r0;

  int numStates() const { return static_cast<int>(x_lin.size()); }
};

/// r = r0 + J dx, dx = (x_i [-] x_lin_i)_i; with d_r_d_x (rows x 15 n, tangent space) if asked.
/// blocks: pose, vel, bias per state (3 n pointers).
Eigen::VectorXd marginalisationPriorResidual(const MarginalisationPrior& prior,
                                             const std::vector<const double*>& blocks,
                                             Eigen::MatrixXd* d_r_d_x = nullptr);

/// Ceres adapter; the pose Jacobians go through poseMinusJacobian like the other factors.
class MarginalisationPriorFactor final : public ceres::CostFunction {
 public:
  /// Throws quadvio::Error when J's columns are not 15 per state or r0 does not match its rows.
  static MarginalisationPriorFactor* Create(const MarginalisationPrior& prior);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  explicit MarginalisationPriorFactor(const MarginalisationPrior& prior);
  MarginalisationPrior prior_;
};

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
