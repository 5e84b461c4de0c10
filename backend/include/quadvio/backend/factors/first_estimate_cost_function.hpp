#pragma once
// First-estimate Jacobians (FEJ) for any factor of the window: the residual at the current
// estimate, every Jacobian block at the "first estimate" — the linearisation point that the
// marginalisation prior holds for the states in it, the current value for the other blocks (Huang,
// Mourikis and Roumeliotis, "Observability-based rules for designing consistent EKF SLAM
// estimators", IJRR 29(5), 2010; Li and Mourikis, "High-precision, consistent EKF-based
// visual-inertial odometry", IJRR 32(6), 2013; Leutenegger et al., OKVIS, IJRR 34(3), 2015, §IV-D
// on the linearisation point of the prior; Engel et al., DSO, TPAMI 2018, §II-C, for FEJ in a
// sliding-window optimiser). docs/backend.md, "Marginalisation".
//
// Why it keeps the gauge: every factor r(x_1..x_m) of the window is invariant under a global
// translation and a rotation about gravity g of all its blocks, so at ANY point its Jacobian
// annihilates the gauge generator evaluated at that same point, N(x_1..x_m). When every factor
// (the prior included) sees each state at one and the same point — x_lin for a state in the
// prior, the current estimate otherwise — the stacked Jacobian annihilates one common N, and the
// window's information has the 4-dof null space (x, y, z, yaw) exactly, as the batch's does. With
// the prior at x_lin and the window's own factors at the current estimate, N differs between
// them and the window gains spurious yaw information with every marginalisation.
//
// The wrapped factor's ambient pose Jacobians are taken at x_lin: A_lin with A_lin P(x_lin) = T
// (P = PoseManifold::PlusJacobian, T the tangent Jacobian at x_lin). Ceres multiplies what it gets
// by P(x_cur), so the wrapper hands it T M(x_cur) (M = poseMinusJacobian, M P = I): the tangent
// Jacobian Ceres sees is T, the derivative with respect to the right perturbation at x_lin used
// for the perturbation at x_cur, as in the error-state filters above.
#include <ceres/cost_function.h>
#include <ceres/sized_cost_function.h>

#include <vector>

#include "quadvio/backend/factors/reprojection_factor.hpp"

namespace quadvio::backend {

class FirstEstimateCostFunction final : public ceres::CostFunction {
 public:
  /// One entry per parameter block of `inner`.
  struct Block {
    const double* lin = nullptr;  ///< the first estimate (ambient), nullptr: the current value
    bool is_pose = false;         ///< a PoseManifold block (7 ambient, 6 tangent)
  };
  /// `inner` is not owned and must outlive this; `blocks` matches its parameter blocks.
  FirstEstimateCostFunction(const ceres::CostFunction* inner, std::vector<Block> blocks);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
  /// True when some block has a first estimate (otherwise the wrapper changes nothing).
  bool anyFirstEstimate() const;

 private:
  const ceres::CostFunction* inner_;
  std::vector<Block> blocks_;
};

/// The same for a reprojection whose pose is at its first estimate (the landmark at its estimate),
/// without the generic wrapper's second full evaluation and matrix products: the reprojections
/// are most of the window's residuals (bench_sliding_window: the generic wrapper cost +60 % of
/// the update's CPU time at 10 keyframes / 150 landmarks).
class FirstEstimateReprojection final : public ceres::SizedCostFunction<2, 7, 3> {
 public:
  /// `inner` is not owned and must outlive this; (R_W_B, p_W_B) the pose's first estimate.
  FirstEstimateReprojection(const ReprojectionFactor* inner, const Mat3& R_W_B, const Vec3& p_W_B)
      : inner_(inner), R_W_B_lin_(R_W_B), p_W_B_lin_(p_W_B) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  const ReprojectionFactor* inner_;
  Mat3 R_W_B_lin_;
  Vec3 p_W_B_lin_;
};

}  // namespace quadvio::backend
