// The landing-pad estimator (backend/pad) against ground truth: a smooth synthetic flight with the
// sensors of config/sensors/book.yaml and noisy pad / flow results as the frontend delivers them.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "quadvio/backend/pad/pad_estimator.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {
namespace {

constexpr double kG = 9.81;
const std::string kConfigDir = std::string(QUADVIO_SOURCE_DIR) + "/config/estimators/";

struct Truth {
  Vec3 p, v, a;
  Quat q;
  Vec3 omega_B;
};

// Hover-like motion over the pad: slow sinusoids in position and attitude, yaw 5 deg (§6.1.6).
Truth truthAt(double t) {
  const auto rot = [](double s) {
    return rotationFromRollPitchYaw(0.03 * std::sin(0.9 * s), 0.025 * std::cos(0.7 * s),
                                    5.0 * M_PI / 180.0 + 0.05 * std::sin(0.2 * s));
  };
  Truth x;
  x.p = Vec3(0.2 * std::sin(0.5 * t), 0.15 * std::cos(0.4 * t), 1.5 + 0.1 * std::sin(0.3 * t));
  x.v = Vec3(0.1 * std::cos(0.5 * t), -0.06 * std::sin(0.4 * t), 0.03 * std::cos(0.3 * t));
  x.a = Vec3(-0.05 * std::sin(0.5 * t), -0.024 * std::cos(0.4 * t), -0.009 * std::sin(0.3 * t));
  const Mat3 R = rot(t);
  x.q = Quat(R);
  const double h = 1e-5;
  const Eigen::AngleAxisd d(R.transpose() * rot(t + h));
  x.omega_B = d.axis() * d.angle() / h;
  return x;
}

PadGeometry bookGeometry() {
  PadGeometry g;
  g.T_W_P = SE3(Quat(Eigen::AngleAxisd(0.1, Vec3::UnitZ())), Vec3(0.02, -0.03, 0.002));
  g.T_B_C = SE3(Quat(rotationFromRollPitchYaw(M_PI, 0.0, -M_PI / 2)), Vec3(0.0, 0.0, -0.08));
  return g;
}

struct Noise {
  double pad_m = 0.01;
  double flow_m_s = 0.03;
  double range_m = 0.01;
  double accel_m_s2 = 0.03;
  Vec3 accel_bias = Vec3(0.03, -0.02, 0.05);
};

struct Errors {
  double p_rmse_xy = 0, v_rmse_xy = 0, z_rmse = 0;
  double nees = 0;  // kalman: mean over samples and axes x, y of the (p, v) NEES
  int n = 0;
  bool all_finite = true;
  StateEstimate::Status last_status = StateEstimate::Status::kNotInitialised;
};

// Feeds the estimator [0, t_end) at the sensors' rates, in time order; the pad is unseen
// in [gap_from, gap_to). Errors are taken at each pad frame after t = 5 s.
Errors fly(PadEstimator& est, const PadGeometry& g, double t_end, const Noise& n,
           double gap_from = 1e9, double gap_to = 1e9, int seed = 1,
           std::vector<std::pair<double, StateEstimate::Status>>* statuses = nullptr,
           std::vector<std::array<double, 3>>* xy_error_and_std = nullptr) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> N(0.0, 1.0);
  Errors e;
  const Timestamp dt = fromMilliseconds(1);
  for (Timestamp t = 0; t < fromSeconds(t_end); t += dt) {
    const double ts = toSeconds(t);
    const Truth x = truthAt(ts);
    const std::int64_t ms = t / fromMilliseconds(1);
    if (ms % 10 == 0) est.addAttitude({t, x.q, x.omega_B});
    if (ms % 5 == 0) {
      ImuSample s;
      s.t_ns = t;
      s.gyro_rad_s = x.omega_B;
      s.accel_m_s2 = x.q.conjugate() * (x.a + Vec3(0, 0, kG)) + n.accel_bias +
                     n.accel_m_s2 * Vec3(N(rng), N(rng), N(rng));
      est.addImu(s);
    }
    if (ms % 50 == 0) {
      const Vec3 t_B_U(0, 0, -0.05);
      const Vec3 d = x.q * Vec3(0, 0, -1);
      const double range = -(x.p + x.q * t_B_U).z() / d.z() + n.range_m * N(rng);
      est.addRange({t, range, true});
    }
    if (ms % 67 == 0) {
      const Vec3 p_W_C = x.p + x.q * g.T_B_C.translation();
      const Quat q_W_C = x.q * g.T_B_C.quaternion();
      const SE3 T_P_C = g.T_W_P.inverse() * SE3(q_W_C, p_W_C);
      FlowMeasurement f;
      f.t_ns = t;
      f.dt_ns = fromMilliseconds(67);
      f.status = VisionStatus::kOk;
      const Vec3 v_C = q_W_C.conjugate() * (x.v + x.q * x.omega_B.cross(g.T_B_C.translation()));
      const double depth = (p_W_C.z() - g.T_W_P.translation().z());
      f.v_C_m_s = v_C + n.flow_m_s * Vec3(N(rng), N(rng), N(rng));
      f.pseudo_speed_C_1_s = *f.v_C_m_s / depth;
      f.pseudo_speed_cov = Mat3::Identity() * std::pow(n.flow_m_s / depth, 2);
      f.depth_m = depth;
      est.addFlow(f);
      PadObservation o;
      o.t_ns = t;
      const bool seen = ts < gap_from || ts >= gap_to;
      o.status = seen ? VisionStatus::kOk : VisionStatus::kLost;
      o.T_P_C =
          SE3(T_P_C.quaternion(), T_P_C.translation() + n.pad_m * Vec3(N(rng), N(rng), N(rng)));
      o.p_P_C_cov_m2 = Mat3::Identity() * n.pad_m * n.pad_m;
      est.addPad(o);
      const StateEstimate s = est.estimate();
      e.all_finite = e.all_finite && s.T_W_B.translation().allFinite() && s.v_W_m_s.allFinite();
      e.last_status = s.status;
      if (statuses) statuses->push_back({ts, s.status});
      if (xy_error_and_std) {
        const auto Px = est.axisCovariance(0), Py = est.axisCovariance(1);
        const double var = Px && Py ? std::max((*Px)(0, 0), (*Py)(0, 0)) : 0.0;
        xy_error_and_std->push_back(
            {ts, (s.T_W_B.translation() - x.p).head<2>().norm(), std::sqrt(var)});
      }
      if (ts > 5.0 && s.status != StateEstimate::Status::kNotInitialised) {
        const Vec3 dp = s.T_W_B.translation() - x.p, dv = s.v_W_m_s - x.v;
        e.p_rmse_xy += dp.head<2>().squaredNorm();
        e.v_rmse_xy += dv.head<2>().squaredNorm();
        e.z_rmse += dp.z() * dp.z();
        for (int i = 0; i < 2; ++i) {
          const auto P = est.axisCovariance(i);
          if (P)
            e.nees +=
                Eigen::Vector2d(dp[i], dv[i]).dot(P->inverse() * Eigen::Vector2d(dp[i], dv[i]));
        }
        ++e.n;
      }
    }
  }
  if (e.n > 0) {
    e.p_rmse_xy = std::sqrt(e.p_rmse_xy / e.n);
    e.v_rmse_xy = std::sqrt(e.v_rmse_xy / e.n);
    e.z_rmse = std::sqrt(e.z_rmse / e.n);
    e.nees /= 2.0 * e.n;
  }
  return e;
}

