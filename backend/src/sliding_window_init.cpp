// Rest tests (IMU means and visual parallax), standstill detection, the static and the moving
// initialisation of the sliding window (docs/backend.md, "Standstill detection",
// "Initialisation").
#include <algorithm>
#include <cmath>
#include <limits>

#include "quadvio/backend/visual_inertial_alignment.hpp"
#include "sliding_window_impl.hpp"

namespace quadvio::backend {

using namespace sliding_window_detail;

namespace sliding_window_detail {

RestCheck checkImuRest(const std::vector<ImuSample>& imu, Timestamp t0_ns, Timestamp t1_ns,
                       const ImuBias& bias, double gravity_m_s2, const RestThresholds& th) {
  RestCheck c;
  Vec3 g = Vec3::Zero(), a = Vec3::Zero();
  int n = 0;
  for (const auto& s : imu) {
    if (s.t_ns < t0_ns || s.t_ns > t1_ns) continue;
    g += s.gyro_rad_s;
    a += s.accel_m_s2;
    ++n;
  }
  if (n < 3) {
    c.reason = th.section + ": " + std::to_string(n) + " IMU samples in the rest window, need 3";
    return c;
  }
  const double rate = (g / n - bias.gyro_rad_s).norm();
  if (rate > th.max_mean_rate_rad_s) {
    c.reason = th.section + ": mean rotation rate " + fmt(rate) + " rad/s above " + th.section +
               ".max_mean_rate_rad_s " + fmt(th.max_mean_rate_rad_s) + " (rotating)";
    return c;
  }
  const double g_err = std::abs((a / n - bias.accel_m_s2).norm() - gravity_m_s2);
  if (g_err > th.max_gravity_error_m_s2) {
    c.reason = th.section + ": | |mean accel| - g | = " + fmt(g_err) + " m/s^2 above " +
               th.section + ".max_gravity_error_m_s2 " + fmt(th.max_gravity_error_m_s2) +
               " (accelerating)";
    return c;
  }
  c.at_rest = true;
  return c;
}

RestCheck checkVisualRest(const FrameTracks& ref, const FrameTracks& cur,
                          const RestThresholds& th) {
  RestCheck c;
  std::map<std::uint64_t, Eigen::Vector2d> ref_px;
  for (const auto& ft : ref.features) {
    if (ft.left_px.allFinite()) ref_px[ft.id] = ft.left_px;
  }
  std::vector<double> d;
  for (const auto& ft : cur.features) {
    auto it = ref_px.find(ft.id);
    if (it != ref_px.end() && ft.left_px.allFinite()) d.push_back((ft.left_px - it->second).norm());
  }
  if (static_cast<int>(d.size()) < th.min_features) {
    c.reason = th.section + ": " + std::to_string(d.size()) + " features shared with the frame " +
               fmt(toSeconds(cur.t_ns - ref.t_ns)) + " s before, below " + th.section +
               ".min_features " + std::to_string(th.min_features) + " (parallax not checkable)";
    return c;
  }
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  const double median = d[d.size() / 2];
  if (median > th.max_parallax_px) {
    c.reason = th.section + ": median parallax " + fmt(median) + " px over " +
               fmt(toSeconds(cur.t_ns - ref.t_ns)) + " s above " + th.section +
               ".max_parallax_px " + fmt(th.max_parallax_px) + " (the view moves)";
    return c;
  }
  c.at_rest = true;
  return c;
}

}  // namespace sliding_window_detail

RestThresholds SlidingWindowEstimator::Impl::initThresholds() const {
  return {"initialisation", o.initialisation.max_mean_rate_rad_s,
          o.initialisation.max_gravity_error_m_s2, o.initialisation.max_parallax_px,
          o.initialisation.min_features};
}

RestThresholds SlidingWindowEstimator::Impl::standstillThresholds() const {
  return {"standstill", o.standstill.max_mean_rate_rad_s, o.standstill.max_gravity_error_m_s2,
          o.standstill.max_parallax_px, o.standstill.min_features};
}

const FrameTracks* SlidingWindowEstimator::Impl::restReference(Timestamp t_ns,
                                                               double window_s) const {
  for (const auto& r : recent_frames) {
    const Duration dt = t_ns - r.t_ns;
    if (dt <= fromSeconds(window_s)) {
      return dt >= fromSeconds(0.5 * window_s) ? &r : nullptr;
    }
  }
  return nullptr;
}

// At rest when, over the last standstill.window_s (at least half of it covered by frames), the
// features do not move in the image and the IMU's means show no rotation (against the current
// gyro bias) and no acceleration.
bool SlidingWindowEstimator::Impl::detectStandstill(const FrameTracks& f, const ImuBias& bias) {
  const FrameTracks* ref = restReference(f.t_ns, o.standstill.window_s);
  if (ref == nullptr) return false;
  if (o.standstill.max_range_m > 0.0) {
    for (const RangeSample& r : recent_ranges) {
      if (r.t_ns >= ref->t_ns && r.t_ns <= f.t_ns && r.range_m > o.standstill.max_range_m) {
        return false;  // airborne
      }
    }
  }
  const RestThresholds th = standstillThresholds();
  if (!checkVisualRest(*ref, f, th).at_rest) return false;
  if (!checkImuRest(imu, ref->t_ns, f.t_ns, bias, o.imu.gravity_m_s2, th).at_rest) return false;
  raiseNoiseToVibration(ref->t_ns, f.t_ns, o.initialisation.noise_inflation_ratio);
  // The span since the previous frame on its own as well (vibration can start within the window):
  // from ~10-16 samples, at twice the ratio so that white noise alone does not trigger it.
  raiseNoiseToVibration(recent_frames.back().t_ns, f.t_ns,
                        2.0 * o.initialisation.noise_inflation_ratio);
  return true;
}

// At rest the IMU should read constant values plus white noise at its densities; rotor vibration
// adds far more (EuRoC's MAV: gyro std 0.1 rad/s against the datasheet's 0.0024). The per-axis
// noise over [t0, t1], as white-noise densities (std * sqrt(period)), raises the
// densities when they exceed `ratio` times them, so that the IMU factors do not
// trust a vibrating IMU as a quiet one. Raised only, never lowered; new preintegrations use them.
void SlidingWindowEstimator::Impl::raiseNoiseToVibration(Timestamp t0, Timestamp t1, double ratio) {
  if (!(ratio > 0.0)) return;
  // From first differences, var(x_k+1 - x_k) / 2: white noise and vibration count in full, a slow
  // motion that passed the rest test (a smooth signal) almost not.
  Vec3 g_sq = Vec3::Zero(), a_sq = Vec3::Zero();
  int n = 0;
  const ImuSample* prev = nullptr;
  Timestamp first = t1, last = t0;
  for (const auto& s : imu) {
    if (s.t_ns < t0 || s.t_ns > t1) continue;
    if (prev != nullptr) {
      g_sq += (s.gyro_rad_s - prev->gyro_rad_s).cwiseAbs2();
      a_sq += (s.accel_m_s2 - prev->accel_m_s2).cwiseAbs2();
      ++n;
    }
    prev = &s;
    first = std::min(first, s.t_ns);
    last = std::max(last, s.t_ns);
  }
  if (n < 9) return;
  const double period_s = toSeconds(last - first) / n;
  const double g_density = std::sqrt(g_sq.maxCoeff() / (2.0 * n) * period_s);
  const double a_density = std::sqrt(a_sq.maxCoeff() / (2.0 * n) * period_s);
  if (g_density > ratio * o.imu.noise.gyro_noise_density) {
    o.imu.noise.gyro_noise_density = g_density;
  }
  if (a_density > ratio * o.imu.noise.accel_noise_density) {
    o.imu.noise.accel_noise_density = a_density;
  }
}

bool SlidingWindowEstimator::Impl::tryStaticInit(const FrameTracks& f, NavState* state,
                                                 ImuBias* bias) {
  const Timestamp t_ns = f.t_ns;
  const Timestamp t0 = t_ns - fromSeconds(o.initialisation.window_s);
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
  if (n < 10 || span_s < 0.9 * o.initialisation.window_s) {
    init_failure = "initialisation: IMU covers " + fmt(span_s) + " s before the frame, need " +
                   fmt(0.9 * o.initialisation.window_s) + " s (0.9 x initialisation.window_s)";
    return false;
  }
  g_mean /= n;
  a_mean /= n;
  const RestThresholds th = initThresholds();
  // The biases are unknown: the mean rate is tested as it is (a gyro bias below the threshold
  // passes; the parallax test catches a slow rotation).
  const RestCheck imu_rest = checkImuRest(imu, t0, t_ns, ImuBias{}, o.imu.gravity_m_s2, th);
  if (!imu_rest.at_rest) {
    init_failure = imu_rest.reason;
    return false;
  }
  const FrameTracks* ref = restReference(t_ns, o.initialisation.window_s);
  if (ref == nullptr) {
    init_failure = "initialisation: no frame between " + fmt(0.5 * o.initialisation.window_s) +
                   " and " + fmt(o.initialisation.window_s) +
                   " s before this one (initialisation.window_s) for the parallax check";
    return false;
  }
  const RestCheck vis = checkVisualRest(*ref, f, th);
  if (!vis.at_rest) {
    init_failure = vis.reason;
    return false;
  }
  // R_W_B maps the measured specific force (up in B) onto +z_W; yaw is free (set to 0).
  Quat q = Quat::FromTwoVectors(a_mean.normalized(), Vec3::UnitZ());
  const Vec3 rpy = rollPitchYawFromRotation(q.toRotationMatrix());
  q = Quat(rotationFromRollPitchYaw(rpy.x(), rpy.y(), 0.0));
  state->T_W_B = SE3(q, Vec3::Zero());
  state->v_W = Vec3::Zero();
  bias->gyro_rad_s = g_mean;
  bias->accel_m_s2 = Vec3::Zero();
  raiseNoiseToVibration(t0, t_ns, o.initialisation.noise_inflation_ratio);
  // The mean specific force and its standard error per axis, for the static-gravity factor.
  Vec3 a_var = Vec3::Zero();
  for (const auto& s : imu) {
    if (s.t_ns >= t0 && s.t_ns <= t_ns) a_var += (s.accel_m_s2 - a_mean).cwiseAbs2();
  }
  const Vec3 sigma_mean =
      (a_var / std::max(1, n - 1) / n).cwiseSqrt().cwiseMax(Vec3::Constant(1e-4));
  pending_static_gravity = makeStaticGravityResidual(a_mean, sigma_mean, o.imu.gravity_m_s2);
  init_failure.clear();
  return true;
}

// The height of the start is the median of the valid ranges of the initialisation window seen
// along the beam (the floor is z = 0 in W), each moved to t_ns by the start's vertical velocity
// (0 at rest; at the moving start's 0.1 m/s the window's median was ~1.5 cm behind); without one
// it stays as given (0, or the start gauge's height). x and y are kept. It sets the start prior's
// height sigma to the median's standard error: z is measured, not a gauge, and a 1 mm prior
// (init_sigma_position_m) held the ~5 mm error of 6 readings against every later range.
void SlidingWindowEstimator::Impl::initialHeightFromRange(Timestamp t_ns, NavState* x) {
  start_height_sigma_m = 0.0;
  if (!o.ultrasonic.enabled) return;
  const Mat3 R = x->T_W_B.rotationMatrix();
  const Vec3 d = R * (o.ultrasonic.T_B_U.quaternion() * Vec3::UnitZ());
  if (!(d.z() < -0.5)) return;
  std::vector<double> z;
  for (const auto& r : pending_ranges) {
    if (r.t_ns > t_ns || r.t_ns < t_ns - fromSeconds(o.initialisation.window_s) || !r.valid ||
        r.range_m < o.ultrasonic.min_range_m || r.range_m > o.ultrasonic.max_range_m) {
      continue;
    }
    z.push_back(-r.range_m * d.z() - (R * o.ultrasonic.T_B_U.translation()).z() +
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
  start_height_sigma_m =
      std::sqrt(0.5 * M_PI) * o.ultrasonic.sigma_m / std::sqrt(static_cast<double>(n));
}

// The moving start (VINS-Mono §V with stereo, visual_inertial_alignment.hpp) over the frames of
// the last moving_window_s. Gauge: with setStartGauge() the span's first frame takes the gauge's
// x, y, z and yaw (an approximation: the motion from take-off to that frame is unknown) and the
// rest is chained from it; the height of f then comes from the ultrasonic when a valid range is
// seen, as at the static start.
bool SlidingWindowEstimator::Impl::tryMovingInit(const FrameTracks& f, NavState* x, ImuBias* b,
                                                 std::string* reason) {
  const Timestamp from = f.t_ns - fromSeconds(o.initialisation.moving_window_s);
  std::vector<FrameTracks> span;
  for (const auto& r : recent_frames) {
    if (r.t_ns >= from && r.t_ns < f.t_ns) span.push_back(r);
  }
  span.push_back(f);
  const double covered_s = toSeconds(f.t_ns - span.front().t_ns);
  if (covered_s < 0.9 * o.initialisation.moving_window_s) {
    *reason = "initialisation: moving start: frames cover " + fmt(covered_s) + " s, need " +
              fmt(0.9 * o.initialisation.moving_window_s) +
              " s (0.9 x initialisation.moving_window_s)";
    return false;
  }
  const VisualInertialAlignmentOptions ao = movingStartAlignmentOptions(o);
  const VisualInertialAlignmentResult a = alignVisualInertial(span, rig, imu, ao);
  if (!a.ok) {
    *reason = a.failure;
    return false;
  }
  // The alignment's W has the first frame at the origin with yaw 0: map it onto the gauge.
  SE3 T_W_Wa;
  if (start_gauge) {
    const double yaw0 = rollPitchYawFromRotation(start_gauge->rotationMatrix()).z();
    T_W_Wa = SE3(Quat(rotationFromRollPitchYaw(0.0, 0.0, yaw0)), start_gauge->translation());
  }
  x->T_W_B = T_W_Wa * a.frames.back().T_W_B;
  x->v_W = T_W_Wa.quaternion() * a.frames.back().v_W;
  *b = a.bias;
  initialHeightFromRange(f.t_ns, x);
  stats.moving_start = true;
  stats.moving_gravity_norm_m_s2 = a.gravity_norm_before_refinement_m_s2;
  stats.moving_min_inliers = a.frames.back().inliers;
  for (size_t k = 1; k < a.frames.size(); ++k) {
    stats.moving_min_inliers = std::min(stats.moving_min_inliers, a.frames[k].inliers);
  }
  stats.moving_residual_rms = a.residual_rms;
  return true;
}

Eigen::VectorXd SlidingWindowEstimator::Impl::startSigmas(bool moving) const {
  Eigen::VectorXd sigma(kStateTangentSize);
  const double rp =
      moving ? o.initialisation.moving_sigma_roll_pitch_rad : o.initialisation.sigma_roll_pitch_rad;
  const double v =
      moving ? o.initialisation.moving_sigma_velocity_m_s : o.initialisation.sigma_velocity_m_s;
  sigma << Vec3::Constant(o.initialisation.sigma_position_m), rp, rp,
      o.initialisation.sigma_yaw_rad, Vec3::Constant(v),
      Vec3::Constant(o.initialisation.sigma_gyro_bias_rad_s),
      Vec3::Constant(o.initialisation.sigma_accel_bias_m_s2);
  // Static start: roll/pitch come from the mean specific force the static-gravity factor already
  // holds; a roll/pitch prior about them counted that data twice (tilt sigma 8.8 mrad at the first
  // frame where the accelerometer-bias sigma leaves 0.1 / 9.81 = 10.2 mrad). No prior on them.
  if (!moving && pending_static_gravity) {
    sigma(3) = sigma(4) = std::numeric_limits<double>::infinity();
  }
  // A height from the ranges is as good as they are (x, y stay the gauge).
  sigma(2) = std::max(sigma(2), start_height_sigma_m);
  return sigma;
}

void SlidingWindowEstimator::Impl::startWindow(Timestamp t_ns, const NavState& x, const ImuBias& b,
                                               const FrameTracks& f, const Eigen::VectorXd& sigma) {
  auto s = std::make_unique<State>();
  s->uid = next_uid++;
  s->t_ns = t_ns;
  poseToBlock(x.T_W_B, s->pose);
  Eigen::Map<Vec3>(s->vel) = x.v_W;
  biasToBlock(b, s->bias);
  s->keyframe = true;
  // Gauge and initial-state prior on the first keyframe.
  MarginalisationPrior p;
  p.x_lin = {stateValues(s->pose, s->vel, s->bias)};
  // The rotation sigmas are about W's axes (yaw about z_W); the tangent is in B: rotate.
  Eigen::MatrixXd info_sqrt = Eigen::MatrixXd::Zero(kStateTangentSize, kStateTangentSize);
  info_sqrt.diagonal() = sigma.cwiseInverse();
  const Mat3 R = x.T_W_B.rotationMatrix();
  info_sqrt.block<3, 3>(3, 3) = info_sqrt.block<3, 3>(3, 3) * R;  // d theta_W = R d theta_B
  p.J = info_sqrt;
  p.r0 = Eigen::VectorXd::Zero(kStateTangentSize);
  prior = p;
  prior_factor.reset();
  prior_uids = {s->uid};
  if (pending_static_gravity) static_gravity.emplace(s->uid, *pending_static_gravity);
  pending_static_gravity.reset();
  addObservations(*s, f);
  states.push_back(std::move(s));
  initialised = true;
  init_time_ns = t_ns;
}

}  // namespace quadvio::backend
