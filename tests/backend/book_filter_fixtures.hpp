#pragma once
// Shared by the book-filter tests: a known trajectory, its simulated VO, IMU, attitude and
// ultrasonic data, a runner feeding a filter in time order, and error summaries.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <functional>
#include <iostream>
#include <memory>
#include <random>
#include <vector>

#include "quadvio/backend/filters/book_filters.hpp"
#include "quadvio/backend/filters/complementary_filter.hpp"
#include "quadvio/backend/filters/kalman_filter.hpp"
#include "quadvio/backend/filters/luenberger_observer.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"
#include "test_util.hpp"

namespace quadvio::backend::book_filter_test {

constexpr double kG = 9.81;
inline const Duration kImuPeriod = fromMilliseconds(5);        // 200 Hz
inline const Duration kAttitudePeriod = fromMilliseconds(10);  // 100 Hz
inline const Duration kVoPeriod = 76'923'077;                  // 13 Hz, the book's vision rate
inline const Duration kRangePeriod = fromMilliseconds(50);     // 20 Hz

inline std::string configPath(const std::string& name) {
  return std::string(QUADVIO_SOURCE_DIR) + "/config/estimators/" + name + ".yaml";
}

inline std::unique_ptr<BookFilterBase> makeFromShippedFile(const std::string& name) {
  return makeBookFilter(name, ConfigNode::loadFile(configPath(name)));
}

/// A known smooth trajectory: position sinusoids around 1.5 m height, small roll/pitch, slow yaw.
struct Truth {
  Vec3 amp{0.6, 0.4, 0.25}, freq{0.5, 0.35, 0.6}, phase{0.0, 0.7, 0.3};
  Vec3 offset{0.0, 0.0, 1.5};
  double attitude_scale = 1.0;  // 0: level and facing +x all the time

  Vec3 p(double t) const {
    Vec3 r;
    for (int i = 0; i < 3; ++i) r[i] = offset[i] + amp[i] * std::sin(freq[i] * t + phase[i]);
    return r;
  }
  Vec3 v(double t) const {
    Vec3 r;
    for (int i = 0; i < 3; ++i) r[i] = amp[i] * freq[i] * std::cos(freq[i] * t + phase[i]);
    return r;
  }
  Vec3 a(double t) const {
    Vec3 r;
    for (int i = 0; i < 3; ++i) {
      r[i] = -amp[i] * freq[i] * freq[i] * std::sin(freq[i] * t + phase[i]);
    }
    return r;
  }
  Quat q(double t) const {
    const double k = attitude_scale;
    const Mat3 R =
        rotationFromRollPitchYaw(k * 0.10 * std::sin(0.8 * t), k * 0.08 * std::sin(0.6 * t + 1.0),
                                 k * 0.3 * std::sin(0.1 * t));
    return Quat(R);
  }
  Vec3 omegaB(double t) const {
    const double h = 1e-4;
    return logSO3(q(t - h).conjugate() * q(t + h)) / (2.0 * h);
  }
};

struct SensorNoise {
  double vo_m = 0.02;        // per axis, white
  double accel_m_s2 = 0.05;  // per axis, white
  Vec3 accel_bias_m_s2 = Vec3::Zero();
  double range_m = 0.01;
  double range_invalid_prob = 0.02;

