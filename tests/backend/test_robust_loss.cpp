// The robust losses (factors/robust_loss.hpp): values against the closed forms, derivatives
// against central differences, and the Jacobian correction against Ceres' Corrector and the
// second-order form it stands for (Triggs et al. 1999).
#include <ceres/autodiff_cost_function.h>
#include <ceres/problem.h>
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "quadvio/backend/factors/robust_loss.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {
namespace {

double huber(double s, double a) {
  return s <= a * a ? s : 2.0 * a * std::sqrt(s) - a * a;
}
double cauchy(double s, double a) {
  return a * a * std::log1p(s / (a * a));
}

struct Case {
  RobustLoss kind;
  double (*rho)(double, double);
  const char* name;
};
const Case kCases[] = {{RobustLoss::kHuber, huber, "huber"},
                       {RobustLoss::kCauchy, cauchy, "cauchy"}};

TEST(RobustLoss, ValuesEqualTheClosedForms) {
  for (const Case& c : kCases) {
    for (double a : {0.5, 1.0, 2.0}) {
      const std::unique_ptr<ceres::LossFunction> loss(makeRobustLoss(c.kind, a));
      ASSERT_NE(loss, nullptr);
      for (double s : {0.0, 0.01, 0.2, 0.999 * a * a, 1.001 * a * a, 3.0, 100.0, 1e4}) {
        double rho[3];
        loss->Evaluate(s, rho);
        EXPECT_NEAR(rho[0], c.rho(s, a), 1e-12 * (1.0 + s)) << c.name << " a " << a << " s " << s;
      }
    }
  }
  // The two regimes far out: Huber grows like 2 a |e|, Cauchy like a^2 log |e|^2.
  const std::unique_ptr<ceres::LossFunction> h(makeRobustLoss(RobustLoss::kHuber, 1.0));
  const std::unique_ptr<ceres::LossFunction> cy(makeRobustLoss(RobustLoss::kCauchy, 1.0));
  double rho[3];
  h->Evaluate(100.0, rho);
  EXPECT_NEAR(rho[0], 19.0, 1e-12);
  cy->Evaluate(100.0, rho);
  EXPECT_NEAR(rho[0], std::log(101.0), 1e-12);
}

// rho' and rho'' against central differences of rho and rho' (away from Huber's kink at a^2,
// where rho'' jumps).
TEST(RobustLoss, DerivativesMatchNumeric) {
  for (const Case& c : kCases) {
    for (double a : {0.5, 1.0, 2.0}) {
      const std::unique_ptr<ceres::LossFunction> loss(makeRobustLoss(c.kind, a));
      for (double s : {0.05, 0.3 * a * a, 2.0 * a * a, 7.0, 50.0}) {
        const double h = 1e-6 * s;
        double r[3], rp[3], rm[3];
        loss->Evaluate(s, r);
        loss->Evaluate(s + h, rp);
        loss->Evaluate(s - h, rm);
        const double d1 = (rp[0] - rm[0]) / (2.0 * h);
        const double d2 = (rp[1] - rm[1]) / (2.0 * h);
        EXPECT_NEAR(r[1], d1, 1e-6 * (1.0 + std::abs(d1))) << c.name << " a " << a << " s " << s;
        EXPECT_NEAR(r[2], d2, 1e-5 * (1.0 + std::abs(d2))) << c.name << " a " << a << " s " << s;
        // Both losses: rho' in (0, 1], rho'' <= 0 (the correction is then a plain scaling).
        EXPECT_GT(r[1], 0.0);
        EXPECT_LE(r[1], 1.0);
        EXPECT_LE(r[2], 0.0);
      }
    }
  }
}

TEST(RobustLoss, NoneIsNoLossAndABadScaleThrows) {
  EXPECT_EQ(makeRobustLoss(RobustLoss::kNone, 1.0), nullptr);
  EXPECT_EQ(makeRobustLoss(RobustLoss::kNone, 0.0), nullptr);  // the scale is not used
  EXPECT_THROW(makeRobustLoss(RobustLoss::kHuber, 0.0), Error);
  EXPECT_THROW(makeRobustLoss(RobustLoss::kCauchy, -1.0), Error);
  EXPECT_THROW(makeRobustLoss(RobustLoss::kHuber, std::nan("")), Error);
  EXPECT_THROW(makeRobustLoss(RobustLoss::kCauchy, INFINITY), Error);
}

// r = (x0 + 2 x1 - a, x0 x1 - b): a 2-row block whose Jacobian depends on x.
struct TwoRows {
  double a, b;
  template <typename T>
  bool operator()(const T* x, T* r) const {
    r[0] = x[0] + 2.0 * x[1] - a;
    r[1] = x[0] * x[1] - b;
    return true;
  }
};

// correctJacobianForLoss reproduces Ceres' own correction (EvaluateResidualBlock with the loss
// applied) for Huber in both regions, Cauchy, and TolerantLoss, whose rho'' > 0 takes the
// rank-one branch.
TEST(RobustLossCorrection, EqualsCeresCorrector) {
  const std::unique_ptr<ceres::LossFunction> losses[] = {
      std::unique_ptr<ceres::LossFunction>(makeRobustLoss(RobustLoss::kHuber, 1.0)),
      std::unique_ptr<ceres::LossFunction>(makeRobustLoss(RobustLoss::kCauchy, 1.0)),
      std::make_unique<ceres::TolerantLoss>(2.0, 1.0)};
  const double points[][2] = {{0.1, 0.2}, {3.0, -1.0}, {1.5, 2.5}};
  for (const auto& loss : losses) {
    for (const auto& x0 : points) {
      double x[2] = {x0[0], x0[1]};
      ceres::Problem::Options po;
      po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
      ceres::Problem problem(po);
      const auto id = problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<TwoRows, 2, 2>(new TwoRows{0.3, -0.4}), loss.get(), x);
      Eigen::Vector2d e;
      Eigen::Matrix<double, 2, 2, Eigen::RowMajor> J, J_ceres;
      double* jac[1] = {J.data()};
      ASSERT_TRUE(problem.EvaluateResidualBlock(id, false, nullptr, e.data(), jac));
      correctJacobianForLoss<2, 2>(loss.get(), e, &J);
      Eigen::Vector2d e_ceres;
      double* jac_ceres[1] = {J_ceres.data()};
      ASSERT_TRUE(problem.EvaluateResidualBlock(id, true, nullptr, e_ceres.data(), jac_ceres));
      EXPECT_LT((J - J_ceres).norm(), 1e-12 * (1.0 + J_ceres.norm()))
          << "at (" << x[0] << ", " << x[1] << "), |e|^2 " << e.squaredNorm();
    }
  }
  // No loss: unchanged.
  Eigen::Vector2d e(1.0, 2.0);
  Eigen::Matrix<double, 2, 2, Eigen::RowMajor> J;
  J << 1, 2, 3, 4;
  const Eigen::Matrix<double, 2, 2, Eigen::RowMajor> J0 = J;
  correctJacobianForLoss<2, 2>(nullptr, e, &J);
  EXPECT_EQ(J, J0);
}

