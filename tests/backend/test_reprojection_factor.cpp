#include <ceres/problem.h>
#include <gtest/gtest.h>

#include <random>

#include "backend_test_util.hpp"
#include "quadvio/backend/factors/first_estimate_cost_function.hpp"
#include "quadvio/backend/factors/reprojection_factor.hpp"
#include "quadvio/backend/pose_manifold.hpp"
#include "quadvio/backend/state_layout.hpp"
#include "quadvio/calib/rig_io.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {
namespace {

using quadvio::test::centralDifferences;
using quadvio::test::randomVec3;
using quadvio::test::relativeError;

// A camera with every distortion term set, so the chain rule through distort() is exercised.
calib::PinholeRadtan distortedCamera() {
  calib::PinholeRadtan c;
  c.fx = 460.0;
  c.fy = 455.0;
  c.cx = 367.0;
  c.cy = 248.0;
  c.skew = 0.3;
  c.k1 = -0.28;
  c.k2 = 0.07;
  c.p1 = 2e-4;
  c.p2 = 1.8e-5;
  c.k3 = 0.01;
  c.width = 752;
  c.height = 480;
  return c;
}

SE3 mounting() {
  return SE3(expSO3(Vec3(-1.2, 1.1, -1.2)), Vec3(-0.02, -0.06, 0.01));
}

// A landmark in front of the camera at 1..5 m, seen near the image centre.
Vec3 landmarkInFront(const SE3& T_W_B, const SE3& T_B_C, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double depth = 3.0 + 2.0 * u(rng);
  const Vec3 p_C(0.4 * depth * u(rng), 0.3 * depth * u(rng), depth);
  return T_W_B * (T_B_C * p_C);
}

TEST(ReprojectionFactor, ResidualIsZeroAtTruth) {
  std::mt19937_64 rng(61);
  const auto cam = distortedCamera();
  const SE3 T_B_C = mounting();
  for (int trial = 0; trial < 50; ++trial) {
    const SE3 T_W_B = quadvio::test::randomPose(rng);
    const Vec3 p_W = landmarkInFront(T_W_B, T_B_C, rng);
    const Eigen::Vector2d px = cam.project((T_W_B * T_B_C).inverse() * p_W);
    Eigen::Vector2d r;
    ASSERT_TRUE(reprojectionResidual(cam, T_B_C, T_W_B, p_W, px, &r));
    EXPECT_LT(r.norm(), 1e-9);
  }
  // Behind the camera: no residual.
  const SE3 T_W_B = SE3::Identity();
  const Vec3 behind = T_B_C * Vec3(0.0, 0.0, -2.0);
  Eigen::Vector2d r;
  EXPECT_FALSE(reprojectionResidual(cam, T_B_C, T_W_B, behind, Eigen::Vector2d(1, 1), &r));
}

TEST(ReprojectionFactor, JacobiansMatchCentralDifferencesInTangentSpace) {
  std::mt19937_64 rng(62);
  const auto cam = distortedCamera();
  const SE3 T_B_C = mounting();
  for (int trial = 0; trial < 20; ++trial) {
    const SE3 T_W_B = quadvio::test::randomPose(rng);
    const Vec3 p_W = landmarkInFront(T_W_B, T_B_C, rng);
    const Eigen::Vector2d px =
        cam.project((T_W_B * T_B_C).inverse() * p_W) + Eigen::Vector2d(1.5, -0.7);  // off the truth
    Eigen::Vector2d r;
    ReprojectionJacobians J;
    ASSERT_TRUE(reprojectionResidual(cam, T_B_C, T_W_B, p_W, px, &r, &J));
    const Eigen::MatrixXd num_pose = centralDifferences(
        [&](const Eigen::VectorXd& d) {
          Eigen::Vector2d rr;
          EXPECT_TRUE(reprojectionResidual(cam, T_B_C, boxPlus(T_W_B, d), p_W, px, &rr));
          return Eigen::VectorXd(rr);
        },
        6);
    const Eigen::MatrixXd num_point = centralDifferences(
        [&](const Eigen::VectorXd& d) {
          Eigen::Vector2d rr;
          EXPECT_TRUE(reprojectionResidual(cam, T_B_C, T_W_B, p_W + Vec3(d), px, &rr));
          return Eigen::VectorXd(rr);
        },
        3);
    EXPECT_LT(relativeError(J.d_pose, num_pose), 1e-6) << "trial " << trial;
    EXPECT_LT(relativeError(J.d_point, num_point), 1e-6) << "trial " << trial;
  }
}

TEST(ReprojectionFactor, AdapterJacobiansAgreeWithTangentJacobiansThroughPlusJacobian) {
  std::mt19937_64 rng(63);
  const auto cam = distortedCamera();
  const SE3 T_B_C = mounting();
  const Eigen::Matrix2d S = reprojectionSqrtInformation(0.5);
  for (int trial = 0; trial < 10; ++trial) {
    const SE3 T_W_B = quadvio::test::randomPose(rng);
    const Vec3 p_W = landmarkInFront(T_W_B, T_B_C, rng);
    const Eigen::Vector2d px =
        cam.project((T_W_B * T_B_C).inverse() * p_W) + randomVec3(rng, 2).head<2>();
    std::unique_ptr<ReprojectionFactor> f(ReprojectionFactor::Create(cam, T_B_C, px, S));
    double pose[7];
    poseToBlock(T_W_B, pose);
    double point[3] = {p_W.x(), p_W.y(), p_W.z()};
    const double* params[2] = {pose, point};
    Eigen::Vector2d res;
    Eigen::Matrix<double, 2, 7, Eigen::RowMajor> Ja;
    Eigen::Matrix<double, 2, 3, Eigen::RowMajor> Jp;
    double* jac[2] = {Ja.data(), Jp.data()};
    ASSERT_TRUE(f->Evaluate(params, res.data(), jac));
    Eigen::Vector2d r;
    ReprojectionJacobians J;
    ASSERT_TRUE(reprojectionResidual(cam, T_B_C, T_W_B, p_W, px, &r, &J));
    EXPECT_LT((res - S * r).norm(), 1e-12);
    Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
    PoseManifold().PlusJacobian(pose, P.data());
    EXPECT_LT(relativeError(Ja * P, S * J.d_pose), 1e-12);
    EXPECT_LT(relativeError(Jp, S * J.d_point), 1e-12);
  }
}

// Pixels with 0.5 px Gaussian noise through the book rig: whitened residuals at the truth have
// unit covariance (chi-square per dof near 1, covariance near I).
TEST(ReprojectionFactor, WhitenedResidualsHaveUnitCovariance) {
  const auto rig =
      calib::loadStereoRig(std::string(QUADVIO_SOURCE_DIR) + "/config/rigs/book_uEye_stereo.yaml");
  const double sigma_px = 0.5;
  const Eigen::Matrix2d S = reprojectionSqrtInformation(sigma_px);
  std::mt19937_64 rng(64);
  std::normal_distribution<double> n01(0.0, 1.0);
  const int n = 20000;
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  double chi2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const SE3 T_W_B = quadvio::test::randomPose(rng);
    const SE3 T_B_C = (i % 2 == 0) ? rig.T_B_C0 : rig.T_B_C1();
    const auto& cam = (i % 2 == 0) ? rig.cam0 : rig.cam1;
    const Vec3 p_W = landmarkInFront(T_W_B, T_B_C, rng);
    const Eigen::Vector2d px = cam.project((T_W_B * T_B_C).inverse() * p_W) +
                               sigma_px * Eigen::Vector2d(n01(rng), n01(rng));
    std::unique_ptr<ReprojectionFactor> f(ReprojectionFactor::Create(cam, T_B_C, px, S));
    double pose[7];
    poseToBlock(T_W_B, pose);
    double point[3] = {p_W.x(), p_W.y(), p_W.z()};
    const double* params[2] = {pose, point};
    Eigen::Vector2d w;
    ASSERT_TRUE(f->Evaluate(params, w.data(), nullptr));
    mean += w / n;
    cov += w * w.transpose() / n;
    chi2 += w.squaredNorm() / 2.0 / n;
  }
  // chi2/dof of 2n samples: standard deviation sqrt(2 / (2n)) = 0.007.
  EXPECT_NEAR(chi2, 1.0, 0.03);
  EXPECT_LT((cov - Eigen::Matrix2d::Identity()).cwiseAbs().maxCoeff(), 0.05);
  EXPECT_LT(mean.cwiseAbs().maxCoeff(), 0.03);
}

