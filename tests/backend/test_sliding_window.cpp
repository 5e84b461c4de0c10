// The sliding-window estimator on simulated streams (sim::ReplaySimulator + sim::FeatureCamera in
// sim::makeIndoorRoom, the book rig and the book sensor suite) and on the real standing recording
// euroc_v1_01_micro (frontend::StereoFrontend). docs/backend.md, "Sliding window".
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <vector>

#include "../frontend/frontend_fixtures.hpp"
#include "quadvio/backend/sliding_window.hpp"
#include "quadvio/calib/rig_io.hpp"
#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/frontend/stereo_frontend.hpp"
#include "quadvio/sim/feature_camera.hpp"
#include "quadvio/sim/replay.hpp"
#include "quadvio/sim/scene.hpp"
#include "quadvio/sim/sensors.hpp"
#include "quadvio/sim/trajectory_spline.hpp"
#include "sliding_window_fixtures.hpp"
#include "test_util.hpp"

namespace quadvio::backend {
namespace {

using namespace test_fixtures;

struct RunResult {
  bool initialised = false;
  double init_time_s = 0.0;
  std::string init_failure;
  double max_pos_err_m = 0.0;  // estimator vs truth (both relative to the start pose)
  double final_pos_err_m = 0.0;
  double max_dead_reckoning_err_m = 0.0;   // IMU alone from the estimator's initial state
  double max_drift_from_first_m = 0.0;     // estimate vs its own first pose
  double max_xy_drift_from_first_m = 0.0;  // the same, horizontal only (the gauge directions)
  double max_height_err_m = 0.0;           // |z estimate - z truth|: with ranges z is measured
  double final_height_err_m = 0.0;
  double yaw_drift_deg = 0.0;
  double max_rot_err_deg = 0.0;
  int frames = 0;
  int standstill_frames = 0;
  int marginalisations = 0;
  double mean_nees_pose = 0.0;
  std::int64_t imu_spikes = 0;  // dropped by the window's gate
};

RunResult runSim(const SimSetup& setup, const std::vector<StampedPose>& poses,
                 const SlidingWindowOptions& options, std::uint64_t seed, int max_features = 150,
                 std::function<void(ImuSample*)> imu_fault = {}) {
  WindowFlight f(setup, poses, seed,
                 setup.featureCamera(setup.sensors.camera.pixel_noise_px, max_features, seed + 100),
                 options);
  f.feeder.imu_fault = std::move(imu_fault);
  RunResult res;
  std::optional<SE3> T_est0, T_true0;
  // Dead reckoning from the estimator's first state with its bias, IMU only.
  std::optional<StateEstimate> dr_start;
  Timestamp last_t = -1;
  double nees_sum = 0.0;
  int nees_n = 0;
  while (!f.replay.done()) {
    f.replay.step(&f.feeder);
    if (!f.est.initialised()) continue;
    StateEstimate e;
    const sim::TrueState* seen = newFrameTruth(f.est, f.feeder, &last_t, &e);
    if (seen == nullptr) continue;
    const sim::TrueState& truth = *seen;
    ++res.frames;
    if (f.est.stats().standstill) ++res.standstill_frames;
    if (!T_est0) {
      T_est0 = e.T_W_B;
      T_true0 = truth.T_W_B;
      res.initialised = true;
      res.init_time_s = toSeconds(e.t_ns);
      dr_start = e;
    }
    // Both relative to their first pose, expressed in the estimator's W (same yaw at the start).
    const SE3 T_rel_est = T_est0->inverse() * e.T_W_B;
    const SE3 T_rel_true = T_true0->inverse() * truth.T_W_B;
    const Vec3 err = T_est0->quaternion() * (T_rel_est.translation() - T_rel_true.translation());
    res.max_pos_err_m = std::max(res.max_pos_err_m, err.norm());
    res.final_pos_err_m = err.norm();
    res.max_rot_err_deg =
        std::max(res.max_rot_err_deg,
                 angularDistance(T_rel_est.quaternion(), T_rel_true.quaternion()) * kRadToDeg);
    res.max_drift_from_first_m = std::max(res.max_drift_from_first_m,
                                          (e.T_W_B.translation() - T_est0->translation()).norm());
    res.max_xy_drift_from_first_m =
        std::max(res.max_xy_drift_from_first_m,
                 (e.T_W_B.translation() - T_est0->translation()).head<2>().norm());
    res.final_height_err_m = std::abs(e.T_W_B.translation().z() - truth.T_W_B.translation().z());
    res.max_height_err_m = std::max(res.max_height_err_m, res.final_height_err_m);
    res.yaw_drift_deg = std::max(res.yaw_drift_deg, yawDriftDeg(*T_est0, e.T_W_B));
    // Dead reckoning over the same span.
    const ImuBias b{dr_start->bias_gyro_rad_s, dr_start->bias_accel_m_s2};
    if (e.t_ns > dr_start->t_ns) {
      const auto pre =
          ImuPreintegration::between(f.feeder.imu, dr_start->t_ns, e.t_ns, options.imu.noise, b);
      const NavState x = pre.predict(dr_start->T_W_B, dr_start->v_W_m_s, b);
      const Vec3 dr_err = T_est0->quaternion() *
                          ((T_est0->inverse() * x.T_W_B).translation() - T_rel_true.translation());
      res.max_dead_reckoning_err_m = std::max(res.max_dead_reckoning_err_m, dr_err.norm());
    }
    // Position NEES against the truth mapped into the estimator's W.
    if (e.covariance) {
      const Mat3 P = e.covariance->topLeftCorner<3, 3>();
      nees_sum += err.dot(P.ldlt().solve(err));
      ++nees_n;
    }
  }
  res.initialised = f.est.initialised();
  res.init_failure = f.est.lastInitialisationFailure();
  res.marginalisations = f.est.stats().num_marginalisations;
  res.mean_nees_pose = nees_n > 0 ? nees_sum / nees_n : 0.0;
  res.imu_spikes = f.est.stats().imu_spikes;
  return res;
}

void print(const char* what, const RunResult& r) {
  std::printf(
      "[sliding window] %s: init at %.3f s, %d frames (%d standstill), %d marginalisations, max "
      "pos err %.4f m (final %.4f), IMU dead reckoning max err %.4f m, max rot err %.3f deg, "
      "drift from first pose %.4f m (horizontal %.4f), height error max %.4f m (final %.4f), yaw "
      "drift %.4f deg, mean position NEES %.2f (3 expected)\n",
      what, r.init_time_s, r.frames, r.standstill_frames, r.marginalisations, r.max_pos_err_m,
      r.final_pos_err_m, r.max_dead_reckoning_err_m, r.max_rot_err_deg, r.max_drift_from_first_m,
      r.max_xy_drift_from_first_m, r.max_height_err_m, r.final_height_err_m, r.yaw_drift_deg,
      r.mean_nees_pose);
}

// A frame with the same 30 features at rest, or shifted by shift_px.
FrameTracks restFrame(Timestamp t_ns, double shift_px = 0.0) {
  FrameTracks f;
  f.t_ns = t_ns;
  for (int i = 0; i < 30; ++i) {
    FeatureTrack ft;
    ft.id = static_cast<std::uint64_t>(i + 1);
    ft.left_px = Eigen::Vector2d(20.0 + 10.0 * i + shift_px, 40.0 + 5.0 * i);
    f.features.push_back(ft);
  }
  return f;
}

TEST(SlidingWindow, InitialisationFailureSaysWhichCheckFailed) {
  const SimSetup setup = makeSimSetup();
  SlidingWindowEstimator est(shippedOptions(), setup.rig);
  int k = 0;
  auto imuUntil = [&](int ms, const Vec3& gyro, double g_m_s2) {
    for (; 5 * k <= ms; ++k) {
      ImuSample s;
      s.t_ns = fromMilliseconds(5 * k);
      s.accel_m_s2 = Vec3(0, 0, g_m_s2);
      s.gyro_rad_s = gyro;
      est.addImu(s);
    }
  };
  auto frames = [&](int from_ms, int to_ms, double px_per_frame) {
    for (int t = from_ms; t <= to_ms; t += 50) {
      est.addTracks(restFrame(fromMilliseconds(t), px_per_frame * t / 50.0));
    }
  };
  // Not initialised, and the failure names `check`.
  auto expectFailure = [&](const std::string& check) {
    EXPECT_FALSE(est.initialised()) << "expected to fail " << check;
    EXPECT_NE(est.lastInitialisationFailure().find(check), std::string::npos)
        << est.lastInitialisationFailure();
  };
  // 0.2 s of IMU only: too short. Then each phase's frames come after the IMU window of the
  // shipped 0.3 s lies inside that phase.
  imuUntil(200, Vec3::Zero(), 9.81);
  frames(0, 200, 0.0);
  expectFailure("initialisation.window_s");
  // A constant rotation at 0.3 rad/s (no vibration: a standard-deviation test would pass it).
  imuUntil(1000, Vec3(0, 0, 0.3), 9.81);
  frames(700, 1000, 0.0);
  expectFailure("initialisation.max_mean_rate_rad_s 0.15");
  // The mean specific force is not g (accelerating).
  imuUntil(1500, Vec3::Zero(), 8.0);
  frames(1200, 1500, 0.0);
  expectFailure("initialisation.max_gravity_error_m_s2");
  // The IMU at rest, but the view moves 1 px per frame.
  imuUntil(2000, Vec3::Zero(), 9.81);
  frames(1700, 2000, 1.0);
  expectFailure("initialisation.max_parallax_px");
  // At rest, still view: initialises at one of the next frames (retries).
  imuUntil(2400, Vec3::Zero(), 9.81);
  frames(2050, 2400, 0.0);
  EXPECT_TRUE(est.initialised()) << est.lastInitialisationFailure();
  EXPECT_EQ(est.frameEstimate().status, StateEstimate::Status::kTracking);
}

TEST(SlidingWindow, TracksASimulatedFlightFarBetterThanDeadReckoning) {
  const SimSetup setup = makeSimSetup();
  const auto poses = makeTrajectory(1.0, 9.0, 1.0);
  SlidingWindowOptions o = shippedOptions();
  const RunResult r = runSim(setup, poses, o, 11);
  print("simulated flight 9 s", r);
  ASSERT_TRUE(r.initialised) << r.init_failure;
  EXPECT_LT(r.init_time_s, 0.6);
  EXPECT_GT(r.marginalisations, 0);
  EXPECT_LT(r.max_pos_err_m, 0.1);
  EXPECT_LT(r.max_pos_err_m, 0.2 * r.max_dead_reckoning_err_m);
  // Includes the start's tilt error: the accelerometer bias (0.03, -0.02, 0.05) m/s^2 is unknown
  // at the static start (about 0.2 deg) and only partly observable later.
  EXPECT_LT(r.max_rot_err_deg, 2.0);
  EXPECT_LT(r.mean_nees_pose, 10.0);
}

// Issue 18: spikes on 1 % of the IMU samples (+5 rad/s or +50 m/s^2 on one axis) wrecked the
// window (600 mm, 17.8 deg on a saved square flight); the gate drops them.
TEST(SlidingWindow, ImuSpikesOnOnePercentOfSamplesAreGated) {
  const SimSetup setup = makeSimSetup();
  const auto poses = makeTrajectory(1.0, 9.0, 1.0);
  const SlidingWindowOptions o = shippedOptions();
  const RunResult clean = runSim(setup, poses, o, 11);
  int injected = 0;
  std::mt19937_64 rng(18);
  const auto spikes = [&](ImuSample* s) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    if (u(rng) >= 0.01) return;
    ++injected;
    const int axis = static_cast<int>(u(rng) * 3.0) % 3;
    if (u(rng) < 0.5) {
      s->gyro_rad_s[axis] += 5.0;
    } else {
      s->accel_m_s2[axis] += 50.0;
    }
  };
  const RunResult gated = runSim(setup, poses, o, 11, 150, spikes);
  SlidingWindowOptions off = o;
  off.imu_gate.enabled = false;
  injected = 0;
  rng.seed(18);
  const RunResult ungated = runSim(setup, poses, off, 11, 150, spikes);
  print("clean", clean);
  print("1 % IMU spikes, gated", gated);
  print("1 % IMU spikes, gate off", ungated);
  std::printf("[sliding window] %d spikes injected, %lld dropped by the gate\n", injected,
              static_cast<long long>(gated.imu_spikes));
  ASSERT_TRUE(gated.initialised) << gated.init_failure;
  EXPECT_EQ(gated.imu_spikes, injected);
  EXPECT_LT(gated.max_pos_err_m, 2.0 * clean.max_pos_err_m);
  EXPECT_LT(gated.max_rot_err_deg, 2.0 * clean.max_rot_err_deg);
  // The fault is real: without the gate the same spikes cost far more.
  EXPECT_GT(ungated.max_pos_err_m, 3.0 * clean.max_pos_err_m);
}

// Issue 18: a 2 s vibration burst beyond the accelerometer's range (60 m/s^2 at 73 Hz clipped at
// 49 m/s^2, config/faults/imu_saturation.yaml): the flagged span's IMU noise is raised to what
// its samples show, so vision carries it.
TEST(SlidingWindow, SaturatedImuSpansAreTrustedOnlyAsFarAsTheirSamplesShow) {
  const SimSetup setup = makeSimSetup();
  const auto poses = makeTrajectory(1.0, 9.0, 1.0);
  const auto burst = [](ImuSample* s) {
    const double t = toSeconds(s->t_ns);
    if (t < 4.0 || t >= 6.0) return;
    for (int a = 0; a < 3; ++a) {
      s->accel_m_s2[a] = std::clamp(
          s->accel_m_s2[a] + 60.0 * std::sin(2.0 * M_PI * 73.0 * t + 2.0 * M_PI * a / 3.0), -49.0,
          49.0);
    }
  };
  const SlidingWindowOptions o = shippedOptions();
  const RunResult clean = runSim(setup, poses, o, 11);
  const RunResult flagged = runSim(setup, poses, o, 11, 150, burst);
  SlidingWindowOptions blind = o;  // no range known: nothing flagged
  blind.imu_gate.accel_range_m_s2 = 0.0;
  blind.imu_gate.gyro_range_rad_s = 0.0;
  const RunResult unflagged = runSim(setup, poses, blind, 11, 150, burst);
  print("clean", clean);
  print("saturation burst, flagged", flagged);
  print("saturation burst, not flagged", unflagged);
  ASSERT_TRUE(flagged.initialised);
  EXPECT_LT(flagged.max_pos_err_m, 0.1);
  EXPECT_LT(flagged.final_pos_err_m, 0.05);
  EXPECT_GT(unflagged.max_pos_err_m, 2.0 * flagged.max_pos_err_m);
}

// Issue 18: through a camera outage the IMU carries the window (degraded) for
// health.max_imu_only_s at most; a longer one loses it, and it restarts from its last state.
struct OutageRun {
  std::map<StateEstimate::Status, int> status_frames;
  double max_err_before_m = 0, max_err_during_m = 0, max_err_after_m = 0, err_at_restart_m = -1;
  double final_err_m = 0;
  int reinitialisations = 0;
  bool all_finite = true;
  std::string reason_seen;     // the first
  bool frozen_reason = false;  // some reason named the frozen camera
};

// Frames in [from_s, to_s) lose their features, or (frozen) repeat the last frame before.
OutageRun runOutage(double from_s, double to_s, double total_s, bool frozen = false) {
  const SimSetup setup = makeSimSetup();
  const auto poses = makeTrajectory(1.0, total_s, 0.5);
  sim::FeatureCameraOptions fo;
  fo.pixel_noise_px = setup.sensors.camera.pixel_noise_px;
  WindowFlight f(setup, poses, 5, sim::FeatureCamera(setup.scene, setup.rig, fo, 105),
                 shippedOptions());
  std::optional<FrameTracks> last_good;
  f.feeder.tracks_fault = [&](FrameTracks* tracks) {
    if (tracks->t_ns < fromSeconds(from_s) || tracks->t_ns >= fromSeconds(to_s)) {
      last_good = *tracks;
    } else if (frozen && last_good) {
      *tracks = FrameTracks{tracks->t_ns, last_good->features};
    } else {
      tracks->features.clear();
    }
  };
  OutageRun r;
  std::optional<SE3> T_est0, T_true0;
  size_t frames_seen = 0;
  while (!f.replay.done()) {
    f.replay.step(&f.feeder);
    if (f.feeder.frames.size() == frames_seen) continue;
    frames_seen = f.feeder.frames.size();
    const StateEstimate e = f.est.estimate();
    if (e.status == StateEstimate::Status::kNotInitialised) continue;
    const sim::TrueState& truth = f.feeder.frames.back();
    ++r.status_frames[e.status];
    if (e.status != StateEstimate::Status::kTracking && r.reason_seen.empty()) {
      r.reason_seen = e.status_reason;
    }
    if (e.status_reason.find("camera frozen") != std::string::npos) r.frozen_reason = true;
    r.all_finite = r.all_finite && allFinite(e);
    if (!T_est0) {
      T_est0 = e.T_W_B;
      T_true0 = truth.T_W_B;
    }
    // Relative to the first poses, as runSim; the estimate is propagated to the newest IMU
    // sample, up to 5 ms after the frame: the truth at the frame is close enough at 0.5 m/s.
    const Vec3 err = T_est0->quaternion() * ((T_est0->inverse() * e.T_W_B).translation() -
                                             (T_true0->inverse() * truth.T_W_B).translation());
    const double t = toSeconds(truth.t_ns);
    double& slot = t < from_s ? r.max_err_before_m
                   : t < to_s ? r.max_err_during_m
                              : r.max_err_after_m;
    slot = std::max(slot, err.norm());
    if (r.err_at_restart_m < 0 && e.status == StateEstimate::Status::kReinitialising) {
      r.err_at_restart_m = err.norm();
    }
    r.final_err_m = err.norm();
  }
  r.reinitialisations = f.est.stats().reinitialisations;
  return r;
}

TEST(SlidingWindow, ACameraOutageIsBridgedByTheImuThenALongOneRestartsTheWindow) {
  // 2 s (the blackout): degraded, bounded, back to tracking.
  OutageRun s = runOutage(4.0, 6.0, 12.0);
  std::printf(
      "[sliding window] 2 s outage: max error before %.4f m, during %.4f m, after %.4f m, "
      "final %.4f m; %d frames degraded; \"%s\"\n",
      s.max_err_before_m, s.max_err_during_m, s.max_err_after_m, s.final_err_m,
      s.status_frames[StateEstimate::Status::kDegraded], s.reason_seen.c_str());
  EXPECT_TRUE(s.all_finite);
  EXPECT_EQ(s.reinitialisations, 0);
  EXPECT_GE(s.status_frames[StateEstimate::Status::kDegraded], 24);  // 26 frames at 13 Hz
  EXPECT_NE(s.reason_seen.find("camera outage"), std::string::npos) << s.reason_seen;
  EXPECT_LT(s.max_err_during_m, 0.2);
  EXPECT_LT(s.final_err_m, 0.05);
  // 8 s: beyond health.max_imu_only_s (5 s): lost, restarted from the last state, tracking again.
  OutageRun l = runOutage(4.0, 12.0, 18.0);
  std::printf(
      "[sliding window] 8 s outage: max error before %.4f m, during %.4f m (%.4f m at the "
      "restart), after %.4f m, final %.4f m; %d frames reinitialising, %d restarts\n",
      l.max_err_before_m, l.max_err_during_m, l.err_at_restart_m, l.max_err_after_m, l.final_err_m,
      l.status_frames[StateEstimate::Status::kReinitialising], l.reinitialisations);
  EXPECT_TRUE(l.all_finite);
  EXPECT_EQ(l.reinitialisations, 1);
  EXPECT_GT(l.status_frames[StateEstimate::Status::kReinitialising], 30);  // ~3 s of 13 Hz
  // After the restart the window tracks again: the error does not keep growing as the IMU
  // alone's does (it keeps what it had, the gauge moved with the drift).
  EXPECT_GT(l.status_frames[StateEstimate::Status::kTracking], 100);
  EXPECT_LT(l.final_err_m, l.max_err_during_m + 0.1);
}

// A frozen camera (the last frame repeated, new stamps) looked like a vehicle at rest to the
// window (270 mm in the hover fault campaign): repeated frames are screened out as an outage.
TEST(SlidingWindow, RepeatedFramesAreTakenForAnOutageNotForRest) {
  OutageRun r = runOutage(4.0, 6.0, 12.0, true);
  std::printf(
      "[sliding window] 2 s frozen camera: max error before %.4f m, during %.4f m, after "
      "%.4f m, final %.4f m; %d frames degraded; \"%s\"\n",
      r.max_err_before_m, r.max_err_during_m, r.max_err_after_m, r.final_err_m,
      r.status_frames[StateEstimate::Status::kDegraded], r.reason_seen.c_str());
  EXPECT_TRUE(r.all_finite);
  EXPECT_GE(r.status_frames[StateEstimate::Status::kDegraded], 24);
  EXPECT_TRUE(r.frozen_reason);
  EXPECT_LT(r.max_err_during_m, 0.2);
  EXPECT_LT(r.final_err_m, 0.05);
}

TEST(SlidingWindow, DriftsLittleAtASimulatedStandstill) {
  const SimSetup setup = makeSimSetup();
  const auto poses = makeTrajectory(1e9, 60.0, 0.0);  // never moves
  SlidingWindowOptions o = shippedOptions();
  o.solver.covariance = false;     // speed; not needed here
  o.standstill.max_range_m = 0.0;  // the rig is held still 1 m above the floor: no airborne gate
  const RunResult r = runSim(setup, poses, o, 12, 100);
  print("simulated standstill 60 s", r);
  ASSERT_TRUE(r.initialised) << r.init_failure;
  EXPECT_GT(r.standstill_frames, r.frames / 2);
  // The targets: 3 mm and 0.1 deg over 60 s. Drift is horizontal: the height is measured
  // by the ranges, and the start's (a median of 6 readings, 2.2 mm high here) is corrected by
  // them, not held (measured: horizontal 0.1 mm, 3-D 3.5 mm, height error final 0.2 mm, max
  // 5.8 mm at 5 s while the first keyframe has only its first second of ranges).
  EXPECT_LT(r.max_xy_drift_from_first_m, 0.003);
  EXPECT_LT(r.final_height_err_m, 0.003);
  EXPECT_LT(r.yaw_drift_deg, 0.1);
}

// The gauge: with IMU, bias random walk and reprojection factors only (no prior), J^T J has
// exactly 4 null directions (global position and yaw); the ultrasonic ranges fix the height: 3.
TEST(SlidingWindow, WindowHessianHasTheGaugeNullSpace) {
  const SimSetup setup = makeSimSetup();
  const auto poses = makeTrajectory(0.6, 4.0, 1.0);
  SlidingWindowOptions o = shippedOptions();
  o.solver.covariance = false;
  o.standstill.zero_velocity = false;
  WindowFlight f(setup, poses, 13, setup.featureCamera(0.5, 60, 113), o);
  f.fly();
  ASSERT_TRUE(f.est.initialised()) << f.est.lastInitialisationFailure();
  ASSERT_GE(f.est.stats().num_states, 5);
  auto countNull = [](const Eigen::MatrixXd& H, const char* what) {
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H);
    const Eigen::VectorXd ev = es.eigenvalues();
    const double top = ev.maxCoeff();
    int n = 0;
    for (int i = 0; i < ev.size(); ++i) n += ev[i] < 1e-15 * top ? 1 : 0;
    std::printf("[sliding window] %s: %d x %d, smallest eigenvalues / largest:", what,
                static_cast<int>(H.rows()), static_cast<int>(H.cols()));
    for (int i = 0; i < std::min<int>(7, ev.size()); ++i) std::printf(" %.2e", ev[i] / top);
    std::printf("\n");
    return n;
  };
  const int n_vi = countNull(f.est.windowHessian({false, false, false}), "visual + inertial");
  const int n_range = countNull(f.est.windowHessian({false, true, false}), "+ ultrasonic");
  const int n_prior = countNull(f.est.windowHessian({true, true, false}), "+ prior");
  EXPECT_EQ(n_vi, 4);
  EXPECT_EQ(n_range, 3);
  EXPECT_EQ(n_prior, 0);
}

