#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "imu_dead_reckoning.hpp"
#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/core/trajectory_io.hpp"
#include "quadvio/sim/replay.hpp"
#include "quadvio/sim/scenario.hpp"
#include "test_util.hpp"

using namespace quadvio;
using namespace quadvio::sim;

namespace {

// A smooth analytic flight: circle of radius 1 m at 1.5 m with a vertical bob, yaw along the path.
SE3 analytic(double t) {
  const double w = 0.6;
  const Vec3 p(std::cos(w * t), std::sin(w * t), 1.5 + 0.2 * std::sin(1.3 * t));
  const Quat q = expSO3(Vec3(0.05 * std::sin(t), 0.04 * std::cos(0.7 * t), w * t + M_PI / 2));
  return SE3(q, p);
}

SensorSuiteParams noiseFreeSensors() {
  SensorSuiteParams s =
      loadSensorSuite(std::string(QUADVIO_SOURCE_DIR) + "/config/sensors/book.yaml");
  s.imu.noise = ImuNoiseParams{};
  s.imu.initial_bias_gyro_rad_s.setZero();
  s.imu.initial_bias_accel_m_s2.setZero();
  return s;
}

struct ImuRecorder : SensorSink {
  std::vector<ImuSample> imu;
  std::vector<RangeSample> range;
  void onImu(const ImuSample& s) override { imu.push_back(s); }
  void onRange(const RangeSample& s) override { range.push_back(s); }
};

// Midpoint dead reckoning of the point samples from a start state at the first sample's stamp to
// the last sample's.
SE3 integrate(const std::vector<ImuSample>& imu, const TrueState& s0) {
  const quadvio::test::DeadReckoned d = quadvio::test::deadReckonMidpoint(
      imu, 0, imu.size() - 1, {s0.T_W_B.quaternion(), s0.v_W_m_s, s0.T_W_B.translation()});
  return SE3(d.q_W_B, d.p_W_m);
}

}  // namespace

TEST(TrajectorySpline, FitsASmoothFlightAndItsDerivatives) {
  std::vector<StampedPose> poses;
  for (int k = 0; k <= 400; ++k) poses.push_back({k * 25000000LL, analytic(k * 0.025)});  // 40 Hz
  const TrajectorySpline sp(poses, 0.05);
  double worst_p = 0, worst_q = 0, worst_v = 0;
  for (double t = 1.0; t < 9.0; t += 0.013) {
    const Timestamp tn = fromSeconds(t);
    worst_p = std::max(worst_p, (sp.pose(tn).translation() - analytic(t).translation()).norm());
    worst_q =
        std::max(worst_q, angularDistance(sp.pose(tn).quaternion(), analytic(t).quaternion()));
    const Vec3 v_num = (analytic(t + 1e-5).translation() - analytic(t - 1e-5).translation()) / 2e-5;
    worst_v = std::max(worst_v, (sp.velocityW(tn) - v_num).norm());
  }
  std::printf("[ figures  ] spline fit of a 40 Hz flight: %.3f mm, %.4f deg, %.2f mm/s\n",
              worst_p * 1e3, worst_q * 180 / M_PI, worst_v * 1e3);
  EXPECT_LT(worst_p, 1e-3);
  EXPECT_LT(worst_q * 180 / M_PI, 0.1);  // control rotations are the samples: smoothing error
  EXPECT_LT(worst_v, 0.01);
  // The acceleration is the derivative of the velocity (C2 continuity across knots).
  for (double t = 1.0; t < 2.0; t += 0.0071) {
    const Timestamp tn = fromSeconds(t);
    const Vec3 a_num = (sp.velocityW(tn + 10000) - sp.velocityW(tn - 10000)) / 2e-5;
    EXPECT_LT((sp.accelerationW(tn) - a_num).norm(), 1e-3);
  }
}

TEST(TrajectorySpline, RejectsBadInput) {
  std::vector<StampedPose> few(5);
  EXPECT_THROW(TrajectorySpline(few, 0.05), Error);
  std::vector<StampedPose> back;
  for (int k = 0; k < 20; ++k) back.push_back({k * 10000000LL, SE3()});
  back[7].t_ns = back[6].t_ns;
  EXPECT_THROW(TrajectorySpline(back, 0.05), Error);
}