TEST(ReprojectionFactor, RejectsBadInputs) {
  EXPECT_THROW(reprojectionSqrtInformation(0.0), Error);
  EXPECT_THROW(reprojectionSqrtInformation(-1.0), Error);
  const auto cam = distortedCamera();
  EXPECT_THROW(ReprojectionFactor::Create(cam, SE3(), Eigen::Vector2d(NAN, 1.0),
                                          Eigen::Matrix2d::Identity()),
               Error);
}

}  // namespace
}  // namespace quadvio::backend

namespace quadvio::backend {
namespace {

// The reprojection's own first-estimate path equals the generic wrapper around the factor: the
// residual at the estimate, the Jacobians at the pose's first estimate (the same ambient arrays).
TEST(ReprojectionFactor, FirstEstimatePathEqualsTheGenericWrapper) {
  std::mt19937_64 rng(64);
  const auto cam = distortedCamera();
  const SE3 T_B_C = mounting();
  const Eigen::Matrix2d S = reprojectionSqrtInformation(0.5);
  for (int trial = 0; trial < 10; ++trial) {
    const SE3 T_lin = quadvio::test::randomPose(rng);
    const SE3 T_cur = T_lin * SE3(expSO3(randomVec3(rng, 0.02)), randomVec3(rng, 0.02));
    const Vec3 p_W = landmarkInFront(T_lin, T_B_C, rng);
    const Eigen::Vector2d px = cam.project((T_cur * T_B_C).inverse() * p_W);
    std::unique_ptr<ReprojectionFactor> f(ReprojectionFactor::Create(cam, T_B_C, px, S));
    double lin[7], cur[7];
    poseToBlock(T_lin, lin);
    poseToBlock(T_cur, cur);
    const FirstEstimateCostFunction generic(f.get(), {{lin, true}, {nullptr, false}});
    const FirstEstimateReprojection own(f.get(), T_lin.rotationMatrix(), T_lin.translation());
    double point[3] = {p_W.x(), p_W.y(), p_W.z()};
    const double* params[2] = {cur, point};
    Eigen::Vector2d r_g, r_o;
    Eigen::Matrix<double, 2, 7, Eigen::RowMajor> A_g, A_o;
    Eigen::Matrix<double, 2, 3, Eigen::RowMajor> B_g, B_o;
    double* jg[2] = {A_g.data(), B_g.data()};
    double* jo[2] = {A_o.data(), B_o.data()};
    ASSERT_TRUE(generic.Evaluate(params, r_g.data(), jg));
    ASSERT_TRUE(own.Evaluate(params, r_o.data(), jo));
    EXPECT_LT((r_g - r_o).norm(), 1e-12 * (1.0 + r_g.norm())) << "trial " << trial;
    EXPECT_LT((A_g - A_o).norm(), 1e-10 * A_g.norm()) << "trial " << trial;
    EXPECT_LT((B_g - B_o).norm(), 1e-10 * B_g.norm()) << "trial " << trial;
  }
}

}  // namespace
}  // namespace quadvio::backend
