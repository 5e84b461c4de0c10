#include "quadvio/backend/window/initialiser.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "quadvio/backend/state_layout.hpp"
#include "quadvio/backend/visual_inertial_alignment.hpp"
#include "quadvio/backend/window/rest_tests.hpp"

namespace quadvio::backend::window {

Initialiser::Initialiser(const SlidingWindowOptions& o, const calib::StereoRig& rig)
    : o_(o), rig_(rig) {}

std::optional<StartState> Initialiser::tryStart(const FrameTracks& f,
                                                const std::deque<FrameTracks>& recent,
                                                ImuBuffer& imu,
                                                const std::deque<RangeSample>& ranges) {
  if (auto s = tryStatic(f, recent, imu)) {
    if (gauge_) {
      const Vec3 rpy = rollPitchYawFromRotation(s->x.T_W_B.rotationMatrix());
      const double yaw0 = rollPitchYawFromRotation(gauge_->rotationMatrix()).z();
      s->x.T_W_B =
          SE3(Quat(rotationFromRollPitchYaw(rpy.x(), rpy.y(), yaw0)), gauge_->translation());
    }
    heightFromRange(f.t_ns, ranges, &*s);
    failure_.clear();
    return s;
  }
  // Not at rest: the moving start, if on; the failure reports both reasons.
  if (!o_.initialisation.moving_start) return std::nullopt;
  std::string moving_failure;
  auto s = tryMoving(f, recent, imu, &moving_failure);
  if (!s) {
    failure_ += "; " + moving_failure;
    return std::nullopt;
  }
  heightFromRange(f.t_ns, ranges, &*s);
  failure_.clear();
  return s;
}

std::optional<StartState> Initialiser::tryStatic(const FrameTracks& f,
                                                 const std::deque<FrameTracks>& recent,
                                                 ImuBuffer& imu_buffer) {
  const auto& oi = o_.initialisation;
  const std::vector<ImuSample>& imu = imu_buffer.samples();
  const Timestamp t_ns = f.t_ns;
  const Timestamp t0 = t_ns - fromSeconds(oi.window_s);
  Timestamp first = t_ns;
  int n = 0;
  Vec3 g_mean = Vec3::Zero(), a_mean = Vec3::Zero();
  for (const auto& s : imu) {
    if (s.t_ns >= t0 && s.t_ns <= t_ns) {
      g_mean += s.gyro_rad_s;
      a_mean += s.accel_m_s2;
      first = std::min(first, s.t_ns);
      ++n;
    }
  }
  const double span_s = toSeconds(t_ns - first);
  if (n < 10 || span_s < 0.9 * oi.window_s) {
    failure_ = "initialisation: IMU covers " + fmtNumber(span_s) + " s before the frame, need " +
               fmtNumber(0.9 * oi.window_s) + " s (0.9 x initialisation.window_s)";
    return std::nullopt;
  }
  g_mean /= n;
  a_mean /= n;
  const RestThresholds th{"initialisation", oi.max_mean_rate_rad_s, oi.max_gravity_error_m_s2,
                          oi.max_parallax_px, oi.min_features};
  // The biases are unknown: the mean rate is tested as it is (a gyro bias below the threshold
  // passes; the parallax test catches a slow rotation).
  const RestCheck imu_rest = checkImuRest(imu, t0, t_ns, ImuBias{}, o_.imu.gravity_m_s2, th);
  if (!imu_rest.at_rest) {
    failure_ = imu_rest.reason;
    return std::nullopt;
  }
  const FrameTracks* ref = restReference(recent, t_ns, oi.window_s);
  if (ref == nullptr) {
    failure_ = "initialisation: no frame between " + fmtNumber(0.5 * oi.window_s) + " and " +
               fmtNumber(oi.window_s) +
               " s before this one (initialisation.window_s) for the parallax check";
    return std::nullopt;
  }
  const RestCheck vis = checkVisualRest(*ref, f, th);
  if (!vis.at_rest) {
    failure_ = vis.reason;
    return std::nullopt;
  }
  StartState s;
  // R_W_B maps the measured specific force (up in B) onto +z_W; yaw is free (set to 0).
  Quat q = Quat::FromTwoVectors(a_mean.normalized(), Vec3::UnitZ());
  const Vec3 rpy = rollPitchYawFromRotation(q.toRotationMatrix());
  q = Quat(rotationFromRollPitchYaw(rpy.x(), rpy.y(), 0.0));
  s.x.T_W_B = SE3(q, Vec3::Zero());
  s.x.v_W = Vec3::Zero();
  s.bias.gyro_rad_s = g_mean;
  s.bias.accel_m_s2 = Vec3::Zero();
  imu_buffer.raiseNoiseToVibration(t0, t_ns, oi.noise_inflation_ratio);
  // The mean specific force and the mean rate with their standard errors per axis: the
  // static-gravity factor's, and the start prior's gyro-bias sigma (startSigmas).
  Vec3 a_var = Vec3::Zero(), g_var = Vec3::Zero();
  for (const auto& m : imu) {
    if (m.t_ns >= t0 && m.t_ns <= t_ns) {
      a_var += (m.accel_m_s2 - a_mean).cwiseAbs2();
      g_var += (m.gyro_rad_s - g_mean).cwiseAbs2();
    }
  }
  const Vec3 sigma_mean =
      (a_var / std::max(1, n - 1) / n).cwiseSqrt().cwiseMax(Vec3::Constant(1e-4));
  s.gravity = makeStaticGravityResidual(a_mean, sigma_mean, o_.imu.gravity_m_s2);
  s.gyro_bias_sigma_rad_s =
      (g_var / std::max(1, n - 1) / n).cwiseSqrt().cwiseMax(Vec3::Constant(1e-6));
  return s;
}

// The height of the start is the median of the valid ranges of the initialisation window seen
// along the beam (the floor is z = 0 in W), each moved to t_ns by the start's vertical velocity
// (0 at rest; at the moving start's 0.1 m/s the window's median was ~1.5 cm behind); without one
// it stays as given (0, or the start gauge's height). x and y are kept. It sets the start prior's
// height sigma to the median's standard error: z is measured, not a gauge, and a 1 mm prior
// (initialisation.sigma_position_m) held the ~5 mm error of 6 readings against every later range.
void Initialiser::heightFromRange(Timestamp t_ns, const std::deque<RangeSample>& ranges,
                                  StartState* s) const {
  s->height_sigma_m = 0.0;
  const auto& u = o_.ultrasonic;
  if (!u.enabled) return;
  NavState* x = &s->x;
  const Mat3 R = x->T_W_B.rotationMatrix();
  const Vec3 d = R * (u.T_B_U.quaternion() * Vec3::UnitZ());
  if (!(d.z() < -0.5)) return;
  std::vector<double> z;
  for (const auto& r : ranges) {
    if (r.t_ns > t_ns || r.t_ns < t_ns - fromSeconds(o_.initialisation.window_s) || !r.valid ||
        r.range_m < u.min_range_m || r.range_m > u.max_range_m) {
      continue;
    }
    z.push_back(-r.range_m * d.z() - (R * u.T_B_U.translation()).z() +
                x->v_W.z() * toSeconds(t_ns - r.t_ns));
  }
  if (z.empty()) return;
  // Even count: the mean of the two middle values (the upper one alone is biased up, ~0.2 sigma
  // for 6 readings).
  std::sort(z.begin(), z.end());
  const size_t n = z.size();
  const double median = n % 2 == 1 ? z[n / 2] : 0.5 * (z[n / 2 - 1] + z[n / 2]);
  const Vec3 p = x->T_W_B.translation();
  x->T_W_B = SE3(x->T_W_B.quaternion(), Vec3(p.x(), p.y(), median));
  // Standard error of a median of Gaussian readings: sqrt(pi / 2) sigma / sqrt(n) (the beam's
  // tilt factor -d_z is ~1 at a start).
  s->height_sigma_m = std::sqrt(0.5 * M_PI) * u.sigma_m / std::sqrt(static_cast<double>(n));
}

// The moving start (VINS-Mono §V with stereo, visual_inertial_alignment.hpp) over the frames of
// the last moving_window_s. Gauge: with a gauge the span's first frame takes the gauge's x, y, z
// and yaw (an approximation: the motion from take-off to that frame is unknown) and the rest is
// chained from it; the height of f then comes from the ultrasonic when a valid range is seen, as
// at the static start.
std::optional<StartState> Initialiser::tryMoving(const FrameTracks& f,
                                                 const std::deque<FrameTracks>& recent,
                                                 const ImuBuffer& imu, std::string* reason) const {
  const auto& oi = o_.initialisation;
  const Timestamp from = f.t_ns - fromSeconds(oi.moving_window_s);
  std::vector<FrameTracks> span;
  for (const auto& r : recent) {
    if (r.t_ns >= from && r.t_ns < f.t_ns) span.push_back(r);
  }
  span.push_back(f);
  const double covered_s = toSeconds(f.t_ns - span.front().t_ns);
  if (covered_s < 0.9 * oi.moving_window_s) {
    *reason = "initialisation: moving start: frames cover " + fmtNumber(covered_s) + " s, need " +
              fmtNumber(0.9 * oi.moving_window_s) + " s (0.9 x initialisation.moving_window_s)";
    return std::nullopt;
  }
  // The IMU model in use (densities raised at rest), not only the configured one.
  SlidingWindowOptions in_use = o_;
  in_use.imu.noise = imu.noise();
  const VisualInertialAlignmentOptions ao = movingStartAlignmentOptions(in_use);
  const VisualInertialAlignmentResult a = alignVisualInertial(span, rig_, imu.samples(), ao);
  if (!a.ok) {
    *reason = a.failure;
    return std::nullopt;
  }
  // The alignment's W has the first frame at the origin with yaw 0: map it onto the gauge.
  SE3 T_W_Wa;
  if (gauge_) {
    const double yaw0 = rollPitchYawFromRotation(gauge_->rotationMatrix()).z();
    T_W_Wa = SE3(Quat(rotationFromRollPitchYaw(0.0, 0.0, yaw0)), gauge_->translation());
  }
  StartState s;
  s.moving = true;
  s.x.T_W_B = T_W_Wa * a.frames.back().T_W_B;
  s.x.v_W = T_W_Wa.quaternion() * a.frames.back().v_W;
  s.bias = a.bias;
  s.moving_gravity_norm_m_s2 = a.gravity_norm_before_refinement_m_s2;
  s.moving_min_inliers = a.frames.back().inliers;
  for (size_t k = 1; k < a.frames.size(); ++k) {
    s.moving_min_inliers = std::min(s.moving_min_inliers, a.frames[k].inliers);
  }
  s.moving_residual_rms = a.residual_rms;
  return s;
}

Eigen::VectorXd Initialiser::startSigmas(const StartState& s) const {
  const auto& oi = o_.initialisation;
  Eigen::VectorXd sigma(kStateTangentSize);
  const double rp = s.moving ? oi.moving_sigma_roll_pitch_rad : oi.sigma_roll_pitch_rad;
  const double v = s.moving ? oi.moving_sigma_velocity_m_s : oi.sigma_velocity_m_s;
  sigma << Vec3::Constant(oi.sigma_position_m), rp, rp, oi.sigma_yaw_rad, Vec3::Constant(v),
      Vec3::Constant(oi.sigma_gyro_bias_rad_s), Vec3::Constant(oi.sigma_accel_bias_m_s2);
  // Static start: roll/pitch come from the mean specific force the static-gravity factor already
  // holds; a roll/pitch prior about them counted that data twice (tilt sigma 8.8 mrad at the first
  // frame where the accelerometer-bias sigma leaves 0.1 / 9.81 = 10.2 mrad). No prior on them.
  if (!s.moving && s.gravity) {
    sigma(3) = sigma(4) = std::numeric_limits<double>::infinity();
  }
  // A height from the ranges is as good as they are (x, y stay the gauge).
  sigma(2) = std::max(sigma(2), s.height_sigma_m);
  // The static start measured the gyro bias as the mean rate: its sigma is that mean's standard
  // error (rotor vibration included), not initialisation.sigma_gyro_bias_rad_s. With the
  // configured 0.005 rad/s against the book IMU's 3.1e-4 (1.7e-4 rad/s/sqrt(Hz) over 0.3 s) the
  // window let the first frames pull the bias 5x further off than the start had it and was
  // under-confident in yaw, then over-confident once the data had pulled it back
  // (docs/results/yaw_consistency.md).
  if (!s.moving && s.gyro_bias_sigma_rad_s) sigma.segment<3>(9) = *s.gyro_bias_sigma_rad_s;
  return sigma;
}

}  // namespace quadvio::backend::window
