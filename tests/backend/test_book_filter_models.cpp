// The book filters' models on their own: inputs (range to height, acceleration to W), the
// complementary filter's closed forms and the Kalman filter's NEES on the linear model.
#include "book_filter_fixtures.hpp"

namespace quadvio::backend {
namespace {
using namespace book_filter_test;
TEST(BookFilterInputs, RangeToHeightAndAccelerationToWorld) {
  UltrasonicOptions us;
  us.t_B_U_m = Vec3(0.02, -0.01, -0.05);
  us.floor_z_W_m = 0.3;
  us.max_tilt_deg = 30.0;
  const Quat q(rotationFromRollPitchYaw(0.2, -0.15, 1.0));
  const Vec3 p(0.4, -0.2, 1.7);
  // Where the beam (-z_B from the sensor) meets the floor z = 0.3.
  const Vec3 p_U = p + q * us.t_B_U_m;
  const Vec3 d = q * Vec3(0.0, 0.0, -1.0);
  const double r = (us.floor_z_W_m - p_U.z()) / d.z();
  const std::optional<double> z = BookFilterBase::heightFromRange(q, r, us);
  ASSERT_TRUE(z.has_value());
  EXPECT_NEAR(*z, p.z(), 1e-12);
  EXPECT_FALSE(
      BookFilterBase::heightFromRange(Quat(rotationFromRollPitchYaw(0.6, 0.0, 0.0)), r, us));
  const Vec3 a_W(0.3, -0.2, 0.5);
  const Vec3 f_B = q.conjugate() * (a_W + Vec3(0.0, 0.0, kG));
  EXPECT_LT((BookFilterBase::worldAcceleration(q, f_B, kG) - a_W).norm(), 1e-12);
}

// ---------------------------------------------------------------------------------------------
// Complementary filter structure

TEST(ComplementaryFilter, AccelerometerOffsetBiasesVelocityByOffsetTimesTau) {
  // The high-pass G2 of (7.47) turns a constant accelerometer offset b into a velocity offset
  // b tau (not a drift), and the differentiated position (intended (7.49)) holds the rest.
  const auto f = makeFromShippedFile("complementary");
  const double tau = dynamic_cast<const ComplementaryFilter&>(*f).timeConstantS();
  Truth still;
  still.amp.setZero();
  still.attitude_scale = 0.0;  // so that the offset in B is the offset in W
  SensorNoise noise = SensorNoise::none();
  noise.accel_bias_m_s2 = Vec3(0.1, -0.05, 0.0);
  RunOptions ro;
  ro.duration_s = 30.0;
  ro.vo_jitter_ms = 0.0;  // the steady state below is for a constant T
  const std::vector<Record> recs = run(*f, still, noise, ro, 1);
  const Vec3 v = recs.back().est.v_W_m_s;
  // The discrete high-pass's steady state: b T / (1 - exp(-T/tau)) ~ b (tau + T/2).
  const double T = toSeconds(kVoPeriod);
  const double gain = T / (1.0 - std::exp(-T / tau));
  std::cout << "complementary, offset (0.1, -0.05, 0) m/s^2: velocity " << v.transpose()
            << " m/s; b T / (1 - exp(-T/tau)) = (" << 0.1 * gain << ", " << -0.05 * gain
            << "), tau " << tau << " s\n";
  EXPECT_NEAR(v.x(), 0.1 * gain, 0.03 * 0.1 * gain);
  EXPECT_NEAR(v.y(), -0.05 * gain, 0.03 * 0.05 * gain);
  EXPECT_NEAR(v.z(), 0.0, 1e-6);
}

TEST(ComplementaryFilter, ExactOnNoiseFreeConstantVelocity) {
  const auto f = makeFromShippedFile("complementary");
  Truth ramp;  // constant velocity: a sinusoid of tiny frequency would do; use sin ~ linear
  ramp.amp = Vec3(100.0, -50.0, 10.0);
  ramp.freq = Vec3(1e-3, 1e-3, 1e-3);  // v = amp freq = (0.1, -0.05, 0.01) m/s, a ~ 0
  ramp.phase.setZero();
  SensorNoise noise = SensorNoise::none();
  RunOptions ro;
  ro.duration_s = 10.0;
  const std::vector<Record> recs = run(*f, ramp, noise, ro, 1);
  const Record& last = recs.back();
  EXPECT_LT((last.est.v_W_m_s - last.v_true).norm(), 1e-3) << last.est.v_W_m_s.transpose();
}

// ---------------------------------------------------------------------------------------------
// Kalman consistency on the linear model

/// Two-sided chi-square bounds (Wilson-Hilferty) for dof k at standard-normal quantile z.
std::pair<double, double> chi2Bounds(double k, double z) {
  const auto q = [k](double zz) {
    const double c = 2.0 / (9.0 * k);
    return k * std::pow(1.0 - c + zz * std::sqrt(c), 3.0);
  };
  return {q(-z), q(z)};
}

TEST(KalmanFilter, NeesOverSeedsIsWithinChiSquareBoundsOnTheLinearModel) {
  // Truth drawn from the filter's own model (7.44)-(7.45): x[k+1] = Phi(dt) x[k] + w, w ~ N(0,
  // Q(dt)), at every event (IMU 200 Hz, VO 13 Hz); measurements with R; x0 ~ N(x^0, P0).
  const auto proto = makeFromShippedFile("kalman");
  const KalmanFilterOptions ko = dynamic_cast<const KalmanFilter&>(*proto).options();
  const BookFilterInputOptions in = proto->inputOptions();
  const int seeds = 60;
  const std::vector<int> check_vo = {5, 20, 60, 150, 250};  // VO indices where NEES is taken
  std::vector<double> nees9(check_vo.size(), 0.0), nees6(check_vo.size(), 0.0);
  for (int seed = 0; seed < seeds; ++seed) {
    std::mt19937 rng(1000 + seed);
    std::normal_distribution<double> n01(0.0, 1.0);
    KalmanFilter kf(ko, in);
    KalmanFilter::Vector9 x;
    for (int a = 0; a < 3; ++a) {
      x(3 * a) = 2.0 * n01(rng);
      x(3 * a + 1) = std::sqrt(ko.p0_velocity_m2_s2) * n01(rng);
      x(3 * a + 2) = std::sqrt(ko.p0_acceleration_m2_s4) * n01(rng);
    }
    const KalmanFilter::Vector9 qstd =
        KalmanFilter::processNoise(ko, 1.0).diagonal().cwiseSqrt();  // per second
    Timestamp t = 0, next_imu = kImuPeriod, next_vo = 0;
    int vo_index = 0;
    size_t check = 0;
    AttitudeSample att;  // identity attitude: the IMU measures a_W + g directly
    while (check < check_vo.size()) {
      const Timestamp tn = std::min(next_imu, next_vo);
      const double dt = toSeconds(tn - t);
      if (dt > 0.0) {
        x = KalmanFilter::transition(dt) * x;
        for (int i = 0; i < 9; ++i) x(i) += qstd(i) * std::sqrt(dt) * n01(rng);
      }
      t = tn;
      att.t_ns = t;
      kf.addAttitude(att);
      if (t == next_vo) {
        VoMeasurement vo;
        vo.t_ns = t;
        vo.status = VoMeasurement::Status::kOk;
        Vec3 p;
        for (int a = 0; a < 3; ++a) p[a] = x(3 * a) + std::sqrt(ko.v_vo_m2) * n01(rng);
        vo.T_W_B = SE3(Quat::Identity(), p);
        kf.addVo(vo);
        if (vo_index == check_vo[check]) {
          const KalmanFilter::Vector9 e = kf.state() - x;
          nees9[check] += e.dot(kf.covariance().ldlt().solve(e));
          const StateEstimate est = kf.estimate();
          Eigen::Matrix<double, 6, 1> e6;
          e6 << est.T_W_B.translation() - Vec3(x(0), x(3), x(6)),
              est.v_W_m_s - Vec3(x(1), x(4), x(7));
          Eigen::Matrix<double, 6, 6> P6;
          const auto& C = *est.covariance;
          P6 << C.block<3, 3>(0, 0), C.block<3, 3>(0, 6), C.block<3, 3>(6, 0), C.block<3, 3>(6, 6);
          nees6[check] += e6.dot(P6.ldlt().solve(e6));
          ++check;
        }
        ++vo_index;
        next_vo += kVoPeriod;
      } else {
        ImuSample s;
        s.t_ns = t;
        for (int a = 0; a < 3; ++a) {
          s.accel_m_s2[a] = x(3 * a + 2) + std::sqrt(ko.v_accel_m2_s4) * n01(rng);
        }
        s.accel_m_s2.z() += kG;
        kf.addImu(s);
        next_imu += kImuPeriod;
      }
    }
  }
  // 99.9 % two-sided per check (z = 3.29): the average over seeds of a chi2(k) NEES, times the
  // number of seeds, is chi2(k seeds).
  for (size_t c = 0; c < check_vo.size(); ++c) {
    const auto b9 = chi2Bounds(9.0 * seeds, 3.29), b6 = chi2Bounds(6.0 * seeds, 3.29);
    std::cout << "Kalman NEES at VO #" << check_vo[c] << ": 9-state " << nees9[c] / seeds << " in ["
              << b9.first / seeds << ", " << b9.second / seeds << "], position+velocity "
              << nees6[c] / seeds << " in [" << b6.first / seeds << ", " << b6.second / seeds
              << "]\n";
    EXPECT_GT(nees9[c], b9.first);
    EXPECT_LT(nees9[c], b9.second);
    EXPECT_GT(nees6[c], b6.first);
    EXPECT_LT(nees6[c], b6.second);
  }
}

}  // namespace
}  // namespace quadvio::backend
