#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "backend_test_util.hpp"
#include "quadvio/backend/factors/bias_random_walk_factor.hpp"
#include "quadvio/backend/factors/zero_velocity_factor.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {
namespace {

using namespace quadvio::test;  // backend_test_util.hpp

TEST(BiasRandomWalkFactor, ZeroAtEqualBiasesAndJacobiansMatchCentralDifferences) {
  std::mt19937_64 rng(31);
  const ImuBias b_i{randomVec3(rng, 0.01), randomVec3(rng, 0.1)};
  const ImuBias b_j{b_i.gyro_rad_s + randomVec3(rng, 1e-3), b_i.accel_m_s2 + randomVec3(rng, 1e-2)};
  EXPECT_LT(biasRandomWalkResidual(b_i, b_i).norm(), 1e-300);
  Mat6 d_i, d_j;
  biasRandomWalkResidual(b_i, b_j, &d_i, &d_j);
  const auto plus = [](const ImuBias& b, const Eigen::VectorXd& d) {
    return ImuBias{b.gyro_rad_s + d.head<3>(), b.accel_m_s2 + d.tail<3>()};
  };
  const auto num_i = quadvio::test::centralDifferences(
      [&](const Eigen::VectorXd& d) {
        return Eigen::VectorXd(biasRandomWalkResidual(plus(b_i, d), b_j));
      },
      6);
  const auto num_j = quadvio::test::centralDifferences(
      [&](const Eigen::VectorXd& d) {
        return Eigen::VectorXd(biasRandomWalkResidual(b_i, plus(b_j, d)));
      },
      6);
  EXPECT_LT(relativeError(d_i, num_i), 1e-6);
  EXPECT_LT(relativeError(d_j, num_j), 1e-6);

  // The adapter whitens with the sqrt-information it was given.
  const Mat6 S = biasRandomWalkSqrtInformation(eurocNoise(), 0.25);
  std::unique_ptr<BiasRandomWalkFactor> f(BiasRandomWalkFactor::Create(S));
  double bi[6], bj[6];
  biasToBlock(b_i, bi);
  biasToBlock(b_j, bj);
  const double* params[2] = {bi, bj};
  Vec6 r;
  Eigen::Matrix<double, 6, 6, Eigen::RowMajor> J0, J1;
  double* jac[2] = {J0.data(), J1.data()};
  ASSERT_TRUE(f->Evaluate(params, r.data(), jac));
  EXPECT_LT((r - S * biasRandomWalkResidual(b_i, b_j)).norm(), 1e-12);
  EXPECT_LT((Eigen::MatrixXd(J0) + S).norm(), 1e-12);
  EXPECT_LT((Eigen::MatrixXd(J1) - S).norm(), 1e-12);
}

// A bias simulated as the discrete random walk of a 200 Hz IMU (steps of sigma_c sqrt(dt)) over
// 0.5 s: the whitened change between the ends has unit covariance.
TEST(BiasRandomWalkFactor, WhitenedResidualsOfSimulatedWalksHaveUnitCovariance) {
  std::mt19937_64 rng(32);
  std::normal_distribution<double> n01(0.0, 1.0);
  const ImuNoiseParams noise = eurocNoise();
  constexpr double kDt = 0.005;
  constexpr int kSteps = 100;
  constexpr int kRuns = 4000;
  const Mat6 S = biasRandomWalkSqrtInformation(noise, kDt * kSteps);
  Mat6 second = Mat6::Zero();
  for (int run = 0; run < kRuns; ++run) {
    ImuBias b_i{randomVec3(rng, 0.01), randomVec3(rng, 0.1)};
    ImuBias b = b_i;
    for (int k = 0; k < kSteps; ++k) {
      for (int a = 0; a < 3; ++a) {
        b.gyro_rad_s[a] += noise.gyro_random_walk * std::sqrt(kDt) * n01(rng);
        b.accel_m_s2[a] += noise.accel_random_walk * std::sqrt(kDt) * n01(rng);
      }
    }
    const Vec6 w = S * biasRandomWalkResidual(b_i, b);
    second += w * w.transpose();
  }
  second /= kRuns;
  EXPECT_NEAR(second.trace() / 6.0, 1.0, 0.04);
  EXPECT_LT((second - Mat6::Identity()).cwiseAbs().maxCoeff(), 0.1) << second;
}

TEST(BiasRandomWalkFactor, RejectsBadInput) {
  EXPECT_THROW(biasRandomWalkSqrtInformation(eurocNoise(), 0.0), Error);
  ImuNoiseParams n = eurocNoise();
  n.gyro_random_walk = -1.0;
  EXPECT_THROW(biasRandomWalkSqrtInformation(n, 0.1), Error);
  Mat6 S = Mat6::Identity();
  S(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(BiasRandomWalkFactor::Create(S), Error);
}

TEST(ZeroVelocityFactor, ResidualJacobianAndWhitening) {
  std::mt19937_64 rng(33);
  std::normal_distribution<double> n01(0.0, 1.0);
  EXPECT_LT(zeroVelocityResidual(Vec3::Zero()).norm(), 1e-300);
  Mat3 d;
  const Vec3 v = randomVec3(rng, 0.1);
  zeroVelocityResidual(v, &d);
  const auto num = quadvio::test::centralDifferences(
      [&](const Eigen::VectorXd& dv) { return Eigen::VectorXd(zeroVelocityResidual(v + dv)); }, 3);
  EXPECT_LT(relativeError(d, num), 1e-6);

  constexpr double kSigma = 0.003;
  std::unique_ptr<ZeroVelocityFactor> f(ZeroVelocityFactor::Create(kSigma));
  Mat3 second = Mat3::Zero();
  constexpr int kRuns = 10000;
  for (int run = 0; run < kRuns; ++run) {
    Vec3 v_rest(kSigma * n01(rng), kSigma * n01(rng), kSigma * n01(rng));
    const double* params[1] = {v_rest.data()};
    Vec3 r;
    ASSERT_TRUE(f->Evaluate(params, r.data(), nullptr));
    second += r * r.transpose();
  }
  second /= kRuns;
  EXPECT_LT((second - Mat3::Identity()).cwiseAbs().maxCoeff(), 0.05) << second;

  EXPECT_THROW(ZeroVelocityFactor::Create(0.0), Error);
  EXPECT_THROW(ZeroVelocityFactor::Create(Mat3::Constant(std::nan(""))), Error);
}

}  // namespace
}  // namespace quadvio::backend
