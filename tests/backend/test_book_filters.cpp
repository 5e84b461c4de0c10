// The book's three filters (§7.2): config files, Luenberger error dynamics (A - LC), tracking of a
// known trajectory from noisy 13 Hz VO, 200 Hz IMU and 20 Hz ultrasonic data, and robustness (VO
// gaps, non-finite input, time going backwards). Model checks: test_book_filter_models.cpp.
#include "book_filter_fixtures.hpp"

namespace quadvio::backend {
namespace {
using namespace book_filter_test;
// ---------------------------------------------------------------------------------------------
// Configuration

TEST(BookFilterConfig, ShippedFilesLoadWithTheBookDefaults) {
  for (const std::string& name : bookFilterNames()) {
    SCOPED_TRACE(name);
    const auto f = makeFromShippedFile(name);
    EXPECT_EQ(f->name(), name);
    EXPECT_FALSE(f->describe().empty());
    const auto g = loadBookFilter(configPath(name));
    EXPECT_EQ(g->describe(), f->describe());
  }
  const auto k = makeFromShippedFile("kalman");
  const auto& ko = dynamic_cast<const KalmanFilter&>(*k).options();
  EXPECT_EQ(ko.w_position_m2, 0.150);
  EXPECT_EQ(ko.w_acceleration_m2_s4, 0.150);
  EXPECT_EQ(ko.v_vo_m2, 0.100);
  EXPECT_EQ(ko.v_accel_m2_s4, 0.100);
  EXPECT_EQ(ko.reference_rate_hz, 13.0);
  const auto l = makeFromShippedFile("luenberger");
  const std::array<double, 6> book = {0.210, 0.005, 0.020, 0.100, 0.000, 0.300};
  EXPECT_EQ(dynamic_cast<const LuenbergerObserver&>(*l).options().l, book);
  std::cout << k->describe() << l->describe() << makeFromShippedFile("complementary")->describe();
}

TEST(BookFilterConfig, RejectsWrongNameUnknownKeysAndRanges) {
  const std::string text = test::readFile(configPath("complementary"));
  const auto parse = [](const std::string& t) { return ConfigNode::fromString(t, "cf.yaml"); };
  EXPECT_NO_THROW(makeBookFilter(parse(text)));
  EXPECT_THROW(makeBookFilter("kalman", parse(text)), ConfigError);
  const auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    const size_t pos = t.find(from);
    EXPECT_NE(pos, std::string::npos) << from;
    return t.replace(pos, from.size(), to);
  };
  EXPECT_THROW(makeBookFilter(parse(replaced("cutoff_hz: 0.5", "cutof_hz: 0.5"))), ConfigError);
  EXPECT_THROW(makeBookFilter(parse(replaced("cutoff_hz: 0.5", "cutoff_hz: -1"))), ConfigError);
  // An omitted key takes its default (docs/config.md, "Key policy"; test_option_key_policy.cpp).
  EXPECT_NO_THROW(makeBookFilter(parse(replaced("  ultrasonic_weight: 0.5", ""))));
  EXPECT_THROW(makeBookFilter(parse(replaced("vo_lost_after_s: 2.0", "vo_lost_after_s: 0.1"))),
               ConfigError);
  EXPECT_THROW(makeBookFilter(parse(replaced("estimator: complementary", "estimator: ekf"))),
               ConfigError);
}

// ---------------------------------------------------------------------------------------------
// Luenberger error dynamics

TEST(LuenbergerObserver, BookGainsGiveStableErrorDynamicsAtTheBookRate) {
  const std::array<double, 6> l = {0.210, 0.005, 0.020, 0.100, 0.000, 0.300};
  const double T = 1.0 / 13.0;
  const Eigen::VectorXcd ev = LuenbergerObserver::errorDynamics(l, T).eigenvalues();
  std::cout << "A - LC eigenvalues at T = 1/13 s:";
  double rho = 0.0;
  for (int i = 0; i < ev.size(); ++i) {
    std::cout << " " << ev[i];
    rho = std::max(rho, std::abs(ev[i]));
  }
  std::cout << "\nspectral radius " << rho << ", slowest time constant " << -T / std::log(rho)
            << " s\n";
  EXPECT_LT(rho, 1.0);
  // Independent check per axis: with l5 = 0 the acceleration row decouples (eigenvalue 1 - l6)
  // and (x, x') have lambda^2 - (2 - l1) lambda + (1 - l1 + l3 T) = 0.
  const double tr = 2.0 - l[0], det = 1.0 - l[0] + l[2] * T;
  const double disc = std::sqrt(tr * tr - 4.0 * det);
  std::vector<double> expected = {1.0 - l[5], 0.5 * (tr + disc), 0.5 * (tr - disc)};
  for (double e : expected) {
    int matches = 0;
    for (int i = 0; i < ev.size(); ++i) matches += std::abs(ev[i] - e) < 1e-9;
    EXPECT_EQ(matches, 3) << e;  // once per axis
  }
  // Stable for every step the observer takes (up to the loss timeout, after which it restarts),
  // and at EuRoC's 20 Hz camera rate.
  for (double Ts : {0.005, 0.05, 0.1, 0.5, 1.0, 2.0}) {
    const Eigen::VectorXcd e = LuenbergerObserver::errorDynamics(l, Ts).eigenvalues();
    EXPECT_LT(e.cwiseAbs().maxCoeff(), 1.0) << "T = " << Ts;
  }
  // With the acceleration-offset state (l7, not in the book) the offset's eigenvalue, 1 without
  // it, moves inside the unit circle at the shipped l7 for every step up to the loss timeout.
  const double l7 = dynamic_cast<const LuenbergerObserver&>(*makeFromShippedFile("luenberger"))
                        .options()
                        .accel_offset_gain;
  for (double Ts : {T, 0.005, 0.05, 0.1, 0.5, 1.0, 2.0}) {
    const Eigen::VectorXcd e0 =
        LuenbergerObserver::errorDynamicsWithOffset(l, 0.0, Ts).eigenvalues();
    EXPECT_NEAR(e0.cwiseAbs().maxCoeff(), 1.0, 1e-12) << "T = " << Ts;  // offset not observed
    const Eigen::VectorXcd e = LuenbergerObserver::errorDynamicsWithOffset(l, l7, Ts).eigenvalues();
    const double r = e.cwiseAbs().maxCoeff();
    if (Ts == T) {
      std::cout << "with l7 = " << l7 << " at T = 1/13 s:";
      for (int i = 0; i < e.size(); ++i) std::cout << " " << e[i];
      std::cout << "\nspectral radius " << r << ", slowest time constant " << -T / std::log(r)
                << " s\n";
    }
    EXPECT_LT(r, 1.0) << "T = " << Ts;
  }
  // The sign matters: the offset estimate must move with the position error, not against it.
  EXPECT_GT(
      LuenbergerObserver::errorDynamicsWithOffset(l, -l7, T).eigenvalues().cwiseAbs().maxCoeff(),
      1.0);
  // The test can fail: a position gain l1 > 2 makes the position mode leave the unit circle.
  std::array<double, 6> bad = l;
  bad[0] = 2.2;
  EXPECT_GT(LuenbergerObserver::errorDynamics(bad, T).eigenvalues().cwiseAbs().maxCoeff(), 1.0);
}

// ---------------------------------------------------------------------------------------------
// Tracking on synthetic data

class BookFilterTracking : public ::testing::TestWithParam<std::string> {};

TEST_P(BookFilterTracking, ConvergesAndTracksAKnownTrajectory) {
  const std::string name = GetParam();
  const Truth truth;
  const SensorNoise noise;
  RunOptions ro;
  ro.duration_s = 60.0;
  double pos_sum = 0.0, vel_sum = 0.0;
  const int seeds = 3;
  for (int seed = 1; seed <= seeds; ++seed) {
    const auto f = makeFromShippedFile(name);
    const std::vector<Record> recs = run(*f, truth, noise, ro, 100 + seed);
    ASSERT_FALSE(recs.empty());
    for (const Record& r : recs) ASSERT_TRUE(allFinite(r.est)) << r.t_s;
    EXPECT_EQ(recs.front().est.status, StateEstimate::Status::kNotInitialised);
    EXPECT_EQ(recs.back().est.status, StateEstimate::Status::kTracking);
    // Converged: every filter starts at rest while the truth moves at |v(0)| = 0.35 m/s. The
    // velocity error averaged over 2 s windows (the transient is a slowly varying offset; the
    // average removes most of the frame-to-frame noise, the complementary filter's being
    // 0.07 m/s RMS) must fall below 0.25 |v(0)| within 40 s (the Luenberger's slowest mode has
    // a 10 s time constant) and stay there.
    const double v0_err = truth.v(0.0).norm();
    double settle_s = 0.0, worst_late = 0.0;
    for (double t0 = 0.0; t0 + 2.0 <= ro.duration_s; t0 += 0.5) {
      const double m = meanVelocityError(recs, t0, t0 + 2.0).norm();
      if (m > 0.25 * v0_err) settle_s = t0 + 2.0;
      if (t0 >= 40.0) worst_late = std::max(worst_late, m);
    }
    std::cout << name << " seed " << seed << ": 2 s mean velocity error below " << 0.25 * v0_err
              << " m/s from t = " << settle_s << " s on; largest after 40 s " << worst_late
              << " m/s\n";
    EXPECT_LT(settle_s, 40.0);
    const Errors mid = errorsBetween(recs, 20.0, 40.0), late = errorsBetween(recs, 40.0, 60.0);
    EXPECT_LT(late.vel_rmse_m_s, 1.5 * mid.vel_rmse_m_s + 0.01);
    pos_sum += late.pos_rmse_m;
    vel_sum += late.vel_rmse_m_s;
    // The attitude is the attitude sensor's.
    EXPECT_LT(angularDistance(recs.back().est.T_W_B.quaternion(), truth.q(recs.back().t_s)), 1e-6);
  }
  const double pos = pos_sum / seeds, vel = vel_sum / seeds;
  // Baselines: the VO position alone has 3-D RMSE sqrt(3) 0.02 = 0.035 m; differentiating it at
  // 13 Hz gives sqrt(3) sqrt(2) 0.02 * 13 = 0.64 m/s.
  const double vo_pos_rmse = std::sqrt(3.0) * noise.vo_m;
  const double vo_diff_vel_rmse = std::sqrt(6.0) * noise.vo_m / toSeconds(kVoPeriod);
  std::cout << name << ": position RMSE " << pos << " m (raw VO " << vo_pos_rmse
            << "), velocity RMSE " << vel << " m/s (differentiated VO " << vo_diff_vel_rmse
            << "), 40-60 s, mean of " << seeds << " seeds\n";
  EXPECT_LT(pos, 1.5 * vo_pos_rmse);
  EXPECT_LT(vel, 0.25 * vo_diff_vel_rmse);
}

TEST_P(BookFilterTracking, NoiseFreeDataLeavesOnlyTheModelError) {
  // Without noise only model and discretisation errors remain: the constant-acceleration model
  // on sinusoids, and for the complementary filter the backward difference of (7.49), whose
  // half-step lag costs |a| T / 2 (RMS of |a| here 0.128 m/s^2 -> 0.0049 m/s).
  // The Luenberger observer's acceleration-offset state (l7, not in the book) turns the model
  // error into a slowly varying offset estimate; the bound below is for the book's observer
  // (l7 = 0), the shipped one is checked against a looser bound after it.
  const std::string name = GetParam();
  std::unique_ptr<BookFilterBase> f = makeFromShippedFile(name);
  std::unique_ptr<BookFilterBase> shipped;
  if (name == "luenberger") {
    const auto& l = dynamic_cast<const LuenbergerObserver&>(*f);
    LuenbergerObserverOptions book = l.options();
    book.accel_offset_gain = 0.0;
    auto b = std::make_unique<LuenbergerObserver>(book, l.inputOptions());
    shipped = std::move(f);
    f = std::move(b);
  }
  SensorNoise noise = SensorNoise::none();
  RunOptions ro;
  ro.duration_s = 60.0;
  const Truth truth;
  if (shipped) {
    const Errors es = errorsBetween(run(*shipped, truth, noise, ro, 1), 40.0, 60.0);
    std::cout << name << " (shipped, l7 > 0) noise-free (40-60 s): position RMSE " << es.pos_rmse_m
              << " m, velocity RMSE " << es.vel_rmse_m_s << " m/s\n";
    EXPECT_LT(es.pos_rmse_m, 0.03);    // measured 0.016 m
    EXPECT_LT(es.vel_rmse_m_s, 0.08);  // measured 0.048 m/s
  }
  const std::vector<Record> recs = run(*f, truth, noise, ro, 1);
  const Errors e = errorsBetween(recs, 40.0, 60.0);
  double a2 = 0.0;
  for (const Record& r : recs) a2 += truth.a(r.t_s).squaredNorm();
  const double lag_bound = std::sqrt(a2 / recs.size()) * toSeconds(kVoPeriod) / 2.0;
  std::cout << name << " noise-free (40-60 s): position RMSE " << e.pos_rmse_m
            << " m, velocity RMSE " << e.vel_rmse_m_s << " m/s; |a| T/2 = " << lag_bound
            << " m/s\n";
  EXPECT_LT(e.pos_rmse_m, 0.005);
  EXPECT_LT(e.vel_rmse_m_s, 1.5 * lag_bound);
}

TEST_P(BookFilterTracking, UltrasonicImprovesTheAltitude) {
  // With VO z noise of 5 cm and ultrasonic noise of 1 cm, fusing the two with equal weights (the
  // Kalman filter's equal v, the others' ultrasonic_weight 0.5) roughly halves the z error.
  const std::string name = GetParam();
  SensorNoise noise;
  noise.vo_m = 0.05;
  RunOptions ro;
  ro.duration_s = 40.0;
  double z_rmse[2] = {0.0, 0.0};
  for (int on = 0; on < 2; ++on) {
    std::string text = test::readFile(configPath(name));
    const std::string key = "    enabled: true";
    ASSERT_NE(text.find(key), std::string::npos);
    if (on == 0) text.replace(text.find(key), key.size(), "    enabled: false");
    const auto f = makeBookFilter(name, ConfigNode::fromString(text, name + ".yaml"));
    const std::vector<Record> recs = run(*f, Truth{}, noise, ro, 11);
    double s2 = 0.0;
    int n = 0;
    for (const Record& r : recs) {
      if (r.t_s < 20.0) continue;
      s2 += std::pow(r.est.T_W_B.translation().z() - r.p_true.z(), 2);
      ++n;
    }
    z_rmse[on] = std::sqrt(s2 / n);
    if (on == 1) {
      EXPECT_GT(f->diagnostics().range_used, 0);
    }
  }
  std::cout << name << ": z RMSE without ultrasonic " << z_rmse[0] << " m, with " << z_rmse[1]
            << " m\n";
  EXPECT_LT(z_rmse[1], 0.75 * z_rmse[0]);
}

INSTANTIATE_TEST_SUITE_P(Filters, BookFilterTracking,
                         ::testing::Values("kalman", "luenberger", "complementary"));

// ---------------------------------------------------------------------------------------------
// Robustness

class BookFilterRobustness : public ::testing::TestWithParam<std::string> {};

TEST_P(BookFilterRobustness, VoGapsDegradeThenLoseThenRecover) {
  const std::string name = GetParam();
  const Truth truth;
  RunOptions ro;
  ro.duration_s = 50.0;
  ro.vo_gaps = {{20.0, 21.0}, {30.0, 34.0}};  // shorter than vo_lost_after_s, then longer
  const auto f = makeFromShippedFile(name);
  const std::vector<Record> recs = run(*f, truth, SensorNoise{}, ro, 7);
  const auto statusAt = [&](double t) {
    for (const Record& r : recs) {
      if (r.t_s >= t) return r.est.status;
    }
    return StateEstimate::Status::kNotInitialised;
  };
  for (const Record& r : recs) ASSERT_TRUE(allFinite(r.est)) << r.t_s;
  EXPECT_EQ(statusAt(19.9), StateEstimate::Status::kTracking);
  EXPECT_EQ(statusAt(20.3), StateEstimate::Status::kTracking);
  EXPECT_EQ(statusAt(20.8), StateEstimate::Status::kDegraded);
  EXPECT_EQ(statusAt(21.5), StateEstimate::Status::kTracking);
  EXPECT_EQ(statusAt(31.0), StateEstimate::Status::kDegraded);
  EXPECT_EQ(statusAt(33.0), StateEstimate::Status::kLost);
  EXPECT_EQ(statusAt(35.0), StateEstimate::Status::kTracking);
  // Back to the no-gap accuracy (same bounds as the tracking test) 15 s after the long gap.
  const Errors e = errorsBetween(recs, 40.0, 50.0);
  std::cout << name << " after gaps (40-50 s): position RMSE " << e.pos_rmse_m
            << " m, velocity RMSE " << e.vel_rmse_m_s << " m/s; reinitialisations "
            << f->diagnostics().reinitialisations << "\n";
  EXPECT_LT(e.pos_rmse_m, 1.5 * std::sqrt(3.0) * 0.02);
  EXPECT_LT(e.vel_rmse_m_s, 0.25 * std::sqrt(6.0) * 0.02 * 13.0);
}

TEST_P(BookFilterRobustness, NonFiniteInputIsDroppedAndNeverProduced) {
  const auto f = makeFromShippedFile(GetParam());
  RunOptions ro;
  ro.duration_s = 20.0;
  ro.nan_imu_every = 37;
  ro.nan_vo_every = 11;
  const std::vector<Record> recs = run(*f, Truth{}, SensorNoise{}, ro, 3);
  for (const Record& r : recs) ASSERT_TRUE(allFinite(r.est)) << r.t_s;
  EXPECT_GT(f->diagnostics().non_finite_dropped, 0);
  EXPECT_GT(f->diagnostics().range_rejected, 0);  // the 2 % invalid ranges
  EXPECT_GT(f->diagnostics().range_used, 0);
  const Errors e = errorsBetween(recs, 10.0, 20.0);
  EXPECT_LT(e.pos_rmse_m, 0.1);
}

TEST_P(BookFilterRobustness, AccelerometerOffsetGivesABoundedVelocityOffset) {
  // The book's filters model no accelerometer bias. With the sim's initial offset
  // (config/sensors/book.yaml) on a level hovering vehicle the velocity error must settle to a
  // constant, not drift; its size is each filter's steady state.
  const std::string name = GetParam();
  const auto f = makeFromShippedFile(name);
  Truth still;
  still.amp.setZero();
  still.attitude_scale = 0.0;  // offset in B = offset in W
  SensorNoise noise;
  const Vec3 b(0.03, -0.02, 0.05);
  noise.accel_bias_m_s2 = b;
  RunOptions ro;
  ro.duration_s = 90.0;
  ro.vo_jitter_ms = 0.0;  // the closed forms below are for a constant T  // the Luenberger's 10 s
                          // mode has settled to < 0.1 % after 60 s
  const std::vector<Record> recs = run(*f, still, noise, ro, 5);
  const Vec3 mid = meanVelocityError(recs, 40.0, 50.0), late = meanVelocityError(recs, 80.0, 90.0);
  std::cout << name << ", offset " << b.transpose() << " m/s^2: mean velocity error "
            << mid.transpose() << " m/s (40-50 s), " << late.transpose() << " m/s (80-90 s)\n";
  // Integrating the offset would move the velocity by |b| 40 s = 2.4 m/s between the windows;
  // 0.03 m/s leaves room for the windows' noise. The Luenberger observer's offset estimate is
  // still converging at 40 s (20 s time constant): its error must shrink instead.
  if (name == "luenberger") {
    EXPECT_LT(late.norm(), 0.5 * mid.norm());
  } else {
    EXPECT_LT((late - mid).norm(), 0.03);
  }
  const double T = toSeconds(kVoPeriod);
  if (name == "luenberger") {
    // The book's observer (l7 = 0). Fixed point of (7.35)-(7.37) with y = (p, b): a^ = b,
    // l3 e_p = T b, T v^ = l1 e_p - T^2 b/2, so v^ = (l1/l3 - T/2) b = 10.5 b: the book's small
    // l3 makes the observer very sensitive to accelerometer offsets and gravity leaking through
    // attitude errors.
    const auto& shipped = dynamic_cast<const LuenbergerObserver&>(*f);
    LuenbergerObserverOptions book = shipped.options();
    book.accel_offset_gain = 0.0;
    LuenbergerObserver bf(book, shipped.inputOptions());
    const std::vector<Record> brecs = run(bf, still, noise, ro, 5);
    const Vec3 blate = meanVelocityError(brecs, 80.0, 90.0);
    const Vec3 expected = (book.l[0] / book.l[2] - 0.5 * T) * b;
    std::cout << "  book observer (l7 = 0): " << blate.transpose()
              << " m/s (80-90 s); steady state (l1/l3 - T/2) b = " << expected.transpose() << "\n";
    EXPECT_LT((blate - expected).norm(), 0.05 * expected.norm());
    // The shipped observer estimates the offset (l7 > 0): its velocity error decays (20 s time
    // constant) instead of settling at 10.5 b.
    EXPECT_GT(shipped.options().accel_offset_gain, 0.0);
    EXPECT_LT(late.norm(), 0.1 * expected.norm());
    EXPECT_LT((shipped.accelOffsetEstimate() - b).norm(), 0.1 * b.norm())
        << shipped.accelOffsetEstimate().transpose();
  } else if (name == "complementary") {
    const double tau = dynamic_cast<const ComplementaryFilter&>(*f).timeConstantS();
    const Vec3 expected = T / (1.0 - std::exp(-T / tau)) * b;
    EXPECT_LT((late - expected).norm(), 0.1 * expected.norm());
  } else {
    // Kalman: no closed form for the asynchronous filter; the offset stays below what 2 s of
    // integrating the offset would give.
    EXPECT_LT(late.norm(), 2.0 * b.norm());
  }
}

TEST_P(BookFilterRobustness, UltrasonicIsNotLockedOutByADriftingVo) {
  // The VO's z jumps by -1.2 m at 10 s. The range gate (max_innovation_m 0.5) compares each
  // height with the filter's altitude, which the VO pulls away: without the relock the true
  // ultrasonic heights would be rejected from then on and z would follow the VO.
  const std::string name = GetParam();
  std::string text = test::readFile(configPath(name));
  const std::string key = "relock_after_samples: 10";
  ASSERT_NE(text.find(key), std::string::npos);
  const auto shipped = makeBookFilter(ConfigNode::fromString(text, "shipped.yaml"));
  const auto never = makeBookFilter(ConfigNode::fromString(
      text.replace(text.find(key), key.size(), "relock_after_samples: 0"), "never.yaml"));
  const Truth truth;
  SensorNoise noise;
  noise.range_invalid_prob = 0.0;
  RunOptions ro;
  ro.duration_s = 30.0;
  ro.vo_offset_from_s = 10.0;
  ro.vo_offset_m = Vec3(0.0, 0.0, -1.2);
  const auto zError = [&](const std::vector<Record>& recs) {
    double sum = 0.0;
    int n = 0;
    for (const Record& r : recs) {
      if (r.t_s < 20.0) continue;
      sum += std::abs(r.est.T_W_B.translation().z() - r.p_true.z());
      ++n;
    }
    return sum / n;
  };
  const double with = zError(run(*shipped, truth, noise, ro, 3));
  const double without = zError(run(*never, truth, noise, ro, 3));
  std::cout << name << ": mean |z error| 20-30 s after a -1.2 m VO jump: " << with
            << " m with the relock (" << shipped->diagnostics().range_relocked
            << " heights relocked), " << without << " m without\n";
  EXPECT_GT(shipped->diagnostics().range_relocked, 0);
  EXPECT_EQ(never->diagnostics().range_relocked, 0);
  EXPECT_GT(without, 1.0);  // locked out: the VO's offset
  EXPECT_LT(with, 0.7 * without);
}

TEST_P(BookFilterRobustness, LateMeasurementsAreDroppedAndCounted) {
  const auto f = makeFromShippedFile(GetParam());
  AttitudeSample a;
  a.t_ns = fromSeconds(1.0);
  f->addAttitude(a);
  ImuSample s;
  s.t_ns = fromSeconds(1.0);
  s.accel_m_s2 = Vec3(0.0, 0.0, kG);
  f->addImu(s);
  s.t_ns = fromSeconds(1.0);  // equal stamps are fine
  f->addImu(s);
  EXPECT_EQ(f->diagnostics().out_of_order_dropped, 0);
  EXPECT_EQ(f->diagnostics().imu_used, 2);
  s.t_ns = fromSeconds(0.5);
  s.accel_m_s2 = Vec3(50.0, 0.0, kG);  // would move the filter if it were used
  f->addImu(s);
  VoMeasurement vo;
  vo.t_ns = fromSeconds(0.9);
  vo.status = VoMeasurement::Status::kOk;
  f->addVo(vo);
  RangeSample r;
  r.t_ns = fromSeconds(0.2);
  f->addRange(r);
  f->addAttitude(a = AttitudeSample{});
  EXPECT_EQ(f->diagnostics().out_of_order_dropped, 4);
  EXPECT_EQ(f->diagnostics().imu_used, 2);
  EXPECT_EQ(f->diagnostics().vo_used, 0);
  EXPECT_EQ(f->estimate().t_ns, fromSeconds(1.0));
  f->addTracks(FrameTracks{});  // ignored, whatever its time
}

INSTANTIATE_TEST_SUITE_P(Filters, BookFilterRobustness,
                         ::testing::Values("kalman", "luenberger", "complementary"));

// ---------------------------------------------------------------------------------------------
// Measurement conversion

}  // namespace
}  // namespace quadvio::backend