PadEstimatorOptions shipped(const std::string& file) {
  return loadPadEstimatorOptions(kConfigDir + file);
}

TEST(PadEstimatorConfig, ShippedFilesEqualTheDefaultsInCode) {
  const PadEstimatorOptions d;
  const PadEstimatorOptions a = shipped("pad.yaml");
  PadEstimatorOptions b = shipped("pad_kf.yaml");
  EXPECT_EQ(a.mode, "direct");
  EXPECT_EQ(b.mode, "kalman");
  b.mode = "direct";
  for (const PadEstimatorOptions* o : {&a, static_cast<const PadEstimatorOptions*>(&b)}) {
    EXPECT_EQ(o->describe(), d.describe());
    // describe() prints the kalman section only in kalman mode: compare it directly too.
    EXPECT_EQ(o->kalman.accel_noise_m_s2, d.kalman.accel_noise_m_s2);
    EXPECT_EQ(o->kalman.accel_bias_walk_m_s3, d.kalman.accel_bias_walk_m_s3);
    EXPECT_EQ(o->kalman.pad_position_min_std_m, d.kalman.pad_position_min_std_m);
    EXPECT_EQ(o->kalman.flow_velocity_min_std_m_s, d.kalman.flow_velocity_min_std_m_s);
    EXPECT_EQ(o->kalman.ultrasonic_std_m, d.kalman.ultrasonic_std_m);
    EXPECT_EQ(o->kalman.initial_position_std_m, d.kalman.initial_position_std_m);
    EXPECT_EQ(o->kalman.initial_velocity_std_m_s, d.kalman.initial_velocity_std_m_s);
    EXPECT_EQ(o->kalman.initial_bias_std_m_s2, d.kalman.initial_bias_std_m_s2);
    EXPECT_EQ(o->kalman.gate_sigma, d.kalman.gate_sigma);
    EXPECT_EQ(o->kalman.dead_reckoning_max_std_m, d.kalman.dead_reckoning_max_std_m);
  }
}