  /// No white noise and no invalid ranges (a bias may still be set).
  static SensorNoise none() {
    SensorNoise n;
    n.vo_m = 0.0;
    n.accel_m_s2 = 0.0;
    n.range_m = 0.0;
    n.range_invalid_prob = 0.0;
    return n;
  }
};

/// One estimate and the truth at its time.
struct Record {
  double t_s;
  StateEstimate est;
  Vec3 p_true, v_true;
};

struct RunOptions {
  double duration_s = 40.0;
  /// VO withheld (not sent) in these [start, end) seconds.
  std::vector<std::pair<double, double>> vo_gaps;
  /// Every n-th IMU sample has a NaN acceleration (0: none); every n-th VO a NaN position.
  int nan_imu_every = 0;
  int nan_vo_every = 0;
  /// Each VO interval is 1/13 s plus a uniform draw in [-jitter, jitter], so the filters see
  /// varying steps T.
  double vo_jitter_ms = 15.0;
  /// From this time on every VO position is off by vo_offset_m (a VO that jumped or drifted).
  double vo_offset_from_s = std::numeric_limits<double>::infinity();
  Vec3 vo_offset_m = Vec3::Zero();
};

/// Streams the sensors of `truth` into `filter` in time order and records the estimate after
/// every IMU sample.
inline std::vector<Record> run(Estimator& filter, const Truth& truth, const SensorNoise& noise,
                               const RunOptions& ro, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const Vec3 t_B_U(0.0, 0.0, -0.05);  // as config/estimators/*.yaml
  std::vector<Record> out;
  const Duration end = fromSeconds(ro.duration_s);
  Timestamp next_imu = 0, next_att = 0, next_vo = fromMilliseconds(20), next_range = 0;
  int imu_count = 0, vo_count = 0;
  while (true) {
    // Attitude first on ties, so that the IMU and range samples at the same time can use it.
    const Timestamp t = std::min({next_att, next_imu, next_vo, next_range});
    if (t > end) break;
    const double ts = toSeconds(t);
    if (t == next_att) {
      AttitudeSample s;
      s.t_ns = t;
      s.q_W_B = truth.q(ts);
      s.omega_B_rad_s = truth.omegaB(ts);
      filter.addAttitude(s);
      next_att += kAttitudePeriod;
    } else if (t == next_imu) {
      ImuSample s;
      s.t_ns = t;
      const Vec3 f_B = truth.q(ts).conjugate() * (truth.a(ts) + Vec3(0.0, 0.0, kG));
      s.accel_m_s2 =
          f_B + noise.accel_bias_m_s2 + noise.accel_m_s2 * Vec3(n01(rng), n01(rng), n01(rng));
      s.gyro_rad_s = truth.omegaB(ts);
      ++imu_count;
      if (ro.nan_imu_every > 0 && imu_count % ro.nan_imu_every == 0) {
        s.accel_m_s2.x() = std::numeric_limits<double>::quiet_NaN();
      }
      filter.addImu(s);
      out.push_back({ts, filter.estimate(), truth.p(ts), truth.v(ts)});
      next_imu += kImuPeriod;
    } else if (t == next_vo) {
      bool in_gap = false;
      for (const auto& g : ro.vo_gaps) in_gap = in_gap || (ts >= g.first && ts < g.second);
      if (!in_gap) {
        VoMeasurement vo;
        vo.t_ns = t;
        vo.status = VoMeasurement::Status::kOk;
        vo.inliers = 100;
        Vec3 p = truth.p(ts) + noise.vo_m * Vec3(n01(rng), n01(rng), n01(rng));
        if (ts >= ro.vo_offset_from_s) p += ro.vo_offset_m;
        vo.T_W_B = SE3(truth.q(ts), p);
        ++vo_count;
        if (ro.nan_vo_every > 0 && vo_count % ro.nan_vo_every == 0) {
          vo.T_W_B = SE3(truth.q(ts), Vec3(std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0));
        }
        filter.addVo(vo);
      }
      next_vo += kVoPeriod + fromSeconds(1e-3 * ro.vo_jitter_ms * (2.0 * u01(rng) - 1.0));
    } else {
      RangeSample r;
      r.t_ns = t;
      const Mat3 R = truth.q(ts).toRotationMatrix();
      const Vec3 p_U = truth.p(ts) + R * t_B_U;
      r.range_m = p_U.z() / R(2, 2) + noise.range_m * n01(rng);  // along -z_B to the floor z = 0
      r.valid = u01(rng) >= noise.range_invalid_prob;
      if (!r.valid) r.range_m = 0.0;
      filter.addRange(r);
      next_range += kRangePeriod;
    }
  }
  return out;
}

struct Errors {
  double pos_rmse_m = 0.0;
  double vel_rmse_m_s = 0.0;
  int n = 0;
};

inline Errors errorsBetween(const std::vector<Record>& recs, double t0, double t1) {
  Errors e;
  double sp = 0.0, sv = 0.0;
  for (const Record& r : recs) {
    if (r.t_s < t0 || r.t_s >= t1) continue;
    sp += (r.est.T_W_B.translation() - r.p_true).squaredNorm();
    sv += (r.est.v_W_m_s - r.v_true).squaredNorm();
    ++e.n;
  }
  if (e.n > 0) {
    e.pos_rmse_m = std::sqrt(sp / e.n);
    e.vel_rmse_m_s = std::sqrt(sv / e.n);
  }
  return e;
}

inline Vec3 meanVelocityError(const std::vector<Record>& recs, double t0, double t1) {
  Vec3 sum = Vec3::Zero();
  int n = 0;
  for (const Record& r : recs) {
    if (r.t_s < t0 || r.t_s >= t1) continue;
    sum += r.est.v_W_m_s - r.v_true;
    ++n;
  }
  return n > 0 ? Vec3(sum / n) : Vec3::Zero();
}

// allFinite(const StateEstimate&): core's (quadvio/core/state.hpp).
using quadvio::allFinite;

}  // namespace quadvio::backend::book_filter_test