// The newest state's covariance (landmarks eliminated block by block from the update's problem)
// equals the newest block of the inverse of the whole window's J^T J (prior, ranges, zero
// velocity, landmarks, all included), computed densely here.
TEST(SlidingWindow, CovarianceIsTheNewestBlockOfTheInverseWindowHessian) {
  const SimSetup setup = makeSimSetup();
  const auto poses = makeTrajectory(0.6, 3.0, 1.0);
  SlidingWindowOptions o = shippedOptions();
  o.window.size = 100;  // nothing marginalised: the window Hessian is the problem's
  WindowFlight f(setup, poses, 14, setup.featureCamera(0.5, 60, 114), o);
  f.fly();
  ASSERT_TRUE(f.est.initialised()) << f.est.lastInitialisationFailure();
  ASSERT_EQ(f.est.stats().num_marginalisations, 0);
  const auto cov = f.est.frameEstimate().covariance;
  ASSERT_TRUE(cov.has_value());
  const Eigen::MatrixXd H = f.est.windowHessian({true, true, true});
  const int n = f.est.stats().num_states;
  ASSERT_GE(n, 3);
  const Eigen::MatrixXd C = H.ldlt().solve(Eigen::MatrixXd::Identity(H.rows(), H.cols()));
  const Eigen::MatrixXd ref = C.block(15 * (n - 1), 15 * (n - 1), 15, 15);
  const double rel = (Eigen::MatrixXd(*cov) - ref).norm() / ref.norm();
  std::printf(
      "[sliding window] covariance vs dense inverse of the %d x %d window Hessian: "
      "relative difference %.2e, position sigma %.4f m\n",
      static_cast<int>(H.rows()), static_cast<int>(H.cols()), rel, std::sqrt((*cov)(0, 0)));
  EXPECT_LT(rel, 1e-3);
}