TEST(PadEstimatorConfig, UnknownKeysBadChoicesAndOrderFailNamingTheKey) {
  const std::string good = R"(estimator: pad
pad:
  mode: direct
  gravity_m_s2: 9.81
  attitude_max_age_s: 0.1
  altitude_source: ultrasonic
  use_predicted: true
  use_degraded: true
  degraded_after_s: 0.5
  lost_after_s: 2.0
  flow_max_age_s: 0.3
  altitude_rate_baseline_s: 0.2
  ultrasonic: {enabled: true, t_B_U_m: [0, 0, -0.05], floor_z_W_m: 0, min_range_m: 0.15,
               max_range_m: 4, max_tilt_deg: 30, max_innovation_m: 0.5, relock_after_samples: 10,
               relock_consistency_m: 0.1, max_age_s: 0.2}
  kalman: {accel_noise_m_s2: 0.3, accel_bias_walk_m_s3: 0.01, pad_position_min_std_m: 0.01,
           flow_velocity_min_std_m_s: 0.05, ultrasonic_std_m: 0.02, initial_position_std_m: 0.05,
           initial_velocity_std_m_s: 0.5,
           initial_bias_std_m_s2: 0.2, gate_sigma: 5}
)";
  EXPECT_NO_THROW(padEstimatorOptionsFromNode(ConfigNode::fromString(good, "pad.yaml")));
  const auto fails = [](const std::string& text, const std::string& key) {
    try {
      padEstimatorOptionsFromNode(ConfigNode::fromString(text, "pad.yaml"));
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
      return;
    }
    ADD_FAILURE() << "no ConfigError for " << key;
  };
  std::string typo = good;
  typo.replace(typo.find("lost_after_s"), 12, "lost_afterr_s");
  fails(typo, "lost_afterr_s");
  std::string bad_mode = good;
  bad_mode.replace(bad_mode.find("mode: direct"), 12, "mode: ekf");
  fails(bad_mode, "pad.mode");
  std::string order = good;
  order.replace(order.find("lost_after_s: 2.0"), 17, "lost_after_s: 0.1");
  fails(order, "lost_after_s");
}

TEST(PadEstimator, BodyPositionAndVelocityFromExactMeasurementsAreTheTruth) {
  const PadGeometry g = bookGeometry();
  const Truth x = truthAt(3.7);
  const Vec3 p_W_C = x.p + x.q * g.T_B_C.translation();
  const Quat q_W_C = x.q * g.T_B_C.quaternion();
  PadObservation o;
  o.T_P_C = g.T_W_P.inverse() * SE3(q_W_C, p_W_C);
  EXPECT_LT((PadEstimator::bodyPositionFromPad(o, g, x.q) - x.p).norm(), 1e-12);
  FlowMeasurement f;
  const Vec3 v_C = q_W_C.conjugate() * (x.v + x.q * x.omega_B.cross(g.T_B_C.translation()));
  f.v_C_m_s = v_C;
  auto v = PadEstimator::bodyVelocityFromFlow(f, g, x.q, x.omega_B, 1.0);
  ASSERT_TRUE(v);
  EXPECT_LT((*v - x.v).norm(), 1e-12);
  // Without the metric velocity: pseudo-speed times the depth along the optical axis.
  const double h = p_W_C.z() - g.T_W_P.translation().z();
  const double depth = h / -(q_W_C * Vec3::UnitZ()).z();
  f.v_C_m_s.reset();
  f.pseudo_speed_C_1_s = v_C / depth;
  v = PadEstimator::bodyVelocityFromFlow(f, g, x.q, x.omega_B, h);
  ASSERT_TRUE(v);
  EXPECT_LT((*v - x.v).norm(), 1e-12);
  EXPECT_FALSE(PadEstimator::bodyVelocityFromFlow(f, g, x.q, x.omega_B, -1.0));
}