TEST(Replay, NoiseFreeImuReproducesTheReplayedV1_02Flight) {
  // Point samples dead-reckoned by the midpoint rule: what is left is the rule's own
  // discretisation error on the real motion, second order in the period (measured 0.138 mm at
  // 200 Hz, 0.004 mm at 1000 Hz: 35x; asserted at least 10x).
  const std::string gt =
      quadvio::test::imuGtDataset() + "/mav0/state_groundtruth_estimate0/data.csv";
  QUADVIO_REQUIRE_DATA(gt);
  const auto poses = readTrajectoryFile(gt);
  ASSERT_EQ(poses.size(), 3340u);
  const TrajectorySpline sp(poses, 0.05);
  double dp_at[2] = {0, 0};
  for (int r = 0; r < 2; ++r) {
    SensorSuiteParams s = noiseFreeSensors();
    s.imu.rate_hz = r == 0 ? 200.0 : 1000.0;
    ReplaySimulator rs(sp, s, 1);
    ImuRecorder rec;
    const TrueState s0 = rs.truth();
    while (rs.now() < 10 * kNsPerSecond) rs.step(&rec);
    ASSERT_EQ(rec.imu.size(), static_cast<size_t>(10 * s.imu.rate_hz) + 1);  // 0 .. 10 s
    ASSERT_EQ(rec.imu.back().t_ns, rs.now());
    const SE3 end = integrate(rec.imu, s0);
    const double dp = (end.translation() - rs.truth().T_W_B.translation()).norm();
    const double dq = angularDistance(end.quaternion(), rs.truth().T_W_B.quaternion()) * 180 / M_PI;
    const double moved = (rs.truth().T_W_B.translation() - s0.T_W_B.translation()).norm();
    std::printf(
        "[ figures  ] V1_02 replay, 10 s, moved %.2f m, IMU at %.0f Hz: midpoint dead reckoning "
        "%.3f mm, %.5f deg\n",
        moved, s.imu.rate_hz, dp * 1e3, dq);
    EXPECT_GT(moved, 0.5);
    EXPECT_LT(dp, 1e-3);
    EXPECT_LT(dq, 0.01);
    dp_at[r] = dp;
  }
  EXPECT_LT(dp_at[1], 0.1 * dp_at[0]);
}

TEST(Replay, SynthesisedImuResemblesTheRealOne) {
  // The replayed motion's ideal gyro against the real ADIS16448's (bias removed with the
  // ground truth's estimate): the same motion, so the signals must agree to the real sensor's
  // noise and the spline's smoothing.
  const std::string dir = quadvio::test::imuGtDataset();
  QUADVIO_REQUIRE_DATA(dir);
  const AslDataset ds = AslDataset::open(dir);
  std::vector<StampedPose> poses;
  for (const auto& g : ds.groundTruth()) poses.push_back({g.t_ns, g.T_W_B});
  const TrajectorySpline sp(poses, 0.05);
  // The ideal point sample at the real sample's stamp: the spline's body rate there.
  double sq = 0, sq_sig = 0;
  int n = 0;
  const Vec3 bg = *ds.groundTruth().front().bias_gyro_rad_s;
  const Duration h = fromMicroseconds(100);
  for (const ImuSample& s : ds.imu()) {
    if (s.t_ns < sp.startNs() + kNsPerSecond || s.t_ns + 2 * kNsPerSecond > sp.endNs()) continue;
    const Quat q = sp.pose(s.t_ns).quaternion();
    const Quat qa = sp.pose(s.t_ns - h).quaternion(), qb = sp.pose(s.t_ns + h).quaternion();
    const Vec3 w_B = q.conjugate() * (qa * logSO3(qa.conjugate() * qb)) / toSeconds(2 * h);
    sq += (w_B - (s.gyro_rad_s - bg)).squaredNorm();
    sq_sig += (s.gyro_rad_s - bg).squaredNorm();
    ++n;
  }
  const double rms = std::sqrt(sq / n), sig = std::sqrt(sq_sig / n);
  std::printf(
      "[ figures  ] V1_02: synthesised vs real gyro RMS difference %.4f rad/s (signal RMS %.3f)\n",
      rms, sig);
  ASSERT_GT(n, 5000);
  EXPECT_LT(rms, 0.25 * sig);
}