namespace quadvio::backend {
namespace {
using namespace book_filter_test;

// ---------------------------------------------------------------------------------------------
// The book's filters as printed (config/estimators/*_book.yaml, §7.2)

class BookVariant : public ::testing::TestWithParam<std::string> {};

TEST_P(BookVariant, LoadsWithTheBookModelAndGains) {
  const std::string kind = GetParam();
  const std::string variant = kind + "_book";
  EXPECT_EQ(bookFilterKind(variant), kind);
  const auto names = bookFilterVariantNames();
  EXPECT_NE(std::find(names.begin(), names.end(), variant), names.end());
  const auto f = makeFromShippedFile(variant);
  EXPECT_EQ(f->name(), kind);
  EXPECT_EQ(loadBookFilter(configPath(variant))->describe(), f->describe());
  EXPECT_FALSE(f->inputOptions().ultrasonic.enabled);
  // The file of a variant is not the file of another kind.
  EXPECT_THROW(makeBookFilter(kind == "kalman" ? "luenberger_book" : "kalman_book",
                              ConfigNode::loadFile(configPath(variant))),
               ConfigError);
  if (kind == "kalman") {
    const auto& o = dynamic_cast<const KalmanFilter&>(*f).options();
    EXPECT_EQ(o.accel_update, "per_vo");
    EXPECT_EQ(o.w_position_m2, 0.150);
    EXPECT_EQ(o.w_velocity_m2_s2, 0.150);
    EXPECT_EQ(o.w_acceleration_m2_s4, 0.150);
    EXPECT_EQ(o.v_vo_m2, 0.100);
    EXPECT_EQ(o.v_accel_m2_s4, 0.100);
    EXPECT_EQ(o.reference_rate_hz, 13.0);
  } else if (kind == "luenberger") {
    const auto& o = dynamic_cast<const LuenbergerObserver&>(*f).options();
    const std::array<double, 6> book = {0.210, 0.005, 0.020, 0.100, 0.000, 0.300};
    EXPECT_EQ(o.l, book);
    EXPECT_EQ(o.accel_offset_gain, 0.0);
    EXPECT_EQ(o.ultrasonic_weight, 0.0);
  } else {
    EXPECT_EQ(dynamic_cast<const ComplementaryFilter&>(*f).options().ultrasonic_weight, 0.0);
  }
}

TEST_P(BookVariant, RangesHaveNoEffect) {
  // Two runs whose ranges differ (1 cm against 1 m of noise on the same draws, so every other
  // sensor sees the same random numbers): the book variant's estimates are identical, the tuned
  // filter's are not (so the comparison can fail).
  const std::string kind = GetParam();
  RunOptions ro;
  ro.duration_s = 15.0;
  for (const std::string& name : {kind + "_book", kind}) {
    std::vector<Record> runs[2];
    int used = 0;
    for (int k = 0; k < 2; ++k) {
      SensorNoise noise;
      noise.range_m = k == 0 ? 0.01 : 1.0;
      const auto f = makeFromShippedFile(name);
      runs[k] = run(*f, Truth{}, noise, ro, 21);
      used += f->diagnostics().range_used;
    }
    ASSERT_EQ(runs[0].size(), runs[1].size());
    double max_diff = 0.0;
    for (size_t i = 0; i < runs[0].size(); ++i) {
      max_diff = std::max(
          max_diff,
          (runs[0][i].est.T_W_B.translation() - runs[1][i].est.T_W_B.translation()).norm());
      max_diff = std::max(max_diff, (runs[0][i].est.v_W_m_s - runs[1][i].est.v_W_m_s).norm());
    }
    std::cout << name << ": ranges used " << used << ", largest change of the estimate " << max_diff
              << "\n";
    if (name == kind) {
      EXPECT_GT(used, 0) << name;
      EXPECT_GT(max_diff, 1e-3) << name;
    } else {
      EXPECT_EQ(used, 0) << name;
      EXPECT_EQ(max_diff, 0.0) << name;
    }
  }
}

TEST_P(BookVariant, TracksAKnownTrajectoryFromVoAndImuAlone) {
  const std::string name = GetParam() + "_book";
  const auto f = makeFromShippedFile(name);
  const std::vector<Record> recs = run(*f, Truth{}, SensorNoise{}, RunOptions{}, 5);
  const Errors e = errorsBetween(recs, 10.0, 40.0);
  std::cout << name << ": position RMSE " << e.pos_rmse_m << " m, velocity RMSE " << e.vel_rmse_m_s
            << " m/s\n";
  EXPECT_GT(e.n, 1000);
  EXPECT_LT(e.pos_rmse_m, 0.05);  // VO noise 2 cm per axis
  EXPECT_LT(e.vel_rmse_m_s, 0.25);
}

INSTANTIATE_TEST_SUITE_P(Filters, BookVariant,
                         ::testing::Values("kalman", "luenberger", "complementary"));

TEST(BookVariant, LuenbergerHasNoOffsetState) {
  // An accelerometer bias: the tuned observer's offset estimate follows it, the book's stays 0.
  SensorNoise noise;
  noise.accel_bias_m_s2 = Vec3(0.2, -0.1, 0.15);
  for (const std::string& name : {std::string("luenberger_book"), std::string("luenberger")}) {
    const auto f = makeFromShippedFile(name);
    run(*f, Truth{}, noise, RunOptions{}, 9);
    const Vec3 b = dynamic_cast<const LuenbergerObserver&>(*f).accelOffsetEstimate();
    std::cout << name << ": offset estimate " << b.transpose() << " m/s^2\n";
    if (name == "luenberger_book") {
      EXPECT_EQ(b, Vec3::Zero());
    } else {
      EXPECT_GT(b.norm(), 0.05);
    }
  }
}

TEST(BookVariant, KalmanPerVoStepUsesOneAccelerationPerStep) {
  // With accel_update per_vo the IMU samples between two VO steps change nothing until the step:
  // the estimate right after a sample equals the prediction from the last VO.
  const auto f = makeFromShippedFile("kalman_book");
  auto& kf = dynamic_cast<KalmanFilter&>(*f);
  RunOptions ro;
  ro.duration_s = 5.0;
  run(*f, Truth{}, SensorNoise{}, ro, 3);
  const auto x_before = kf.state();
  ImuSample s;
  s.t_ns = fromSeconds(5.001);
  s.accel_m_s2 = Vec3(3.0, 0.0, kG);
  s.gyro_rad_s.setZero();
  f->addImu(s);
  EXPECT_EQ(kf.state(), x_before);
  const auto g = makeFromShippedFile("kalman");
  run(*g, Truth{}, SensorNoise{}, ro, 3);
  const auto y_before = dynamic_cast<KalmanFilter&>(*g).state();
  g->addImu(s);
  EXPECT_NE(dynamic_cast<KalmanFilter&>(*g).state(), y_before);
}

// The shared outlier rule: far from the estimate is refused, unless it closes a run of
// relock_after_samples mutually consistent heights; no estimate, no gate; 0 disables relocking.
TEST(RangeHeightGate, RefusesOutliersAndRelocksOnAConsistentRun) {
  UltrasonicOptions us;
  us.max_innovation_m = 0.5;
  us.relock_after_samples = 3;
  us.relock_consistency_m = 0.1;
  RangeHeightGate gate;
  using V = RangeHeightGate::Verdict;
  EXPECT_EQ(gate.check(2.0, std::nullopt, us), V::kUsed);
  EXPECT_EQ(gate.check(2.3, 2.0, us), V::kUsed);       // within 0.5 m
  EXPECT_EQ(gate.check(3.0, 2.0, us), V::kRejected);   // run 1
  EXPECT_EQ(gate.check(3.05, 2.0, us), V::kRejected);  // run 2
  EXPECT_EQ(gate.check(3.1, 2.0, us), V::kRelocked);   // run 3: the estimate is what is off
  EXPECT_EQ(gate.check(4.0, 2.0, us), V::kRejected);   // a jump breaks the run
  us.relock_after_samples = 0;
  RangeHeightGate never;
  for (int k = 0; k < 20; ++k) EXPECT_EQ(never.check(3.0, 2.0, us), V::kRejected);
  us.max_innovation_m = 0.0;  // no gate
  EXPECT_EQ(never.check(9.0, 2.0, us), V::kUsed);
}

}  // namespace
}  // namespace quadvio::backend