TEST(PadEstimator, DirectFeedbackErrorsAreTheMeasurementNoise) {
  const PadGeometry g = bookGeometry();
  PadEstimator est(shipped("pad.yaml"), g);
  const Noise n;
  const Errors e = fly(est, g, 30.0, n);
  ASSERT_GT(e.n, 300);
  EXPECT_TRUE(e.all_finite);
  EXPECT_EQ(e.last_status, StateEstimate::Status::kTracking);
  // Position: the pad's noise (sqrt(2) * 1 cm over x, y) plus the motion since the last frame
  // (none: the estimate is read at the frame). Velocity: the flow's 3 cm/s per axis.
  EXPECT_LT(e.p_rmse_xy, 1.6 * std::sqrt(2.0) * n.pad_m);
  EXPECT_GT(e.p_rmse_xy, 0.6 * std::sqrt(2.0) * n.pad_m);
  EXPECT_LT(e.v_rmse_xy, 1.6 * std::sqrt(2.0) * n.flow_m_s);
  // Altitude: the ultrasonic's 1 cm, held up to 50 ms while z moves at <= 3 cm/s.
  EXPECT_LT(e.z_rmse, 0.02);
  EXPECT_EQ(est.diagnostics().non_finite_dropped, 0);
}

TEST(PadEstimator, KalmanModeIsConsistentAndBeatsTheDirectFeedback) {
  const PadGeometry g = bookGeometry();
  const Noise n;
  PadEstimator direct(shipped("pad.yaml"), g);
  PadEstimator kf(shipped("pad_kf.yaml"), g);
  const Errors ed = fly(direct, g, 40.0, n);
  const Errors ek = fly(kf, g, 40.0, n);
  EXPECT_TRUE(ek.all_finite);
  EXPECT_EQ(ek.last_status, StateEstimate::Status::kTracking);
  EXPECT_LT(ek.p_rmse_xy, 0.8 * ed.p_rmse_xy);
  EXPECT_LT(ek.v_rmse_xy, 0.9 * ed.v_rmse_xy);
  EXPECT_LT(ek.z_rmse, 0.015);
  // (p, v) NEES per axis: 2 for a consistent filter; the accelerometer bias and the held
  // acceleration between IMU samples are modelled, so it stays near it.
  EXPECT_GT(ek.nees, 0.8);
  EXPECT_LT(ek.nees, 4.0);
  std::cout << "direct: p " << ed.p_rmse_xy << " m, v " << ed.v_rmse_xy << " m/s, z " << ed.z_rmse
            << " m; kalman: p " << ek.p_rmse_xy << " m, v " << ek.v_rmse_xy << " m/s, z "
            << ek.z_rmse << " m, NEES " << ek.nees << "\n";
}