// What the correction stands for: the corrected J_c^T J_c is the Hessian of rho(|e|^2) / 2 without
// the residuals' second derivatives, J^T (rho' I + 2 rho'' e e^T) J (Triggs et al. 1999, eq. 10),
// with rho', rho'' taken here by central differences of rho (TolerantLoss has rho'' > 0, where
// the square root is real).
TEST(RobustLossCorrection, GivesTheRobustGaussNewtonHessian) {
  const std::unique_ptr<ceres::LossFunction> losses[] = {
      std::unique_ptr<ceres::LossFunction>(makeRobustLoss(RobustLoss::kHuber, 1.0)),
      std::unique_ptr<ceres::LossFunction>(makeRobustLoss(RobustLoss::kCauchy, 0.7)),
      std::make_unique<ceres::TolerantLoss>(2.0, 1.0)};
  Eigen::Matrix<double, 3, 2, Eigen::RowMajor> J0;
  J0 << 1.0, -0.5, 0.3, 2.0, -1.2, 0.4;
  for (const auto& loss : losses) {
    for (const Eigen::Vector3d& e :
         {Eigen::Vector3d(0.2, -0.1, 0.3), Eigen::Vector3d(1.5, 2.0, -0.7),
          Eigen::Vector3d(0.5, 0.4, 0.1)}) {
      const double s = e.squaredNorm(), h = 1e-5 * s;
      double rp[3], rm[3], r0[3];
      loss->Evaluate(s + h, rp);
      loss->Evaluate(s - h, rm);
      loss->Evaluate(s, r0);
      const double d1 = (rp[0] - rm[0]) / (2.0 * h);
      const double d2 = (rp[0] - 2.0 * r0[0] + rm[0]) / (h * h);
      Eigen::Matrix<double, 3, 2, Eigen::RowMajor> J = J0;
      correctJacobianForLoss<3, 2>(loss.get(), e, &J);
      const Eigen::Matrix2d H = J.transpose() * J;
      // Where rho'' <= 0 Ceres drops the rank-one term (a plain scaling by sqrt(rho')).
      const double d2_used = r0[2] > 0.0 ? d2 : 0.0;
      const Eigen::Matrix2d H_ref =
          J0.transpose() * (d1 * Eigen::Matrix3d::Identity() + 2.0 * d2_used * e * e.transpose()) *
          J0;
      EXPECT_LT((H - H_ref).norm(), 1e-4 * (1.0 + H_ref.norm())) << "|e|^2 " << s;
    }
  }
}

}  // namespace
}  // namespace quadvio::backend
