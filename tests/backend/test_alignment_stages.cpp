// The stages of the moving start's alignment (alignment/stereo_span.hpp,
// alignment/inertial_alignment.hpp) each on its own, against the ground truth of synthetic data:
// exact rotations and IMU samples (Euler integration is exact for piecewise-constant samples),
// exact velocity / gravity rows, known rigid transforms and a noise-free stereo span.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "quadvio/backend/alignment/inertial_alignment.hpp"
#include "quadvio/backend/alignment/stereo_span.hpp"
#include "quadvio/calib/rig_io.hpp"

namespace quadvio::backend::alignment {
namespace {

ImuNoiseParams someNoise() {
  ImuNoiseParams n;
  n.gyro_noise_density = 1e-3;
  n.gyro_random_walk = 1e-5;
  n.accel_noise_density = 1e-2;
  n.accel_random_walk = 1e-4;
  return n;
}

constexpr Duration kImuStepNs = 5'000'000;  // 200 Hz

// Piecewise-constant rates: gyro_true(t) on each step, measured with `bias` added; frames every
// 100 ms on sample times, q_B0_B the exact product of the steps' rotations.
struct RotatingSpan {
  std::vector<ImuSample> imu;
  std::vector<Timestamp> frame_t_ns;
  std::vector<Quat> q_B0_B;
};

RotatingSpan rotatingSpan(const Vec3& bias, int frames = 15) {
  RotatingSpan s;
  const int steps = 20 * (frames - 1);
  Quat q = Quat::Identity();
  for (int k = 0; k <= steps; ++k) {
    const Timestamp t = k * kImuStepNs;
    const double ts = toSeconds(t);
    const Vec3 w(0.3 * std::sin(2.0 * ts), 0.4 * std::cos(1.5 * ts), 0.2 + 0.1 * ts);
    if (k % 20 == 0) {
      s.frame_t_ns.push_back(t);
      s.q_B0_B.push_back(q);
    }
    s.imu.push_back({t, w + bias, Vec3(0.1, -0.2, 9.81)});
    q = (q * expSO3(w * toSeconds(kImuStepNs))).normalized();
  }
  return s;
}

PreintegrationOptions euler() {
  PreintegrationOptions po;
  po.method = ImuIntegrationMethod::kEuler;
  return po;
}

TEST(AlignmentStages, GyroBiasFromRotationsRecoversTheInjectedBias) {
  const Vec3 bias(0.004, -0.006, 0.003);
  const RotatingSpan s = rotatingSpan(bias);
  const GyroBiasEstimate e = estimateGyroBias(s.frame_t_ns, s.q_B0_B, s.imu, someNoise(), euler());
  ASSERT_TRUE(e.ok) << e.failure;
  EXPECT_LT((e.gyro_rad_s - bias).norm(), 1e-9);
  EXPECT_LT(e.rotation_residual_rms_rad, 1e-10);
  // One pass leaves the linearisation error of dR(b) ~= dR Exp(J b): the passes matter.
  const GyroBiasEstimate one =
      estimateGyroBias(s.frame_t_ns, s.q_B0_B, s.imu, someNoise(), euler(), 1);
  ASSERT_TRUE(one.ok);
  EXPECT_GT((one.gyro_rad_s - bias).norm(), 10.0 * (e.gyro_rad_s - bias).norm());
  // No bias: none found.
  const RotatingSpan z = rotatingSpan(Vec3::Zero());
  const GyroBiasEstimate ez = estimateGyroBias(z.frame_t_ns, z.q_B0_B, z.imu, someNoise(), euler());
  ASSERT_TRUE(ez.ok);
  EXPECT_LT(ez.gyro_rad_s.norm(), 1e-12);
}

TEST(AlignmentStages, GyroBiasFailsWithoutIntegrableImu) {
  RotatingSpan s = rotatingSpan(Vec3::Zero());
  s.imu.resize(s.imu.size() / 2);  // the IMU ends half way
  const GyroBiasEstimate e = estimateGyroBias(s.frame_t_ns, s.q_B0_B, s.imu, someNoise(), euler());
  EXPECT_FALSE(e.ok);
  EXPECT_EQ(e.failure.rfind("preintegration failed: ", 0), 0u) << e.failure;
}

// Truth for the velocity / gravity system: n frames, uneven dt, velocities and gravity in B0.
struct LinearTruth {
  std::vector<Vec3> v;
  Vec3 g;
  std::vector<VelocityGravityRow> rows;
};

LinearTruth exactRows(int n, std::mt19937_64& rng) {
  std::normal_distribution<double> nd(0.0, 1.0);
  std::uniform_real_distribution<double> w(0.5, 2.0);
  LinearTruth t;
  t.g = Quat(Eigen::AngleAxisd(0.17, Vec3(1.0, 0.4, 0.0).normalized())) * Vec3(0.0, 0.0, -9.81);
  for (int k = 0; k < n; ++k) t.v.emplace_back(nd(rng), nd(rng), 0.3 * nd(rng));
  for (int k = 0; k + 1 < n; ++k) {
    VelocityGravityRow r;
    r.dt = 0.08 + 0.01 * k;
    r.rhs_p = t.v[k] * r.dt + 0.5 * t.g * r.dt * r.dt;
    r.rhs_v = t.v[k + 1] - t.v[k] - t.g * r.dt;
    r.inv_sigma_p = w(rng);
    r.inv_sigma_v = w(rng);
    t.rows.push_back(r);
  }
  return t;
}

TEST(AlignmentStages, LinearSolveRecoversVelocitiesAndGravity) {
  std::mt19937_64 rng(71);
  const int n = 10;
  const LinearTruth t = exactRows(n, rng);
  const Eigen::Matrix<double, 3, 2> B = tangentBasis(t.g);
  const LinearSolve free =
      solveVelocitiesAndGravity(t.rows, n, GravityMode::kFree, Vec3::Zero(), B);
  ASSERT_TRUE(free.ok);
  ASSERT_EQ(free.x.size(), 3 * n + 3);
  EXPECT_LT((free.x.tail<3>() - t.g).norm(), 1e-9);
  for (int k = 0; k < n; ++k) EXPECT_LT((free.x.segment<3>(3 * k) - t.v[k]).norm(), 1e-9);
  EXPECT_LT(free.residual_rms, 1e-9);
  // Gravity fixed at the truth: the same velocities; on its tangent plane: no step.
  const LinearSolve fixed = solveVelocitiesAndGravity(t.rows, n, GravityMode::kFixed, t.g, B);
  ASSERT_TRUE(fixed.ok);
  ASSERT_EQ(fixed.x.size(), 3 * n);
  for (int k = 0; k < n; ++k) EXPECT_LT((fixed.x.segment<3>(3 * k) - t.v[k]).norm(), 1e-9);
  const LinearSolve tangent = solveVelocitiesAndGravity(t.rows, n, GravityMode::kTangent, t.g, B);
  ASSERT_TRUE(tangent.ok);
  EXPECT_LT(tangent.x.tail<2>().norm(), 1e-9);
  // Gravity fixed 1 m/s^2 off: the rows no longer fit.
  const LinearSolve off =
      solveVelocitiesAndGravity(t.rows, n, GravityMode::kFixed, t.g + Vec3(1.0, 0.0, 0.0), B);
  ASSERT_TRUE(off.ok);
  EXPECT_GT(off.residual_rms, 1e-3);
  // Two frames: 6 equations for 9 unknowns with gravity free: singular, reported.
  const std::vector<VelocityGravityRow> one(t.rows.begin(), t.rows.begin() + 1);
  EXPECT_FALSE(solveVelocitiesAndGravity(one, 2, GravityMode::kFree, Vec3::Zero(), B).ok);
}

TEST(AlignmentStages, TangentBasisIsOrthonormalAndOrthogonalToGravity) {
  for (const Vec3& g : {Vec3(0.0, 0.0, -9.81), Vec3(0.1, -0.2, 9.7), Vec3(9.81, 0.0, 0.0),
                        Vec3(1.0, 2.0, -3.0), Vec3(0.0, 5.0, 0.5)}) {
    const Eigen::Matrix<double, 3, 2> B = tangentBasis(g);
    EXPECT_LT((B.transpose() * B - Eigen::Matrix2d::Identity()).norm(), 1e-12);
    EXPECT_LT((B.transpose() * g).norm(), 1e-12 * g.norm());
    Mat3 frame;
    frame << B, g.normalized();
    EXPECT_NEAR(frame.determinant(), 1.0, 1e-12);  // right-handed (b, a x b, a)
  }
}

TEST(AlignmentStages, GravityRefinementKeepsTheNormAndFindsTheDirection) {
  std::mt19937_64 rng(72);
  const int n = 10;
  LinearTruth t = exactRows(n, rng);
  // Exact rows: from a start 3 degrees and 2 % off, the truth.
  const Vec3 start = 1.02 * (Quat(Eigen::AngleAxisd(0.05, Vec3::UnitY())) * t.g);
  const std::optional<Vec3> g = refineGravityOnSphere(t.rows, n, start, 9.81);
  ASSERT_TRUE(g);
  EXPECT_NEAR(g->norm(), 9.81, 1e-12);
  EXPECT_LT((*g - t.g).norm(), 1e-8);
  // Noisy rows: the norm still exact, and the result a fixed point of the tangent step (the
  // minimum of the residual on the sphere), which the free solve's direction is not.
  std::normal_distribution<double> nd(0.0, 0.01);
  for (auto& r : t.rows) {
    r.rhs_p += Vec3(nd(rng), nd(rng), nd(rng)) * r.dt;
    r.rhs_v += Vec3(nd(rng), nd(rng), nd(rng));
  }
  const LinearSolve free = solveVelocitiesAndGravity(t.rows, n, GravityMode::kFree, Vec3::Zero(),
                                                     Eigen::Matrix<double, 3, 2>::Zero());
  ASSERT_TRUE(free.ok);
  const std::optional<Vec3> gn = refineGravityOnSphere(t.rows, n, free.x.tail<3>(), 9.81);
  ASSERT_TRUE(gn);
  EXPECT_NEAR(gn->norm(), 9.81, 1e-12);
  const LinearSolve step =
      solveVelocitiesAndGravity(t.rows, n, GravityMode::kTangent, *gn, tangentBasis(*gn));
  ASSERT_TRUE(step.ok);
  EXPECT_LT(step.x.tail<2>().norm(), 1e-9);
  EXPECT_LT(std::acos(gn->normalized().dot(t.g.normalized())), 0.01);  // within ~0.6 deg
}

// Rows from preintegrated IMU data: a body not rotating, with a constant acceleration a in B0
// (the accelerometer reads a - g): the true velocities and gravity satisfy every row, and the
// free solve returns them.
TEST(AlignmentStages, RowsFromPreintegrationFitTheTruth) {
  const Vec3 g = Quat(Eigen::AngleAxisd(0.2, Vec3::UnitX())) * Vec3(0.0, 0.0, -9.81);
  const Vec3 a(0.5, -0.2, 0.3), v0(0.4, 0.1, -0.05);
  std::vector<ImuSample> imu;
  std::vector<Timestamp> t_ns;
  std::vector<SE3> T_B0_B;
  const int n = 8;
  for (int k = 0; k <= 20 * (n - 1); ++k) {
    const Timestamp t = k * kImuStepNs;
    imu.push_back({t, Vec3::Zero(), a - g});
    if (k % 20 == 0) {
      const double ts = toSeconds(t);
      t_ns.push_back(t);
      T_B0_B.emplace_back(Quat::Identity(), v0 * ts + 0.5 * a * ts * ts);
    }
  }
  const std::vector<ImuPreintegration> pre =
      preintegrateFrames(t_ns, imu, someNoise(), ImuBias{}, euler(), true);
  ASSERT_EQ(pre.size(), static_cast<size_t>(n - 1));
  const std::vector<double> zero(n, 0.0);
  const std::vector<VelocityGravityRow> rows = velocityGravityRows(pre, T_B0_B, zero, zero);
  ASSERT_EQ(rows.size(), static_cast<size_t>(n - 1));
  for (int k = 0; k + 1 < n; ++k) {
    const VelocityGravityRow& r = rows[k];
    const Vec3 vi = v0 + a * toSeconds(t_ns[k]), vj = v0 + a * toSeconds(t_ns[k + 1]);
    EXPECT_LT((r.rhs_p - (vi * r.dt + 0.5 * g * r.dt * r.dt)).norm(), 1e-12);
    EXPECT_LT((r.rhs_v - (vj - vi - g * r.dt)).norm(), 1e-12);
    // Weights: the preintegration's position variance and the floor (no vision sigmas here).
    const double var_p = pre[k].covariance().block<3, 3>(6, 6).trace() / 3.0 + 1e-8;
    EXPECT_NEAR(r.inv_sigma_p, 1.0 / std::sqrt(var_p), 1e-9 / std::sqrt(var_p));
  }
  const LinearSolve s = solveVelocitiesAndGravity(rows, n, GravityMode::kFree, Vec3::Zero(),
                                                  Eigen::Matrix<double, 3, 2>::Zero());
  ASSERT_TRUE(s.ok);
  EXPECT_LT((s.x.tail<3>() - g).norm(), 1e-8);
  EXPECT_LT((s.x.head<3>() - v0).norm(), 1e-8);
}

TEST(AlignmentStages, GravityAlignedRotationPutsGravityDownWithYawZero) {
  std::mt19937_64 rng(73);
  std::uniform_real_distribution<double> u(-0.8, 0.8);
  for (int i = 0; i < 20; ++i) {
    const Mat3 R_true = rotationFromRollPitchYaw(u(rng), u(rng), 3.0 * u(rng));
    const Vec3 g_B0 = R_true.transpose() * Vec3(0.0, 0.0, -9.81);
    const Mat3 R = gravityAlignedRotation(g_B0);
    EXPECT_LT((R * g_B0.normalized() - Vec3(0.0, 0.0, -1.0)).norm(), 1e-12);
    EXPECT_NEAR(rollPitchYawFromRotation(R).z(), 0.0, 1e-12);
    // Roll and pitch are the truth's (the yaw is not observable from gravity).
    EXPECT_LT(
        (rollPitchYawFromRotation(R).head<2>() - rollPitchYawFromRotation(R_true).head<2>()).norm(),
        1e-9);
  }
}

TEST(AlignmentStages, PairFitRecoversTheTransformAndRejectsOutliers) {
  std::mt19937_64 rng(74);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const SE3 T(Quat(Eigen::AngleAxisd(0.08, Vec3(0.2, 1.0, 0.1).normalized())),
              Vec3(0.3, -0.1, 0.2));
  std::vector<Vec3> src, dst;
  for (int i = 0; i < 60; ++i) {
    const Vec3 p(2.0 * u(rng), 1.5 * u(rng), 4.0 + u(rng));
    src.push_back(T.inverse() * p);
    dst.push_back(p);
  }
  // 10 outliers, 3 m off (the inlier distance at z <= 5 m is at most 0.05 * 25 = 1.25 m).
  for (int i = 0; i < 60; i += 6) dst[i] += Vec3(3.0, 0.0, 0.0);
  VisualInertialAlignmentOptions o;
  const PairFit fit = fitPairToFirst(src, dst, o, 5);
  EXPECT_EQ(fit.inliers, 50);
  for (int i : fit.inlier_index) EXPECT_NE(i % 6, 0) << i;
  EXPECT_LT((fit.T_C0first_C0k.translation() - T.translation()).norm(), 1e-9);
  EXPECT_LT(logSO3(fit.T_C0first_C0k.quaternion().conjugate() * T.quaternion()).norm(), 1e-9);
  EXPECT_LT(fit.rms_m, 1e-9);
  EXPECT_GT(fit.spread_m, 1.0);
  // Depth-scaled threshold: 5 cm at 1 m and below, z^2 times that beyond.
  EXPECT_DOUBLE_EQ(inlierThreshold(0.05, 0.5), 0.05);
  EXPECT_DOUBLE_EQ(inlierThreshold(0.05, 3.0), 0.45);
  // Too few points: no fit.
  EXPECT_EQ(fitPairToFirst({src[0], src[1]}, {dst[0], dst[1]}, o, 5).inliers, 0);
}

// A noise-free stereo span of 4 frames: the bundle adjustment, started 2 cm and 0.5 degrees off,
// returns the true poses with zero reprojection error.
TEST(AlignmentStages, SpanBundleAdjustmentReturnsTheTruePoses) {
  const calib::StereoRig rig =
      calib::loadStereoRig(std::string(QUADVIO_SOURCE_DIR) + "/config/rigs/book_uEye_stereo.yaml");
  std::mt19937_64 rng(75);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int n = 4;
  std::vector<SE3> truth;
  for (int k = 0; k < n; ++k) {
    truth.emplace_back(Quat(Eigen::AngleAxisd(0.02 * k, Vec3::UnitZ())),
                       Vec3(0.1 * k, 0.02 * k, 0.0));
  }
  const SE3 T_B_C1 = rig.T_B_C1();
  // Points in front of the first frame's left camera.
  std::vector<Vec3> pts_B0;
  for (int i = 0; i < 40; ++i) {
    const Vec3 p_C(1.0 * u(rng), 0.7 * u(rng), 4.0 + u(rng));
    pts_B0.push_back(rig.T_B_C0 * p_C);
  }
  std::vector<FrameTracks> frames(n);
  std::vector<std::map<std::uint64_t, Vec3>> points(n);
  for (int k = 0; k < n; ++k) {
    frames[k].t_ns = k * 77'000'000;
    for (size_t i = 0; i < pts_B0.size(); ++i) {
      const Vec3 p_B = truth[k].inverse() * pts_B0[i];
      const Vec3 p_C0 = rig.T_B_C0.inverse() * p_B, p_C1 = T_B_C1.inverse() * p_B;
      FeatureTrack ft;
      ft.id = i + 1;
      ft.left_px = rig.cam0.project(p_C0);
      ft.right_px = rig.cam1.project(p_C1);
      frames[k].features.push_back(ft);
      points[k][ft.id] = p_C0;
    }
  }
  std::vector<SE3> T_B0_B = truth;
  for (int k = 1; k < n; ++k) {
    T_B0_B[k] = truth[k] * SE3(expSO3(Vec3(0.0, 0.009, 0.0)), Vec3(0.02, -0.01, 0.01));
  }
  const std::vector<std::set<std::uint64_t>> outliers(n);
  VisualInertialAlignmentOptions o;
  const SpanBundleResult r = bundleAdjustSpan(frames, rig, points, outliers, o, &T_B0_B);
  ASSERT_TRUE(r.ok) << r.why;
  for (int k = 0; k < n; ++k) {
    EXPECT_LT((T_B0_B[k].translation() - truth[k].translation()).norm(), 1e-6) << k;
    EXPECT_LT(logSO3(T_B0_B[k].quaternion().conjugate() * truth[k].quaternion()).norm(), 1e-7);
    EXPECT_EQ(r.observations[k], 80);  // 40 points, left and right
    EXPECT_LT(r.rms_px[k], 1e-5);
    EXPECT_GT(r.median_depth_m[k], 3.0);
    EXPECT_LT(r.median_depth_m[k], 5.5);
  }
}

}  // namespace
}  // namespace quadvio::backend::alignment