// Without dead reckoning (direct mode; kalman with dead_reckoning_max_std_m 0, PX4's rule): a pad
// gap of 5 s degrades, then loses at lost_after_s, and the returning pad resets x and y.
TEST(PadEstimator, PadOutOfViewDegradesThenLosesThenRecovers) {
  const PadGeometry g = bookGeometry();
  PadEstimatorOptions kf_timeout = shipped("pad_kf.yaml");
  kf_timeout.kalman.dead_reckoning_max_std_m = 0.0;
  for (const PadEstimatorOptions& o : {shipped("pad.yaml"), kf_timeout}) {
    const std::string file = o.mode;
    PadEstimator est(o, g);
    std::vector<std::pair<double, StateEstimate::Status>> st;
    const Errors e = fly(est, g, 20.0, Noise{}, 8.0, 13.0, 2, &st);
    EXPECT_TRUE(e.all_finite) << file;
    const auto statusAt = [&st](double t) {
      StateEstimate::Status s = StateEstimate::Status::kNotInitialised;
      for (const auto& [ts, v] : st) {
        if (ts <= t) s = v;
      }
      return s;
    };
    using S = StateEstimate::Status;
    EXPECT_EQ(statusAt(7.9), S::kTracking) << file;
    EXPECT_EQ(statusAt(8.3), S::kTracking) << file;  // < degraded_after_s
    EXPECT_EQ(statusAt(9.0), S::kDegraded) << file;  // 1 s without the pad
    EXPECT_EQ(statusAt(9.8), S::kDegraded) << file;
    EXPECT_EQ(statusAt(10.3), S::kLost) << file;  // > lost_after_s = 2 s
    EXPECT_EQ(statusAt(12.9), S::kLost) << file;
    EXPECT_EQ(statusAt(13.2), S::kTracking) << file;  // the pad is back
    EXPECT_EQ(e.last_status, S::kTracking) << file;
    if (o.mode == "kalman") {
      EXPECT_EQ(est.diagnostics().pad_resets, 2);  // x and y restarted on the returning pad
    }
  }
}

// The shipped Kalman mode dead-reckons on the IMU and the flow past lost_after_s: degraded, its
// error within its std, while the x/y std is under dead_reckoning_max_std_m; then lost. A pad
// returning within that is an update (no reset); after it, a reset.
TEST(PadEstimator, KalmanModeDeadReckonsWhileItsStdAllowsThenLoses) {
  const PadGeometry g = bookGeometry();
  const PadEstimatorOptions o = shipped("pad_kf.yaml");
  ASSERT_GT(o.kalman.dead_reckoning_max_std_m, 0.0);
  using S = StateEstimate::Status;
  {  // 5 s gap, as above
    PadEstimator est(o, g);
    std::vector<std::pair<double, S>> st;
    std::vector<std::array<double, 3>> err;
    const Errors e = fly(est, g, 20.0, Noise{}, 8.0, 13.0, 2, &st, &err);
    EXPECT_TRUE(e.all_finite);
    double max_err = 0.0, end_std = 0.0;
    for (size_t i = 0; i < st.size(); ++i) {
      const double t = st[i].first;
      if (t > 9.0 && t < 12.9) {
        EXPECT_EQ(st[i].second, S::kDegraded) << t;
        max_err = std::max(max_err, err[i][1]);
        end_std = err[i][2];
      }
      if (t > 13.2) {
        EXPECT_EQ(st[i].second, S::kTracking) << t;
      }
    }
    std::printf("[ figures  ] pad_kf, 5 s without the pad: max x/y error %.4f m, std %.4f m\n",
                max_err, end_std);
    EXPECT_LT(max_err, 0.05);
    EXPECT_EQ(est.diagnostics().pad_resets, 0);
  }
  {  // 72 s gap: the std outgrows the bound (about 50 s in), then lost until the pad returns
    PadEstimator est(o, g);
    std::vector<std::pair<double, S>> st;
    std::vector<std::array<double, 3>> err;
    const Errors e = fly(est, g, 85.0, Noise{}, 8.0, 80.0, 2, &st, &err);
    EXPECT_TRUE(e.all_finite);
    double lost_at = -1.0;
    for (size_t i = 0; i < st.size(); ++i) {
      const double t = st[i].first;
      if (t > 10.1 && t < 80.0 && st[i].second == S::kLost && lost_at < 0) {
        lost_at = t;
        // Ended at the sample before (a flow update then lowers the std by a hair).
        EXPECT_NEAR(err[i][2], o.kalman.dead_reckoning_max_std_m,
                    0.03 * o.kalman.dead_reckoning_max_std_m);
      }
      if (lost_at > 0 && t < 80.0) {
        EXPECT_EQ(st[i].second, S::kLost) << t;
      }
      if (t > 80.3) {
        EXPECT_EQ(st[i].second, S::kTracking) << t;
      }
    }
    std::printf("[ figures  ] pad_kf without the pad from 8 s: lost at %.2f s (std %.3f m)\n",
                lost_at, o.kalman.dead_reckoning_max_std_m);
    EXPECT_GT(lost_at, 10.1);
    EXPECT_EQ(est.diagnostics().pad_resets, 2);
  }
}