// The real standing recording: 95 stereo pairs of the MAV on the floor, rotors spinning.
TEST(SlidingWindow, AirborneGateKeepsAHoveringRigOutOfStandstill) {
  // Held still 1 m above the floor, the ultrasonic reads ~1 m: with the shipped 0.3 m gate that is
  // flight, so no frame may be declared at rest (a hovering quad drifts slowly enough to pass the
  // parallax and IMU tests, and the zero-velocity factor then claims rest it does not have).
  const SimSetup setup = makeSimSetup();
  const auto poses = makeTrajectory(1e9, 8.0, 0.0);
  SlidingWindowOptions o = shippedOptions();
  o.solver.covariance = false;
  ASSERT_GT(o.standstill.max_range_m, 0.0);
  const RunResult gated = runSim(setup, poses, o, 12, 100);
  ASSERT_TRUE(gated.initialised) << gated.init_failure;
  EXPECT_EQ(gated.standstill_frames, 0);
  o.standstill.max_range_m = 0.0;
  const RunResult open = runSim(setup, poses, o, 12, 100);
  EXPECT_GT(open.standstill_frames, open.frames / 2);  // the gate is what stopped it
}

TEST(SlidingWindow, StaticStartTakesXYAndYawFromTheGaugeAndHeightFromTheRanges) {
  // Held still 1 m above the floor facing +x; the gauge says (2, -1, 5) m with yaw 30 deg. The
  // first estimate must put the body at the gauge's x, y and yaw, at the ranges' height (not 5 m),
  // with roll and pitch from gravity (true: 0).
  const SimSetup setup = makeSimSetup();
  sim::FeatureCameraOptions fo;
  fo.pixel_noise_px = setup.sensors.camera.pixel_noise_px;
  WindowFlight f(setup, makeTrajectory(1e9, 2.0, 0.0), 5,
                 sim::FeatureCamera(setup.scene, setup.rig, fo, 105), shippedOptions());
  constexpr double kDegToRad = M_PI / 180.0;
  const double yaw0 = 30.0 * kDegToRad;
  f.est.setStartGauge(SE3(Quat(rotationFromRollPitchYaw(0.0, 0.0, yaw0)), Vec3(2.0, -1.0, 5.0)));
  f.fly([&] { return f.est.initialised(); });
  ASSERT_TRUE(f.est.initialised()) << f.est.lastInitialisationFailure();
  const StateEstimate e = f.est.frameEstimate();
  const Vec3 p = e.T_W_B.translation();
  const Vec3 rpy = rollPitchYawFromRotation(e.T_W_B.rotationMatrix());
  EXPECT_NEAR(p.x(), 2.0, 1e-3);
  EXPECT_NEAR(p.y(), -1.0, 1e-3);
  EXPECT_NEAR(p.z(), 1.0, 0.02);  // the ultrasonic's 1 cm noise, median of the window
  EXPECT_NEAR(rpy.z(), yaw0, 1e-3);
  EXPECT_LT(std::abs(rpy.x()) + std::abs(rpy.y()), 0.5 * kDegToRad);
}

