#include <gtest/gtest.h>

#include <random>

#include "backend_test_util.hpp"
#include "quadvio/backend/factors/imu_factor.hpp"
#include "quadvio/backend/imu_preintegration.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {
namespace {

using namespace quadvio::test;  // backend_test_util.hpp

constexpr Duration kPeriod200Hz = 5'000'000;

ImuBias someBias() {
  return {Vec3(0.01, -0.02, 0.015), Vec3(0.1, -0.05, 0.08)};
}

/// 200 Hz samples with someBias() and the EuRoC noise along the smooth trajectory over [t0, t1].
std::vector<ImuSample> noisySamples(double t0_s, double t1_s, std::mt19937_64* rng) {
  return simulateImu(SmoothTrajectory(), fromSeconds(t0_s), fromSeconds(t1_s), kPeriod200Hz,
                     someBias(), eurocNoise(), rng);
}

ImuPreintegration preintegrate(const std::vector<ImuSample>& samples, const ImuBias& bias,
                               ImuIntegrationMethod method) {
  PreintegrationOptions o;
  o.method = method;
  ImuPreintegration p(eurocNoise(), bias, o);
  for (const auto& s : samples) p.integrate(s);
  return p;
}

// Errors of the noise-free prediction against the analytic motion over [t0, t0 + T].
struct PredictionError {
  double rot_rad, vel_m_s, pos_m;
};
PredictionError predictionError(ImuIntegrationMethod method, Duration period_ns) {
  const SmoothTrajectory traj;
  const ImuBias bias = someBias();
  const Timestamp t0 = fromSeconds(2.0), t1 = fromSeconds(3.0);
  const auto samples = simulateImu(traj, t0, t1, period_ns, bias, eurocNoise());
  const ImuPreintegration p = preintegrate(samples, bias, method);
  const NavState s = p.predict(traj.pose(toSeconds(t0)), traj.velocity(toSeconds(t0)), bias);
  const double t = toSeconds(t1);
  return {angularDistance(s.T_W_B.quaternion(), traj.pose(t).quaternion()),
          (s.v_W - traj.velocity(t)).norm(), (s.T_W_B.translation() - traj.position(t)).norm()};
}

TEST(ImuPreintegration, MidpointIsSecondOrderAndEulerFirstOrder) {
  const PredictionError mid = predictionError(ImuIntegrationMethod::kMidpoint, kPeriod200Hz);
  const PredictionError mid2 = predictionError(ImuIntegrationMethod::kMidpoint, kPeriod200Hz / 2);
  const PredictionError eul = predictionError(ImuIntegrationMethod::kEuler, kPeriod200Hz);
  const PredictionError eul2 = predictionError(ImuIntegrationMethod::kEuler, kPeriod200Hz / 2);
  // Over 1 s at 200 Hz the midpoint error is far below the EuRoC IMU's 1 s noise (~1.7e-4 rad,
  // 2e-3 m/s, 1e-3 m), Euler's is not.
  EXPECT_LT(mid.rot_rad, 2e-5);
  EXPECT_LT(mid.vel_m_s, 2e-4);
  EXPECT_LT(mid.pos_m, 1e-4);
  // Halving dt: ~4x smaller for the midpoint step, ~2x for Euler.
  EXPECT_GT(mid.vel_m_s / mid2.vel_m_s, 3.5);
  EXPECT_GT(mid.rot_rad / mid2.rot_rad, 3.5);
  EXPECT_NEAR(eul.vel_m_s / eul2.vel_m_s, 2.0, 0.3);
  EXPECT_NEAR(eul.rot_rad / eul2.rot_rad, 2.0, 0.3);
  EXPECT_LT(mid.vel_m_s, 0.1 * eul.vel_m_s);
}

TEST(ImuPreintegration, PredictionHasZeroImuResidual) {
  std::mt19937_64 rng(11);
  const ImuBias lin = someBias();
  const auto samples = noisySamples(1.0, 1.7, &rng);
  for (auto method : {ImuIntegrationMethod::kMidpoint, ImuIntegrationMethod::kEuler}) {
    const ImuPreintegration p = preintegrate(samples, lin, method);
    // A bias away from the linearisation point exercises the first-order correction too.
    const ImuBias b{lin.gyro_rad_s + Vec3(1e-3, -2e-3, 5e-4),
                    lin.accel_m_s2 + Vec3(0.02, 0, -0.01)};
    const SE3 T_i = quadvio::test::randomPose(rng);
    const Vec3 v_i = randomVec3(rng, 2.0);
    const NavState j = p.predict(T_i, v_i, b);
    EXPECT_LT(imuResidual(p, T_i, v_i, b, j.T_W_B, j.v_W).norm(), 1e-12);
  }
}

// The bias Jacobians are the exact derivatives of the discrete recursion: compare with central
// differences of a full re-integration.
TEST(ImuPreintegration, BiasJacobiansMatchCentralDifferences) {
  std::mt19937_64 rng(12);
  const ImuBias lin = someBias();
  const auto samples = noisySamples(0.5, 1.5, &rng);
  for (auto method : {ImuIntegrationMethod::kMidpoint, ImuIntegrationMethod::kEuler}) {
    const ImuPreintegration p0 = preintegrate(samples, lin, method);
    // f(db) = (Log(dR0^T dR(b)), dv(b), dp(b)) for db = (db_g, db_a).
    const auto f = [&](const Eigen::VectorXd& db) {
      ImuPreintegration p = p0;
      p.reintegrate({lin.gyro_rad_s + db.head<3>(), lin.accel_m_s2 + db.tail<3>()});
      Eigen::VectorXd out(9);
      out << logSO3(p0.deltaR().conjugate() * p.deltaR()), p.deltaV(), p.deltaP();
      return out;
    };
    const Eigen::MatrixXd num = quadvio::test::centralDifferences(f, 6, 1e-5);
    Eigen::MatrixXd ana = Eigen::MatrixXd::Zero(9, 6);
    ana.block(0, 0, 3, 3) = p0.dR_dbg();
    ana.block(3, 0, 3, 3) = p0.dv_dbg();
    ana.block(3, 3, 3, 3) = p0.dv_dba();
    ana.block(6, 0, 3, 3) = p0.dp_dbg();
    ana.block(6, 3, 3, 3) = p0.dp_dba();
    for (int r = 0; r < 3; ++r) {
      EXPECT_LT(relativeError(ana.block(3 * r, 0, 3, 6), num.block(3 * r, 0, 3, 6)), 1e-6)
          << "block row " << r << "\nanalytic\n"
          << ana << "\nnumeric\n"
          << num;
    }
  }
}

TEST(ImuPreintegration, FirstOrderCorrectionIsAccurateUpToTheThresholds) {
  std::mt19937_64 rng(13);
  const ImuBias lin = someBias();
  const auto samples = noisySamples(3.0, 4.0, &rng);
  const ImuPreintegration p = preintegrate(samples, lin, ImuIntegrationMethod::kMidpoint);
  const PreintegrationOptions& o = p.options();
  // A bias change at (just under) both thresholds, in a random direction.
  const ImuBias b{
      lin.gyro_rad_s + 0.99 * o.reintegrate_gyro_bias_rad_s * randomVec3(rng, 1).normalized(),
      lin.accel_m_s2 + 0.99 * o.reintegrate_accel_bias_m_s2 * randomVec3(rng, 1).normalized()};
  EXPECT_FALSE(p.needsReintegration(b));
  ImuPreintegration exact = p;
  exact.reintegrate(b);
  // Second-order error of [F(44)] against the 1-sigma noise of the 1 s window.
  const Mat9& C = p.covariance();
  const double e_rot = logSO3(p.correctedDeltaR(b).conjugate() * exact.deltaR()).norm();
  const double e_v = (p.correctedDeltaV(b) - exact.deltaV()).norm();
  const double e_p = (p.correctedDeltaP(b) - exact.deltaP()).norm();
  EXPECT_LT(e_rot, 0.1 * std::sqrt(C(0, 0)));
  EXPECT_LT(e_v, 0.1 * std::sqrt(C(3, 3)));
  EXPECT_LT(e_p, 0.1 * std::sqrt(C(6, 6)));
  RecordProperty("correction_error_rot_rad", std::to_string(e_rot));
  RecordProperty("correction_error_vel_m_s", std::to_string(e_v));
  RecordProperty("correction_error_pos_m", std::to_string(e_p));
  std::printf(
      "first-order correction error at the thresholds over 1 s: rot %.3g rad (sigma %.3g), "
      "vel %.3g m/s (sigma %.3g), pos %.3g m (sigma %.3g)\n",
      e_rot, std::sqrt(C(0, 0)), e_v, std::sqrt(C(3, 3)), e_p, std::sqrt(C(6, 6)));

  const ImuBias far{lin.gyro_rad_s + Vec3(2.0 * o.reintegrate_gyro_bias_rad_s, 0, 0),
                    lin.accel_m_s2};
  EXPECT_TRUE(p.needsReintegration(far));
  const ImuBias far_a{lin.gyro_rad_s,
                      lin.accel_m_s2 + Vec3(0, 0, 2.0 * o.reintegrate_accel_bias_m_s2)};
  EXPECT_TRUE(p.needsReintegration(far_a));
}

TEST(ImuPreintegration, ReintegrationEqualsFreshPreintegration) {
  std::mt19937_64 rng(14);
  const auto samples = noisySamples(0.0, 0.5, &rng);
  const ImuBias b0{}, b1 = someBias();
  ImuPreintegration p = preintegrate(samples, b0, ImuIntegrationMethod::kMidpoint);
  EXPECT_TRUE(p.needsReintegration(b1));
  p.reintegrate(b1);
  EXPECT_FALSE(p.needsReintegration(b1));
  const ImuPreintegration fresh = preintegrate(samples, b1, ImuIntegrationMethod::kMidpoint);
  EXPECT_LT(angularDistance(p.deltaR(), fresh.deltaR()), 1e-15);
  EXPECT_LT((p.deltaV() - fresh.deltaV()).norm(), 1e-15);
  EXPECT_LT((p.deltaP() - fresh.deltaP()).norm(), 1e-15);
  EXPECT_LT((p.covariance() - fresh.covariance()).norm(), 1e-20);
  EXPECT_LT((p.dv_dbg() - fresh.dv_dbg()).norm(), 1e-15);
  EXPECT_DOUBLE_EQ(p.deltaTime_s(), 0.5);
}

TEST(ImuPreintegration, BetweenInterpolatesAtTheEnds) {
  const SmoothTrajectory traj;
  const ImuBias b = someBias();
  const auto samples =
      simulateImu(traj, fromSeconds(0.0), fromSeconds(1.0), kPeriod200Hz, b, eurocNoise());
  // On sample times: the same as integrating those samples.
  const ImuPreintegration on =
      ImuPreintegration::between(samples, samples[10].t_ns, samples[50].t_ns, eurocNoise(), b);
  const std::vector<ImuSample> slice(samples.begin() + 10, samples.begin() + 51);
  const ImuPreintegration ref = preintegrate(slice, b, ImuIntegrationMethod::kMidpoint);
  EXPECT_EQ(on.numSamples(), 41u);
  EXPECT_LT(angularDistance(on.deltaR(), ref.deltaR()), 1e-15);
  EXPECT_LT((on.deltaP() - ref.deltaP()).norm(), 1e-15);
  // Between samples: the interval is exact and the prediction still matches the motion.
  const Timestamp t0 = samples[10].t_ns + 1'234'567, t1 = samples[50].t_ns + 3'000'001;
  const ImuPreintegration mid = ImuPreintegration::between(samples, t0, t1, eurocNoise(), b);
  EXPECT_EQ(mid.startTime(), t0);
  EXPECT_EQ(mid.endTime(), t1);
  EXPECT_DOUBLE_EQ(mid.deltaTime_s(), toSeconds(t1 - t0));
  const NavState s = mid.predict(traj.pose(toSeconds(t0)), traj.velocity(toSeconds(t0)), b);
  EXPECT_LT((s.T_W_B.translation() - traj.position(toSeconds(t1))).norm(), 1e-4);
  EXPECT_LT((s.v_W - traj.velocity(toSeconds(t1))).norm(), 1e-3);

  EXPECT_THROW(ImuPreintegration::between(samples, t1, t0, eurocNoise(), b), Error);
  EXPECT_THROW(ImuPreintegration::between(samples, samples.front().t_ns - 1, t1, eurocNoise(), b),
               Error);
  EXPECT_THROW(ImuPreintegration::between(samples, t0, samples.back().t_ns + 1, eurocNoise(), b),
               Error);
}

TEST(ImuPreintegration, RejectsBadInput) {
  ImuNoiseParams bad = eurocNoise();
  bad.gyro_noise_density = 0.0;
  EXPECT_THROW(ImuPreintegration(bad, ImuBias{}), Error);
  bad = eurocNoise();
  bad.accel_random_walk = std::nan("");
  EXPECT_THROW(ImuPreintegration(bad, ImuBias{}), Error);

  ImuPreintegration p(eurocNoise(), ImuBias{});
  ImuSample s;
  s.t_ns = 100;
  p.integrate(s);
  EXPECT_THROW(p.sqrtInformation(), Error);  // one sample: no interval yet
  EXPECT_THROW(p.integrate(s), Error);       // same time again
  s.t_ns = 200;
  s.accel_m_s2.x() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(p.integrate(s), Error);
}

// Whitened residuals at the true states, over many seeded noisy runs, have unit covariance: the
// propagated covariance [F(62)-(63)] with sigma_d = sigma_c / sqrt(dt) describes the actual
// scatter. 0.5 s windows at 200 Hz with the EuRoC densities.
// `truth_from_motion`: the true states are the analytic motion (tests the whole model, including
// the discretisation); otherwise the noise-free preintegration's prediction (tests the
// covariance propagation alone).
double checkWhitenedCovariance(ImuIntegrationMethod method, bool truth_from_motion) {
  const SmoothTrajectory traj;
  const ImuBias bias = someBias();
  const Timestamp t0 = fromSeconds(4.0), t1 = fromSeconds(4.5);
  const SE3 T_i = traj.pose(toSeconds(t0));
  const Vec3 v_i = traj.velocity(toSeconds(t0));
  SE3 T_j = traj.pose(toSeconds(t1));
  Vec3 v_j = traj.velocity(toSeconds(t1));
  if (!truth_from_motion) {
    const auto clean = simulateImu(traj, t0, t1, kPeriod200Hz, bias, eurocNoise());
    const NavState s = preintegrate(clean, bias, method).predict(T_i, v_i, bias);
    T_j = s.T_W_B;
    v_j = s.v_W;
  }
  std::mt19937_64 rng(2024);
  constexpr int kRuns = 3000;
  Eigen::Matrix<double, 9, 9> second_moment = Eigen::Matrix<double, 9, 9>::Zero();
  double chi2_sum = 0.0;
  for (int run = 0; run < kRuns; ++run) {
    const auto samples = simulateImu(traj, t0, t1, kPeriod200Hz, bias, eurocNoise(), &rng);
    const ImuPreintegration p = preintegrate(samples, bias, method);
    const Vec9 w = p.sqrtInformation() * imuResidual(p, T_i, v_i, bias, T_j, v_j);
    second_moment += w * w.transpose();
    chi2_sum += w.squaredNorm();
  }
  second_moment /= kRuns;
  const double mean_chi2_per_dof = chi2_sum / kRuns / 9.0;
  std::printf("%s, truth from %s: mean chi2 / dof = %.4f over %d runs; max |cov - I| = %.4f\n",
              method == ImuIntegrationMethod::kMidpoint ? "midpoint" : "euler",
              truth_from_motion ? "analytic motion" : "noise-free preintegration",
              mean_chi2_per_dof, kRuns, (second_moment - Mat9::Identity()).cwiseAbs().maxCoeff());
  if (truth_from_motion && method == ImuIntegrationMethod::kEuler) return mean_chi2_per_dof;
  // Standard deviation of the mean chi2 / dof is sqrt(2 / (9 kRuns)) = 0.0086; of each second
  // moment entry about sqrt(1 / kRuns) = 0.018 (diagonal sqrt(2 / kRuns) = 0.026).
  EXPECT_NEAR(mean_chi2_per_dof, 1.0, 0.04);
  EXPECT_LT((second_moment - Mat9::Identity()).cwiseAbs().maxCoeff(), 0.11) << second_moment;
  return mean_chi2_per_dof;
}

TEST(ImuPreintegration, WhitenedResidualsHaveUnitCovarianceMidpoint) {
  checkWhitenedCovariance(ImuIntegrationMethod::kMidpoint, /*truth_from_motion=*/true);
  checkWhitenedCovariance(ImuIntegrationMethod::kMidpoint, /*truth_from_motion=*/false);
}

TEST(ImuPreintegration, WhitenedResidualsHaveUnitCovarianceEuler) {
  checkWhitenedCovariance(ImuIntegrationMethod::kEuler, /*truth_from_motion=*/false);
  // Against the true motion, Euler's O(dt) error at 200 Hz outweighs the EuRoC IMU's noise on this
  // trajectory: the reason the midpoint step is the default (docs/backend.md).
  EXPECT_GT(checkWhitenedCovariance(ImuIntegrationMethod::kEuler, /*truth_from_motion=*/true), 2.0);
}

// Issue 18: a span inside an IMU gap (both ends interpolated from the two samples around it) was
// one midpoint step, whose covariance is singular (dp and dv from the same noise): the window
// threw "covariance is not positive definite" at the first frame in a 0.5 s gap.
TEST(ImuPreintegration, ASpanInsideAnImuGapHasAUsableCovariance) {
  ImuNoiseParams noise;
  noise.gyro_noise_density = 1.7e-4;
  noise.gyro_random_walk = 2e-5;
  noise.accel_noise_density = 2e-3;
  noise.accel_random_walk = 3e-3;
  std::vector<ImuSample> s;
  for (int ms : {0, 5, 10, 510, 515}) {
    ImuSample x;
    x.t_ns = fromMilliseconds(ms);
    x.gyro_rad_s = Vec3(0.0, 0.0, 0.2);
    x.accel_m_s2 = Vec3(0.5, 0.0, 9.81);
    s.push_back(x);
  }
  const auto pre =
      ImuPreintegration::between(s, fromMilliseconds(100), fromMilliseconds(177), noise, ImuBias{});
  EXPECT_NEAR(pre.deltaTime_s(), 0.077, 1e-12);
  Mat9 L;
  ASSERT_NO_THROW(L = pre.sqrtInformation());
  EXPECT_TRUE(L.allFinite());
  // Constant readings: the rotation is the rate times the span whatever the steps.
  EXPECT_NEAR(angularDistance(pre.deltaR(), Quat(Eigen::AngleAxisd(0.2 * 0.077, Vec3::UnitZ()))),
              0.0, 1e-12);
}

}  // namespace
}  // namespace quadvio::backend
