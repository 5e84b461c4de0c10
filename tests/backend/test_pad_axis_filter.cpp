// The pad estimator's per-axis Kalman step (pad/pad_axis_filter.hpp): the prediction against the
// closed-form motion, Q against the numerically integrated continuous noise, the update against
// the textbook Kalman update, and the gate.
#include <gtest/gtest.h>

#include <cmath>

#include "quadvio/backend/pad/pad_axis_filter.hpp"

namespace quadvio::backend {
namespace {

TEST(PadAxisFilter, PredictionFollowsTheConstantAccelerationMotion) {
  PadAxisState ax;
  ax.initialised = true;
  const double p0 = 0.4, v0 = -0.3, b = 0.05, a = 0.7;  // measured a; true acceleration a - b
  ax.x = Eigen::Vector3d(p0, v0, b);
  const double dt = 0.005;
  const Eigen::Matrix3d F = padAxisTransition(dt);
  const Eigen::Matrix3d Q = padAxisProcessNoise(dt, 0.3, 0.01);
  for (int k = 0; k < 400; ++k) predictPadAxis(F, Q, dt, a, &ax);
  const double t = 400 * dt;
  EXPECT_NEAR(ax.x[0], p0 + v0 * t + 0.5 * (a - b) * t * t, 1e-12);
  EXPECT_NEAR(ax.x[1], v0 + (a - b) * t, 1e-12);
  EXPECT_EQ(ax.x[2], b);
  // The covariance grows and stays symmetric.
  EXPECT_GT(ax.P(0, 0), 0.0);
  EXPECT_LT((ax.P - ax.P.transpose()).norm(), 1e-15);
}

// Q's (p, v) block is q_a times the integral of Phi(s) e_v e_v^T Phi(s)^T over the step
// (Simpson's rule here), and the bias walk adds q_b dt on b_a alone.
TEST(PadAxisFilter, ProcessNoiseIsTheIntegratedAccelerationNoise) {
  const double dt = 0.02, sa = 0.3, sb = 0.01;
  const Eigen::Matrix3d Q = padAxisProcessNoise(dt, sa, sb);
  const int n = 1000;
  Eigen::Matrix3d I = Eigen::Matrix3d::Zero();
  for (int i = 0; i <= n; ++i) {
    const double s = dt * i / n;
    const double w = (i == 0 || i == n) ? 1.0 : (i % 2 == 1 ? 4.0 : 2.0);
    const Eigen::Vector3d g = padAxisTransition(s).col(1);  // how a velocity kick at dt - s moves
    I += w * g * g.transpose();
  }
  I *= sa * sa * dt / (3.0 * n);
  EXPECT_LT((Q.topLeftCorner<2, 2>() - I.topLeftCorner<2, 2>()).norm(), 1e-12 * I.norm());
  EXPECT_DOUBLE_EQ(Q(2, 2), sb * sb * dt);
  EXPECT_EQ(Q(0, 2), 0.0);
  EXPECT_EQ(Q(1, 2), 0.0);
  EXPECT_EQ(Q, Q.transpose());
}

PadAxisState someAxis() {
  PadAxisState ax;
  ax.initialised = true;
  ax.x = Eigen::Vector3d(1.0, 0.2, -0.03);
  Eigen::Matrix3d A;
  A << 0.3, 0.1, 0.0, 0.05, 0.2, 0.02, 0.01, 0.0, 0.1;
  ax.P = A * A.transpose() + 0.01 * Eigen::Matrix3d::Identity();
  return ax;
}

TEST(PadAxisFilter, UpdateEqualsTheKalmanUpdate) {
  for (int k : {0, 1}) {
    PadAxisState ax = someAxis();
    const PadAxisState before = ax;
    const double z = before.x[k] + 0.05, var = 0.02;
    ASSERT_TRUE(updatePadAxis(k, z, var, 0.0, false, &ax));
    Eigen::RowVector3d H = Eigen::RowVector3d::Zero();
    H[k] = 1.0;
    const double S = (H * before.P * H.transpose())(0, 0) + var;
    const Eigen::Vector3d K = before.P * H.transpose() / S;
    const Eigen::Vector3d x_ref = before.x + K * (z - before.x[k]);
    const Eigen::Matrix3d P_ref = (Eigen::Matrix3d::Identity() - K * H) * before.P;
    EXPECT_LT((ax.x - x_ref).norm(), 1e-14);
    EXPECT_LT((ax.P - P_ref).norm(), 1e-14);
    EXPECT_LT((ax.P - ax.P.transpose()).norm(), 1e-16);
    EXPECT_LT(ax.P(k, k), before.P(k, k));
  }
}

TEST(PadAxisFilter, GateRejectsFarInnovationsUnlessForced) {
  PadAxisState ax = someAxis();
  const PadAxisState before = ax;
  const double var = 0.01, S = ax.P(0, 0) + var;
  const double far = 3.1 * std::sqrt(S), near = 2.9 * std::sqrt(S);
  EXPECT_FALSE(updatePadAxis(0, ax.x[0] + far, var, 3.0, false, &ax));
  EXPECT_EQ(ax.x, before.x);
  EXPECT_EQ(ax.P, before.P);
  EXPECT_TRUE(updatePadAxis(0, ax.x[0] + near, var, 3.0, false, &ax));
  ax = before;
  EXPECT_TRUE(updatePadAxis(0, ax.x[0] + far, var, 3.0, true, &ax));  // forced
  ax = before;
  EXPECT_TRUE(updatePadAxis(0, ax.x[0] + 100.0, var, 0.0, false, &ax));  // no gate
}

}  // namespace
}  // namespace quadvio::backend