TEST(PadEstimator, StartsFromTheTakeOffPoseUntilThePadIsSeen) {
  const PadGeometry g = bookGeometry();
  for (const char* file : {"pad.yaml", "pad_kf.yaml"}) {
    PadEstimator est(shipped(file), g);
    const SE3 T_W_B0(truthAt(0.0).q, truthAt(0.0).p);
    est.setStartPose(T_W_B0);
    std::vector<std::pair<double, StateEstimate::Status>> st;
    // The pad is not seen for the first 4 s (resting on it, it is too close to detect).
    const Errors e = fly(est, g, 12.0, Noise{}, 0.0, 4.0, 4, &st);
    EXPECT_TRUE(e.all_finite) << file;
    using S = StateEstimate::Status;
    for (const auto& [t, s] : st) {
      if (t < 1.9) {
        EXPECT_EQ(s, S::kDegraded) << file << " t " << t;
      } else if (t > 2.1 && t < 3.9) {
        // Past lost_after_s: direct mode is lost; the Kalman mode dead-reckons from the take-off
        // prior (0.05 m) on the IMU and the flow, so it stays degraded.
        EXPECT_EQ(s, std::string(file) == "pad.yaml" ? S::kLost : S::kDegraded)
            << file << " t " << t;
      } else if (t > 4.1) {
        EXPECT_EQ(s, S::kTracking) << file << " t " << t;
      }
    }
    // Once the pad is seen the take-off prior is forgotten: errors as in the other tests.
    EXPECT_LT(e.p_rmse_xy, 0.025) << file;
    EXPECT_THROW(est.setStartPose(T_W_B0), Error) << file;
  }
}

// A take-off pose 0.5 m off (10 of its 0.05 m sigmas): the Kalman mode dead-reckons from it
// until the pad is seen at 4 s, and that pad, outside the gate, resets x and y rather than being
// thrown away for the rest of the dead reckoning.
TEST(PadEstimator, APadOutsideTheGateAfterDeadReckoningResetsTheDriftedPosition) {
  const PadGeometry g = bookGeometry();
  PadEstimator est(shipped("pad_kf.yaml"), g);
  est.setStartPose(SE3(truthAt(0.0).q, truthAt(0.0).p + Vec3(0.5, 0.0, 0.0)));
  std::vector<std::pair<double, StateEstimate::Status>> st;
  std::vector<std::array<double, 3>> err;
  fly(est, g, 8.0, Noise{}, 0.0, 4.0, 4, &st, &err);
  double before = 0.0, after = 0.0;
  for (size_t i = 0; i < st.size(); ++i) {
    if (st[i].first > 2.1 && st[i].first < 3.9) {
      EXPECT_EQ(st[i].second, StateEstimate::Status::kDegraded) << st[i].first;
      before = std::max(before, err[i][1]);
    }
    if (st[i].first > 4.2) after = std::max(after, err[i][1]);
  }
  std::printf(
      "[ figures  ] take-off pose 0.5 m off: x/y error %.3f m before the pad, %.4f m after\n",
      before, after);
  EXPECT_GT(before, 0.45);
  EXPECT_LT(after, 0.03);
  EXPECT_EQ(est.diagnostics().pad_resets, 1);  // x (y was within the gate)
}

