#pragma once
// Robust losses of the window's factors (docs/backend.md): which of Ceres' losses a factor's
// whitened residual goes through, and Ceres' own Jacobian correction for code that evaluates a
// factor itself (the window's marginalisation and covariance). A loss rho acts on s = |e|^2:
//   Huber(a):  rho(s) = s for s <= a^2, 2 a sqrt(s) - a^2 beyond (quadratic core, linear tails);
//   Cauchy(a): rho(s) = a^2 log(1 + s / a^2).
// Ceres' HuberLoss / CauchyLoss implement them; the scale a is in standard deviations of the
// whitened residual.
#include <ceres/loss_function.h>

#include <cmath>

#include <Eigen/Core>

namespace quadvio::backend {

enum class RobustLoss { kNone, kHuber, kCauchy };

/// The robust loss the options ask for (nullptr for kNone); the caller (ceres::Problem) owns it.
ceres::LossFunction* makeRobustLoss(RobustLoss loss, double scale);

/// Ceres' correction of a residual block's Jacobian for a robust loss (Triggs et al., "Bundle
/// adjustment - a modern synthesis", 1999, as ceres::internal::Corrector does), for code that
/// evaluates a factor itself: J <- sqrt(rho') (I - alpha e e^T / |e|^2) J with
/// alpha = 1 - sqrt(1 + 2 |e|^2 rho'' / rho'), a plain scaling where rho'' <= 0 (Huber, Cauchy).
/// `e` is the uncorrected whitened residual; nullptr `loss` leaves J unchanged.
template <int Rows, int Cols>
void correctJacobianForLoss(const ceres::LossFunction* loss,
                            const Eigen::Matrix<double, Rows, 1>& e,
                            Eigen::Matrix<double, Rows, Cols, Eigen::RowMajor>* J) {
  if (loss == nullptr) return;
  const double sq = e.squaredNorm();
  double rho[3];
  loss->Evaluate(sq, rho);
  const double sqrt_rho1 = std::sqrt(rho[1]);
  if (sq == 0.0 || rho[2] <= 0.0) {
    *J *= sqrt_rho1;
    return;
  }
  const double alpha = 1.0 - std::sqrt(1.0 + 2.0 * sq * rho[2] / rho[1]);
  const Eigen::Matrix<double, 1, Cols> eTJ = e.transpose() * *J;
  *J = sqrt_rho1 * (*J - (alpha / sq) * e * eTJ);
}

}  // namespace quadvio::backend
