#pragma once
// The marginalisation prior of the sliding window (docs/backend.md, "Marginalisation"): a linear
// residual r = r0 + J (x [-] x_lin) over full states (pose 6, velocity 3, bias 6 in tangent space,
// pose by boxMinus), J and x_lin held fixed (first-estimate Jacobians: every state keeps the
// linearisation point at which it first entered a prior). The Schur-complement steps that build
// it are in schur_complement.hpp (included here).
// Blocks of the cost: (pose [7], vel [3], bias [6]) per state, in the prior's state order.
#include <ceres/cost_function.h>

#include <array>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Sparse>

#include "quadvio/backend/schur_complement.hpp"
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

}  // namespace quadvio::backend