TEST(PadEstimator, DirectModeWithoutFlowTakesTheVerticalVelocityFromTheAltitude) {
  // A climb at 0.4 m/s over the pad's plain centre: the flow finds nothing (status lost), the
  // altitude PD still needs v_z.
  const PadGeometry g = bookGeometry();
  PadEstimator est(shipped("pad.yaml"), g);
  std::mt19937 rng(5);
  std::normal_distribution<double> N(0.0, 0.01);
  const Quat q = Quat::Identity();
  StateEstimate s;
  double worst = 0.0;
  for (Timestamp t = 0; t <= fromSeconds(3.0); t += fromMilliseconds(10)) {
    const double ts = toSeconds(t);
    const Vec3 p(0.0, 0.0, 0.5 + 0.4 * ts);
    est.addAttitude({t, q, Vec3::Zero()});
    const std::int64_t ms = t / fromMilliseconds(1);
    if (ms % 50 == 0) est.addRange({t, p.z() - 0.05 + N(rng), true});
    if (ms % 70 == 0) {
      FlowMeasurement f;
      f.t_ns = t;
      f.status = VisionStatus::kLost;
      est.addFlow(f);
      PadObservation o;
      o.t_ns = t;
      o.status = VisionStatus::kOk;
      o.T_P_C = g.T_W_P.inverse() * SE3(q * g.T_B_C.quaternion(), p + q * g.T_B_C.translation());
      est.addPad(o);
      s = est.estimate();
      if (ts > 0.5) worst = std::max(worst, std::abs(s.v_W_m_s.z() - 0.4));
    }
  }
  EXPECT_EQ(s.status, StateEstimate::Status::kDegraded);  // no flow velocity
  EXPECT_LT(worst, 0.25);  // 1 cm over >= 0.2 s: ~7 cm/s of noise per sample, 3.5 sigma
  EXPECT_NEAR(s.v_W_m_s.x(), 0.0, 1e-12);
}

TEST(PadEstimator, KalmanPredictsThroughAShortGapOnTheImuAndTheFlow) {
  const PadGeometry g = bookGeometry();
  PadEstimator kf(shipped("pad_kf.yaml"), g);
  PadEstimator direct(shipped("pad.yaml"), g);
  // 1.5 s without the pad (shorter than the timeout): the filter keeps integrating the flow
  // velocity, the direct feedback holds the last position.
  const Errors ek = fly(kf, g, 20.0, Noise{}, 10.0, 11.5, 3);
  const Errors ed = fly(direct, g, 20.0, Noise{}, 10.0, 11.5, 3);
  EXPECT_LT(ek.p_rmse_xy, ed.p_rmse_xy);
  EXPECT_LT(ek.p_rmse_xy, 0.03);
}

TEST(PadEstimator, BadInputsNeverGiveANaN) {
  const PadGeometry g = bookGeometry();
  for (const char* file : {"pad.yaml", "pad_kf.yaml"}) {
    PadEstimator est(shipped(file), g);
    // Before anything: not initialised, finite.
    StateEstimate s = est.estimate();
    EXPECT_EQ(s.status, StateEstimate::Status::kNotInitialised);
    EXPECT_TRUE(s.T_W_B.translation().allFinite());
    fly(est, g, 6.0, Noise{});
    const double nan = std::numeric_limits<double>::quiet_NaN();
    Timestamp t = fromSeconds(6.0);
    est.addAttitude({t, Quat(nan, 0, 0, 0), Vec3::Zero()});
    est.addImu({t, Vec3(nan, 0, 0), Vec3(0, 0, nan)});
    est.addRange({t, nan, true});
    est.addRange({t, 100.0, true});
    est.addRange({t, 1.0, false});
    PadObservation p;
    p.t_ns = t;
    p.status = VisionStatus::kOk;
    p.T_P_C = SE3(Quat::Identity(), Vec3(nan, 0, 1.5));
    est.addPad(p);
    p.T_P_C = SE3(Quat::Identity(), Vec3(0, 0, 1.5));
    p.p_P_C_cov_m2(0, 0) = nan;
    est.addPad(p);
    FlowMeasurement f;
    f.t_ns = t;
    f.status = VisionStatus::kOk;
    f.pseudo_speed_C_1_s = Vec3(nan, 0, 0);
    est.addFlow(f);
    f.pseudo_speed_C_1_s = Vec3::Zero();
    f.v_C_m_s = Vec3(std::numeric_limits<double>::infinity(), 0, 0);
    est.addFlow(f);
    s = est.estimate();
    EXPECT_TRUE(s.T_W_B.translation().allFinite()) << file;
    EXPECT_TRUE(s.T_W_B.quaternion().coeffs().allFinite()) << file;
    EXPECT_TRUE(s.v_W_m_s.allFinite()) << file;
    EXPECT_NE(s.status, StateEstimate::Status::kNotInitialised) << file;
    EXPECT_GE(est.diagnostics().non_finite_dropped, 5) << file;
    EXPECT_THROW(est.addImu({t - 1, Vec3::Zero(), Vec3::Zero()}), Error) << file;
  }
}

}  // namespace
}  // namespace quadvio::backend
