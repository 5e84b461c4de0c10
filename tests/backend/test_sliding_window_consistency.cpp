// Consistency and accuracy of the sliding window on simulated flights (feature mode): the average
// NEES of position, attitude and velocity over 20 seeds against the 95 % chi-square bounds, and
// the window against the full batch (nothing marginalised) and without the ultrasonic factor.
// docs/backend.md, "Consistency" and "Full batch".
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <random>

#include "quadvio/backend/sliding_window.hpp"
#include "sliding_window_fixtures.hpp"

namespace quadvio::backend {
namespace {

using namespace test_fixtures;

// Chi-square quantile by Wilson-Hilferty (accurate to < 0.5 % for k >= 20).
double chi2Quantile(double k, double z) {
  const double a = 2.0 / (9.0 * k);
  return k * std::pow(1.0 - a + z * std::sqrt(a), 3);
}

// Per frame after initialisation: errors against the truth, NEES of each 3-block (and of the
// attitude's tilt and yaw parts), and errors for ATE.
struct FlightErrors {
  std::vector<double> nees_pos, nees_att, nees_vel;  // per frame
  std::vector<double> nees_tilt, nees_yaw;           // attitude marginals about W's axes
  double sq_pos = 0.0, sq_z = 0.0;                   // sums of squared errors
  int frames = 0;
  int marginalisations = 0;
  double ateRmse() const { return frames > 0 ? std::sqrt(sq_pos / frames) : 0.0; }
  double zRmse() const { return frames > 0 ? std::sqrt(sq_z / frames) : 0.0; }
};

// The yaw-and-position part of a pose (the gauge of visual-inertial odometry).
SE3 yawPosition(const SE3& T) {
  const Vec3 rpy = rollPitchYawFromRotation(T.rotationMatrix());
  return SE3(rotationFromRollPitchYaw(0.0, 0.0, rpy.z()), T.translation());
}

// How a run's start relates to the truth.
enum class Start {
  // The gauge (x, y, yaw; z without ranges) aligned at the first estimate, the configured
  // biases: for ATE.
  kAligned,
  // Monte Carlo (Bar-Shalom): the start error is drawn from the estimator's start prior. The
  // accelerometer bias, initialised at 0, is drawn from N(0, sigma_accel_bias^2); the gauge is
  // given by setStartGauge as the truth's start moved by N(0, sigma_position^2) and
  // N(0, sigma_yaw^2), and no alignment follows. The gyro bias is measured at the start (mean
  // rate), so its truth stays the configured one: the start error is the mean's, a draw from the
  // start prior, whose gyro-bias sigma is that mean's standard error (Initialiser::startSigmas).
  kDrawnFromPrior,
};

// `dump`, if given, gets one line per frame with a covariance: seed, frame, t (s), the yaw error
// about z_W (rad) and its variance, the gyro bias error about z_B (rad/s) and its variance (the
// per-seed figures of docs/results/yaw_consistency.md).
FlightErrors fly(const SimSetup& setup, const std::vector<StampedPose>& poses,
                 const SlidingWindowOptions& o, std::uint64_t seed, int max_features,
                 Start start = Start::kAligned, std::FILE* dump = nullptr) {
  sim::SensorSuiteParams sensors = setup.sensors;
  std::optional<SE3> gauge;
  if (start == Start::kDrawnFromPrior) {
    std::mt19937_64 rng(sim::sensorSeed(seed, "start_prior"));
    std::normal_distribution<double> n01(0.0, 1.0);
    auto draw3 = [&](double sigma) {
      const double a = n01(rng), b = n01(rng), c = n01(rng);  // fixed evaluation order
      return Vec3(sigma * a, sigma * b, sigma * c);
    };
    sensors.imu.initial_bias_accel_m_s2 = draw3(o.initialisation.sigma_accel_bias_m_s2);
    const Vec3 dp = draw3(o.initialisation.sigma_position_m);
    const Quat dyaw(rotationFromRollPitchYaw(0.0, 0.0, o.initialisation.sigma_yaw_rad * n01(rng)));
    const SE3& T0 = poses.front().T_W_B;  // at rest until the static start
    gauge = SE3(dyaw * T0.quaternion(), T0.translation() + dp);
  }
  const sim::TrajectorySpline spline(poses, 0.05);
  sim::ReplaySimulator replay(spline, sensors, seed);
  sim::FeatureCamera camera =
      setup.featureCamera(setup.sensors.camera.pixel_noise_px, max_features, seed + 100);
  SlidingWindowEstimator est(o, setup.rig);
  Feeder feeder(&est, &camera);
  FlightErrors out;
  std::optional<SE3> T_align;  // maps the truth's W into the estimator's
  if (gauge) {
    est.setStartGauge(*gauge);
    T_align = SE3();  // W is the truth's: the drawn gauge error counts
  }
  Timestamp last_t = -1;
  size_t next_truth = 0;
  while (!replay.done()) {
    replay.step(&feeder);
    if (!est.initialised()) continue;
    const StateEstimate e = est.frameEstimate();
    if (e.t_ns == last_t) continue;
    last_t = e.t_ns;
    while (next_truth < feeder.frames.size() && feeder.frames[next_truth].t_ns < e.t_ns) {
      ++next_truth;
    }
    if (next_truth >= feeder.frames.size() || feeder.frames[next_truth].t_ns != e.t_ns) continue;
    const sim::TrueState& truth = feeder.frames[next_truth];
    if (!T_align) {
      T_align = yawPosition(e.T_W_B) * yawPosition(truth.T_W_B).inverse();
      // With ranges the height above the floor is measured, not a gauge: z stays the truth's (the
      // start's height error counts, and a correction of it by later ranges is no error).
      if (o.ultrasonic.enabled) {
        Vec3 t = T_align->translation();
        t.z() = 0.0;
        T_align = SE3(T_align->quaternion(), t);
      }
    }
    const SE3 T_true = *T_align * truth.T_W_B;
    const Vec3 v_true = T_align->quaternion() * truth.v_W_m_s;
    const Vec3 e_p = T_true.translation() - e.T_W_B.translation();
    // Attitude error in the pose tangent (right perturbation in B): R_true = R_est Exp(e_th).
    const Vec3 e_th = logSO3(e.T_W_B.quaternion().conjugate() * T_true.quaternion());
    const Vec3 e_v = v_true - e.v_W_m_s;
    ++out.frames;
    out.sq_pos += e_p.squaredNorm();
    out.sq_z += e_p.z() * e_p.z();
    if (e.covariance) {
      const auto& P = *e.covariance;
      out.nees_pos.push_back(e_p.dot(P.block<3, 3>(0, 0).ldlt().solve(e_p)));
      out.nees_att.push_back(e_th.dot(P.block<3, 3>(3, 3).ldlt().solve(e_th)));
      out.nees_vel.push_back(e_v.dot(P.block<3, 3>(6, 6).ldlt().solve(e_v)));
      // Tilt (about x_W, y_W) and yaw (about z_W): the prior's axes, observable and gauge.
      const Mat3 R = e.T_W_B.rotationMatrix();
      const Vec3 e_W = R * e_th;
      const Mat3 P_W = R * P.block<3, 3>(3, 3) * R.transpose();
      const Eigen::Vector2d e_xy = e_W.head<2>();
      out.nees_tilt.push_back(e_xy.dot(P_W.topLeftCorner<2, 2>().ldlt().solve(e_xy)));
      out.nees_yaw.push_back(e_W.z() * e_W.z() / P_W(2, 2));
      if (dump != nullptr) {
        const double e_bg = replay.groundTruth().bias_gyro_rad_s.z() - e.bias_gyro_rad_s.z();
        std::fprintf(dump, "%llu %d %.3f %.6e %.6e %.6e %.6e\n",
                     static_cast<unsigned long long>(seed), out.frames - 1, toSeconds(e.t_ns),
                     e_W.z(), P_W(2, 2), e_bg, P(11, 11));
      }
    }
  }
  out.marginalisations = est.stats().num_marginalisations;
  return out;
}

// 20 seeds of an 8 s flight (1 s at rest, then the excursion), 100 features per frame.
TEST(SlidingWindowConsistency, AverageNeesOverTwentySeeds) {
  const SimSetup setup = makeSimSetup();
  const auto poses = makeTrajectory(1.0, 8.0, 1.0);
  const SlidingWindowOptions o = shippedOptions();
  constexpr int kSeeds = 20;
  std::vector<FlightErrors> runs;
  std::FILE* dump = std::getenv("SW_DUMP") ? std::fopen(std::getenv("SW_DUMP"), "w") : nullptr;
  for (int s = 0; s < kSeeds; ++s) {
    runs.push_back(fly(setup, poses, o, 1000 + 7 * s, 100, Start::kDrawnFromPrior, dump));
  }
  if (dump != nullptr) std::fclose(dump);
  size_t frames = runs.front().nees_pos.size();
  for (const auto& r : runs) frames = std::min(frames, r.nees_pos.size());
  ASSERT_GT(frames, 50u);
  // The 95 % two-sided bounds of the average over N runs of a d-dof NEES: chi2(d N) / N.
  auto bound = [&](double dof, double z) { return chi2Quantile(dof * kSeeds, z) / kSeeds; };
  const double lo = bound(3.0, -1.959964), hi = bound(3.0, 1.959964);
  struct Summary {
    double mean;    // of the per-frame 20-seed averages
    double inside;  // fraction of the frames whose 20-seed average is inside the 95 % bounds
  };
  auto summary = [&](const char* what, std::vector<double> FlightErrors::*field, double dof) {
    const double lo_d = bound(dof, -1.959964), hi_d = bound(dof, 1.959964);
    double total = 0.0;
    int inside = 0;
    for (size_t k = 0; k < frames; ++k) {
      double avg = 0.0;
      for (const auto& r : runs) avg += (r.*field)[k];
      avg /= kSeeds;
      total += avg;
      inside += avg >= lo_d && avg <= hi_d ? 1 : 0;
      if (std::getenv("SW_TRACE") && k % 4 == 0)
        std::printf("TRACE %s k %zu avg %.2f\n", what, k, avg);
    }
    const double mean = total / static_cast<double>(frames);
    std::printf(
        "[sliding window] NEES %s over %d seeds x %zu frames: mean %.2f (%.0f expected, 95 %% "
        "bounds of a %d-seed average [%.2f, %.2f]), frames whose %d-seed average is inside: "
        "%.0f %%\n",
        what, kSeeds, frames, mean, dof, kSeeds, lo_d, hi_d, kSeeds,
        100.0 * inside / static_cast<double>(frames));
    return Summary{mean, inside / static_cast<double>(frames)};
  };
  const double pos = summary("position", &FlightErrors::nees_pos, 3.0).mean;
  const double att = summary("attitude", &FlightErrors::nees_att, 3.0).mean;
  const double vel = summary("velocity", &FlightErrors::nees_vel, 3.0).mean;
  const double tilt = summary("attitude tilt", &FlightErrors::nees_tilt, 2.0).mean;
  const Summary yaw_summary = summary("attitude yaw", &FlightErrors::nees_yaw, 1.0);
  const double yaw = yaw_summary.mean;
  int marg = 0;
  for (const auto& r : runs) marg += r.marginalisations;
  std::printf("[sliding window] %d marginalisations over the 20 runs\n", marg);
  EXPECT_GT(marg, 0);
  // All inside the 95 % bounds (docs/backend.md "Consistency"). With the start error drawn from
  // the prior; when the gauge was aligned at the first estimate and the accelerometer bias was the
  // configured 0.3 sigma for every seed, attitude was 1.98 (tilt 1.17, yaw 0.81), under-confident.
  EXPECT_GT(att, lo);
  EXPECT_LT(att, hi);
  EXPECT_GT(tilt, bound(2.0, -1.959964));
  EXPECT_LT(tilt, bound(2.0, 1.959964));
  EXPECT_GT(yaw, bound(1.0, -1.959964));
  EXPECT_LT(yaw, bound(1.0, 1.959964));
  // Yaw frame by frame (issues 15 and 23): 45 % of the frames inside while the static start's
  // gyro-bias prior was the configured 0.005 rad/s instead of the measured mean rate's standard
  // error (under-confident mid-flight, over-confident at the end); 100 % measured since.
  EXPECT_GE(yaw_summary.inside, 0.8);
  EXPECT_GT(vel, lo);
  EXPECT_LT(vel, hi);
  EXPECT_GT(pos, lo);
  EXPECT_LT(pos, hi);
}

// The full batch keeps every keyframe; the window marginalises. Both on the same streams (3
// seeds), plus the window without the ultrasonic factor (the ablation of issue 6).
TEST(SlidingWindowConsistency, WindowComesWithinTwentyPercentOfTheFullBatch) {
  const SimSetup setup = makeSimSetup();
  const auto poses = makeTrajectory(1.0, 10.0, 1.0);
  const SlidingWindowOptions window = shippedOptions();
  SlidingWindowOptions batch = window;
  batch.window.full_batch = true;
  batch.window.max_landmarks = 0;  // every landmark of the run: the best the data allow
  batch.solver.covariance = false;
  SlidingWindowOptions no_range = window;
  no_range.ultrasonic.enabled = false;
  no_range.solver.covariance = false;
  double ate_w = 0, ate_b = 0, z_w = 0, z_nr = 0;
  for (std::uint64_t seed : {21, 22, 23}) {
    const FlightErrors w = fly(setup, poses, window, seed, 100);
    const FlightErrors b = fly(setup, poses, batch, seed, 100);
    const FlightErrors nr = fly(setup, poses, no_range, seed, 100);
    std::printf(
        "[sliding window] seed %d: ATE window %.4f m (%d marginalisations), full batch %.4f m "
        "(%d); z rmse window %.4f m, without ultrasonic %.4f m\n",
        static_cast<int>(seed), w.ateRmse(), w.marginalisations, b.ateRmse(), b.marginalisations,
        w.zRmse(), nr.zRmse());
    EXPECT_GT(w.marginalisations, 0);
    EXPECT_EQ(b.marginalisations, 0);
    ate_w += w.ateRmse();
    ate_b += b.ateRmse();
    z_w += w.zRmse();
    z_nr += nr.zRmse();
  }
  std::printf(
      "[sliding window] 3 seeds: mean ATE window %.4f m, full batch %.4f m (ratio %.2f); mean z "
      "rmse window %.4f m, without ultrasonic %.4f m\n",
      ate_w / 3, ate_b / 3, ate_w / ate_b, z_w / 3, z_nr / 3);
  EXPECT_LT(ate_w, 1.2 * ate_b);  // the 1.2x
  // The ultrasonic ablation (issue 6): the height above the floor with ranges against the height
  // relative to the start without (its gauge, given exact by the alignment). Measured 2.6 mm
  // against 5.0 mm (docs/backend.md, "Full batch").
  EXPECT_LT(z_w, z_nr);
}

}  // namespace
}  // namespace quadvio::backend