TEST(Replay, TumAndEurocGroundTruthFilesReplayTheSameFlight) {
  // A `kind: replay` scenario may name a TUM file or an EuRoC ground-truth CSV: the V1_02 flight
  // written as TUM replays as its CSV does (TUM keeps 9 decimals: sub-micrometre differences).
  const std::string csv =
      quadvio::test::imuGtDataset() + "/mav0/state_groundtruth_estimate0/data.csv";
  QUADVIO_REQUIRE_DATA(csv);
  const auto dir = quadvio::test::scratchDir("tum");
  const auto from_csv = readTrajectoryFile(csv);
  writeTum((dir / "v1_02.tum").string(), from_csv);
  const std::string text = quadvio::test::readFile(std::string(QUADVIO_SOURCE_DIR) +
                                                   "/config/scenarios/replay_v1_02.yaml");
  const auto scenarioNaming = [&](const std::string& file, const std::string& name) {
    std::string t = text;
    const size_t a = t.find("trajectory: ");
    t.replace(a, t.find('\n', a) - a, "trajectory: " + file);
    for (const char* key : {"../vehicles/", "../sensors/"}) {
      const size_t p = t.find(key);
      t.replace(p, 3, std::string(QUADVIO_SOURCE_DIR) + "/config/");
    }
    quadvio::test::writeFile(dir / name, t);
    return loadScenario((dir / name).string());
  };
  const Scenario tum = scenarioNaming("v1_02.tum", "tum.yaml");  // relative to the scenario
  const Scenario eu = scenarioNaming(csv, "csv.yaml");
  EXPECT_EQ(tum.kind, "replay");
  EXPECT_EQ(tum.trajectory_file, (dir / "v1_02.tum").string());
  const auto from_tum = readTrajectoryFile(tum.trajectory_file);
  ASSERT_EQ(from_tum.size(), from_csv.size());
  for (size_t i = 0; i < from_tum.size(); ++i) {
    ASSERT_EQ(from_tum[i].t_ns, from_csv[i].t_ns);
    ASSERT_LT((from_tum[i].T_W_B.translation() - from_csv[i].T_W_B.translation()).norm(), 1e-6);
    ASSERT_LT(angularDistance(from_tum[i].T_W_B.quaternion(), from_csv[i].T_W_B.quaternion()),
              1e-6);
  }
  const TrajectorySpline sp_tum(from_tum, tum.knot_spacing_s), sp_csv(from_csv, eu.knot_spacing_s);
  ReplaySimulator a(sp_tum, noiseFreeSensors(), 1), b(sp_csv, noiseFreeSensors(), 1);
  ImuRecorder ra, rb;
  while (a.now() < 5 * kNsPerSecond) {
    a.step(&ra);
    b.step(&rb);
  }
  ASSERT_EQ(ra.imu.size(), 1001u);  // point samples at 0, 5, ..., 5000 ms
  ASSERT_EQ(ra.imu.size(), rb.imu.size());
  double worst_gyro = 0, worst_accel = 0;
  for (size_t i = 0; i < ra.imu.size(); ++i) {
    EXPECT_EQ(ra.imu[i].t_ns, rb.imu[i].t_ns);
    worst_gyro = std::max(worst_gyro, (ra.imu[i].gyro_rad_s - rb.imu[i].gyro_rad_s).norm());
    worst_accel = std::max(worst_accel, (ra.imu[i].accel_m_s2 - rb.imu[i].accel_m_s2).norm());
  }
  std::printf("[ figures  ] V1_02 replayed from TUM vs CSV: IMU differs by %.2e rad/s, %.2e m/s2\n",
              worst_gyro, worst_accel);
  EXPECT_LT(worst_gyro, 1e-3);
  EXPECT_LT(worst_accel, 1e-2);
  EXPECT_LT((a.truth().T_W_B.translation() - b.truth().T_W_B.translation()).norm(), 1e-5);
  // A trajectory file that is neither fails naming the file.
  quadvio::test::writeFile(dir / "bad.tum", "1.0 2.0 three\n");
  const std::string msg =
      quadvio::test::errorOf<Error>([&] { readTrajectoryFile((dir / "bad.tum").string()); });
  EXPECT_NE(msg.find("bad.tum"), std::string::npos) << msg;
}