// Moving from t = 0 (no rest at all): the static start fails at every frame (the view moves)
// and the moving start (stereo structure + IMU alignment over initialisation.moving_window_s)
// starts the window. The take-off pose is given as the start gauge, as the closed loop does; the
// span starts at the first frame, so the gauge's approximation (span start = take-off) is exact
// here and the estimate is compared with the truth in W directly.
struct MovingStartErr {
  double pos_m = 0.0, roll_pitch_deg = 0.0, yaw_deg = 0.0, vel_m_s = 0.0;
  void maxWith(const MovingStartErr& o) {
    pos_m = std::max(pos_m, o.pos_m);
    roll_pitch_deg = std::max(roll_pitch_deg, o.roll_pitch_deg);
    yaw_deg = std::max(yaw_deg, o.yaw_deg);
    vel_m_s = std::max(vel_m_s, o.vel_m_s);
  }
};

struct MovingStartRun {
  bool initialised = false, moving = false;
  double init_s = 0.0;
  double init_update_ms = 0.0;  // CPU time of the update that initialised (the alignment)
  std::string failure_before;
  MovingStartErr at_init, after, final;  // after: max from 1 s past initialisation
};

MovingStartRun runMovingStart(const SimSetup& setup, const SlidingWindowOptions& o,
                              std::uint64_t seed) {
  WindowFlight f(setup, makeMovingTrajectory(8.0), seed,
                 setup.featureCamera(setup.sensors.camera.pixel_noise_px, 150, seed + 100), o);
  f.est.setStartGauge(f.spline.pose(0));
  auto errorOf = [](const StateEstimate& e, const sim::TrueState& t) {
    MovingStartErr r;
    r.pos_m = (e.T_W_B.translation() - t.T_W_B.translation()).norm();
    const Vec3 up_est = e.T_W_B.quaternion().conjugate() * Vec3::UnitZ();
    const Vec3 up_true = t.T_W_B.quaternion().conjugate() * Vec3::UnitZ();
    r.roll_pitch_deg = std::acos(std::clamp(up_est.dot(up_true), -1.0, 1.0)) * kRadToDeg;
    r.yaw_deg = yawDriftDeg(t.T_W_B, e.T_W_B);
    r.vel_m_s = (e.v_W_m_s - t.v_W_m_s).norm();
    return r;
  };
  MovingStartRun run;
  Timestamp last_t = -1, init_t = 0;
  while (!f.replay.done()) {
    f.replay.step(&f.feeder);
    if (!f.est.initialised()) {
      run.failure_before = f.est.lastInitialisationFailure();
      continue;
    }
    StateEstimate e;
    const sim::TrueState* seen = newFrameTruth(f.est, f.feeder, &last_t, &e);
    if (seen == nullptr) continue;
    const MovingStartErr r = errorOf(e, *seen);
    run.final = r;
    if (!run.initialised) {
      run.initialised = true;
      run.at_init = r;
      init_t = e.t_ns;
      run.init_s = toSeconds(init_t);
      run.init_update_ms = f.est.stats().update_ms;
      continue;
    }
    if (e.t_ns - init_t >= fromSeconds(1.0)) run.after.maxWith(r);
  }
  run.moving = f.est.stats().moving_start;
  const auto& st = f.est.stats();
  std::printf(
      "[sliding window] moving start, seed %d: init at %.3f s (update %.1f ms CPU; |g| before "
      "refinement %.3f m/s^2, "
      "min inliers %d, residual RMS %.2f), %d marginalisations; at init: position %.4f m, "
      "roll/pitch %.3f deg, yaw %.3f deg, velocity %.4f m/s; max from 1 s after init: position "
      "%.4f m, roll/pitch %.3f deg, yaw %.3f deg, velocity %.4f m/s; final: position %.4f m, "
      "roll/pitch %.3f deg, velocity %.4f m/s\n",
      static_cast<int>(seed), run.init_s, run.init_update_ms, st.moving_gravity_norm_m_s2,
      st.moving_min_inliers, st.moving_residual_rms, st.num_marginalisations, run.at_init.pos_m,
      run.at_init.roll_pitch_deg, run.at_init.yaw_deg, run.at_init.vel_m_s, run.after.pos_m,
      run.after.roll_pitch_deg, run.after.yaw_deg, run.after.vel_m_s, run.final.pos_m,
      run.final.roll_pitch_deg, run.final.vel_m_s);
  return run;
}

TEST(SlidingWindow, MovingStartInitialisesAndTracks) {
  const SimSetup setup = makeSimSetup();
  const SlidingWindowOptions o = shippedOptions();
  ASSERT_TRUE(o.initialisation.moving_start);
  MovingStartErr at_init, after;
  double init_s = 0.0;
  for (std::uint64_t seed : {21, 22, 23}) {
    const MovingStartRun r = runMovingStart(setup, o, seed);
    ASSERT_TRUE(r.initialised) << r.failure_before;
    EXPECT_TRUE(r.moving);
    // Before it both starts had failed, each naming its key.
    EXPECT_NE(r.failure_before.find("initialisation.max_parallax_px"), std::string::npos)
        << r.failure_before;
    EXPECT_NE(r.failure_before.find("initialisation: moving start: frames cover"),
              std::string::npos)
        << r.failure_before;
    init_s = std::max(init_s, r.init_s);
    at_init.maxWith(r.at_init);
    after.maxWith(r.after);
  }
  std::printf(
      "[sliding window] moving start, worst of 3: init at %.3f s; at init: position %.4f m, "
      "roll/pitch %.3f deg, yaw %.3f deg, velocity %.4f m/s; from 1 s after: position %.4f m, "
      "roll/pitch %.3f deg, yaw %.3f deg, velocity %.4f m/s\n",
      init_s, at_init.pos_m, at_init.roll_pitch_deg, at_init.yaw_deg, at_init.vel_m_s, after.pos_m,
      after.roll_pitch_deg, after.yaw_deg, after.vel_m_s);
  EXPECT_LT(init_s, o.initialisation.moving_window_s + 0.2);
  EXPECT_LT(at_init.pos_m, 0.05);
  EXPECT_LT(at_init.roll_pitch_deg, 0.6);
  EXPECT_LT(at_init.yaw_deg, 0.5);
  EXPECT_LT(at_init.vel_m_s, 0.08);
  EXPECT_LT(after.pos_m, 0.1);
  EXPECT_LT(after.roll_pitch_deg, 1.0);
  EXPECT_LT(after.yaw_deg, 1.0);
  EXPECT_LT(after.vel_m_s, 0.05);
}

// At rest the static start still wins (it is tried first; the moving start needs
// initialisation.moving_window_s of frames).
TEST(SlidingWindow, StaticStartStillWinsAtRest) {
  const SimSetup setup = makeSimSetup();
  WindowFlight f(setup, makeTrajectory(2.0, 3.0, 1.0), 22,
                 setup.featureCamera(setup.sensors.camera.pixel_noise_px, 150, 122),
                 shippedOptions());
  f.fly([&] { return f.est.initialised(); });
  ASSERT_TRUE(f.est.initialised()) << f.est.lastInitialisationFailure();
  EXPECT_FALSE(f.est.stats().moving_start);
  EXPECT_LT(toSeconds(f.est.initialisationTime()), 0.5);
  EXPECT_TRUE(f.est.lastInitialisationFailure().empty());
}

}  // namespace
}  // namespace quadvio::backend
