// The update of the sliding window at one frame (docs/backend.md, "Sliding window"): the start,
// the new state predicted by the IMU, the newest state kept or dropped, ranges, the rest test and
// the observations; then one problem for the solve, the outlier removal, the covariance and the
// marginalisation.
#include <algorithm>
#include <cmath>

#include "quadvio/core/error.hpp"
#include "sliding_window_impl.hpp"

namespace quadvio::backend {

using namespace sliding_window_detail;

void SlidingWindowEstimator::Impl::processFrame(const FrameTracks& f) {
  const double t_update = threadCpuMs();
  ++stats.frames_processed;
  stats.build_ms = stats.solve_ms = stats.covariance_ms = stats.marginalisation_ms = 0.0;
  if (!initialised) {
    if (waitForVision(f)) {  // lost: the restart waits for a frame with features
      rememberFrame(f);
      return;
    }
    const bool started = start(f);
    rememberFrame(f);
    if (started) {
      Built built = build({});
      updateCovariance(&built);
    }
    stats.update_ms = threadCpuMs() - t_update;
    return;
  }
  if (f.t_ns <= states.back()->t_ns) return;  // out of order or duplicate: ignored
  if (visionOutageTooLong(f)) {
    restartFromNewest();
    rememberFrame(f);
    return;
  }
  std::unique_ptr<State> s = predictNewState(f);
  settleNewest(f);
  appendState(std::move(s), f);
  rememberFrame(f);
  optimise();
  stats.num_states = static_cast<int>(states.size());
  stats.num_keyframes = 0;
  for (const auto& st : states) stats.num_keyframes += st->keyframe ? 1 : 0;
  stats.update_ms = threadCpuMs() - t_update;
  stats.gyro_noise_density = imu.noise().gyro_noise_density;
  stats.accel_noise_density = imu.noise().accel_noise_density;
}

bool SlidingWindowEstimator::Impl::start(const FrameTracks& f) {
  window::StartState s;
  if (init_state) {  // initialiseWith(): the known state, predicted to the frame
    s.x = *init_state;
    s.bias = *init_bias;
    if (f.t_ns > init_time_ns)
      s.x = preintegrate(init_time_ns, f.t_ns, s.bias).predict(s.x.T_W_B, s.x.v_W, s.bias);
    initialiser.clearFailure();
  } else if (auto found = initialiser.tryStart(f, recent_frames, imu, pending_ranges)) {
    s = *found;
  } else {
    return false;
  }
  if (s.moving) {
    stats.moving_start = true;
    stats.moving_gravity_norm_m_s2 = s.moving_gravity_norm_m_s2;
    stats.moving_min_inliers = s.moving_min_inliers;
    stats.moving_residual_rms = s.moving_residual_rms;
  }
  // A restart after being lost starts from the last estimate with the moving start's sigmas.
  if (restarting) s.moving = true;
  restarting = false;
  last_visual_ns = f.t_ns;
  startWindow(f.t_ns, s, f);
  return true;
}

void SlidingWindowEstimator::Impl::startWindow(Timestamp t_ns, const window::StartState& start,
                                               const FrameTracks& f) {
  const Eigen::VectorXd sigma = initialiser.startSigmas(start);
  auto s = std::make_unique<State>();
  s->uid = next_uid++;
  s->t_ns = t_ns;
  poseToBlock(start.x.T_W_B, s->pose);
  Eigen::Map<Vec3>(s->vel) = start.x.v_W;
  biasToBlock(start.bias, s->bias);
  s->keyframe = true;
  // Gauge and initial-state prior on the first keyframe.
  MarginalisationPrior p;
  p.x_lin = {stateValues(s->pose, s->vel, s->bias)};
  // The rotation sigmas are about W's axes (yaw about z_W); the tangent is in B: rotate.
  Eigen::MatrixXd info_sqrt = Eigen::MatrixXd::Zero(kStateTangentSize, kStateTangentSize);
  info_sqrt.diagonal() = sigma.cwiseInverse();
  const Mat3 R = start.x.T_W_B.rotationMatrix();
  info_sqrt.block<3, 3>(3, 3) = info_sqrt.block<3, 3>(3, 3) * R;  // d theta_W = R d theta_B
  p.J = info_sqrt;
  p.r0 = Eigen::VectorXd::Zero(kStateTangentSize);
  prior = p;
  prior_factor.reset();
  prior_uids = {s->uid};
  if (start.gravity) static_gravity.emplace(s->uid, *start.gravity);
  addObservations(*s, f);
  states.push_back(std::move(s));
  initialised = true;
  init_time_ns = t_ns;
}

std::unique_ptr<SlidingWindowEstimator::Impl::State> SlidingWindowEstimator::Impl::predictNewState(
    const FrameTracks& f) const {
  const State* newest = states.back().get();
  auto s = std::make_unique<State>();
  s->t_ns = f.t_ns;
  const ImuBias b = biasOf(*newest);
  const NavState x =
      preintegrate(newest->t_ns, f.t_ns, b)
          .predict(poseFromBlock(newest->pose), Eigen::Map<const Vec3>(newest->vel), b);
  poseToBlock(x.T_W_B, s->pose);
  Eigen::Map<Vec3>(s->vel) = x.v_W;
  std::copy(newest->bias, newest->bias + kBiasSize, s->bias);
  return s;
}

void SlidingWindowEstimator::Impl::settleNewest(const FrameTracks& f) {
  State* newest = states.back().get();
  // A frame that keeps almost none of the newest state's tracks (a camera outage: a black,
  // blank or lost exposure): the newest state, the last one that saw them, stays as a keyframe,
  // so the IMU alone bridges the outage only, not the span back to the last keyframe (up to
  // standstill.keyframe_interval_s at rest, where a vibrating accelerometer double-integrates
  // to centimetres: 29 mm at one black frame of euroc_v1_01_micro without this).
  if (!newest->keyframe) {
    int shared = 0;
    for (const FeatureTrack& t : f.features) shared += newest->left_px.count(t.id) > 0 ? 1 : 0;
    if (shared < o.window.keyframe_min_tracks / 2) newest->keyframe = true;
  }
  // The newest state of the last update was no keyframe: remove it, its IMU span and its
  // ranges go to its predecessor.
  if (!newest->keyframe && states.size() >= 2) {
    std::unique_ptr<State> drop = std::move(states.back());
    states.pop_back();
    removeStateObservations(drop->uid);
    State& prev = *states.back();
    for (const auto& ra : drop->ranges) attachRange(prev, ra.sample);
  }
}

void SlidingWindowEstimator::Impl::appendState(std::unique_ptr<State> s, const FrameTracks& f) {
  s->uid = next_uid++;
  State& prev = *states.back();
  // The rest test's gyro bias: that of the state s was predicted from (s holds a copy).
  const ImuBias newest_bias = biasOf(*s);
  // Ranges before the frame.
  while (!pending_ranges.empty() && pending_ranges.front().t_ns < f.t_ns) {
    if (pending_ranges.front().t_ns >= prev.t_ns) attachRange(prev, pending_ranges.front());
    pending_ranges.pop_front();
  }
  // The rest test first: at rest it raises the IMU densities (vibration) for this span, over the
  // rest span and, at twice the ratio so that white noise alone does not trigger it, over the
  // span since the previous frame on its own (vibration can start within the window).
  if (o.standstill.zero_velocity) {
    if (const auto t0 = standstill.restSpanStart(f, recent_frames, imu.samples(), newest_bias)) {
      const double ratio = o.initialisation.noise_inflation_ratio;
      imu.raiseNoiseToVibration(*t0, f.t_ns, ratio);
      imu.raiseNoiseToVibration(recent_frames.back().t_ns, f.t_ns, 2.0 * ratio);
      s->zero_velocity = true;
    }
  }
  prev.to_next = preintegrate(prev.t_ns, f.t_ns, biasOf(prev));
  if (s->zero_velocity) {
    for (auto it = states.rbegin(); it != states.rend(); ++it) {
      if ((*it)->keyframe) {
        s->still_since_uid = (*it)->uid;
        break;
      }
    }
  }
  stats.standstill = s->zero_velocity;
  addObservations(*s, f);
  states.push_back(std::move(s));
}

void SlidingWindowEstimator::Impl::optimise() {
  double t0 = threadCpuMs();
  Built built = build({});
  stats.build_ms = threadCpuMs() - t0;
  t0 = threadCpuMs();
  solve(&built);
  removeOutliers(&built);
  stats.solve_ms = threadCpuMs() - t0;
  decideKeyframe();
  t0 = threadCpuMs();
  updateCovariance(&built);
  stats.covariance_ms = threadCpuMs() - t0;
  if (!states.back()->keyframe || o.window.full_batch) return;
  int kf = 0;
  for (const auto& st : states) kf += st->keyframe ? 1 : 0;
  if (kf > o.window.size) {
    t0 = threadCpuMs();
    marginaliseKeyframe(&built, keyframeToMarginalise());
    stats.marginalisation_ms = threadCpuMs() - t0;
  }
}

void SlidingWindowEstimator::Impl::attachRange(State& s, const RangeSample& r) {
  if (r.t_ns - s.t_ns > fromSeconds(o.ultrasonic.max_propagation_s)) return;
  RangeAttachment ra{r, std::nullopt, nullptr};
  SE3 T_W_B_t = poseFromBlock(s.pose);
  if (r.t_ns > s.t_ns) {
    ra.to_range = preintegrate(s.t_ns, r.t_ns, biasOf(s));
    T_W_B_t =
        ra.to_range->predict(poseFromBlock(s.pose), Eigen::Map<const Vec3>(s.vel), biasOf(s)).T_W_B;
  }
  if (isRangeOutlier(r, T_W_B_t, o.ultrasonic.T_B_U, o.ultrasonic)) {
    ++stats.num_range_rejected;
    return;
  }
  s.ranges.push_back(std::move(ra));
}

std::optional<Vec3> SlidingWindowEstimator::Impl::triangulate(const State& s,
                                                              const Eigen::Vector2d& left,
                                                              const Eigen::Vector2d& right) const {
  const auto X = triangulateStereoPoint(rig, left, right, o.vision.min_depth_m,
                                        o.vision.max_depth_m, o.vision.max_reprojection_error_px);
  if (!X) return std::nullopt;
  return poseFromBlock(s.pose) * (rig.T_B_C0 * *X);
}

void SlidingWindowEstimator::Impl::addObservations(State& s, const FrameTracks& f) {
  for (const auto& ft : f.features) {
    if (!ft.left_px.allFinite()) continue;
    s.left_px[ft.id] = ft.left_px;
    Observation ob;
    ob.left = ft.left_px;
    if (ft.right_px && ft.right_px->allFinite()) ob.right = *ft.right_px;
    auto it = landmarks.find(ft.id);
    if (it == landmarks.end()) {
      if (!ob.right) continue;
      const auto p_W = triangulate(s, ft.left_px, *ob.right);
      if (!p_W) continue;
      Landmark l;
      Eigen::Map<Vec3>(l.p_W) = *p_W;
      it = landmarks.emplace(ft.id, l).first;
    }
    it->second.obs[s.uid] = ob;
  }
}

void SlidingWindowEstimator::Impl::removeStateObservations(std::uint64_t uid) {
  for (auto it = landmarks.begin(); it != landmarks.end();) {
    it->second.obs.erase(uid);
    if (it->second.obs.empty()) {
      it = landmarks.erase(it);
    } else {
      ++it;
    }
  }
}

void SlidingWindowEstimator::Impl::rememberFrame(const FrameTracks& f) {
  recent_frames.push_back(f);
  // The rest tests look back standstill_window_s, the moving start moving_window_s.
  double keep_s = o.standstill.window_s + 1.0;
  if (o.initialisation.moving_start)
    keep_s = std::max(keep_s, o.initialisation.moving_window_s + 0.5);
  while (!recent_frames.empty() && recent_frames.front().t_ns < f.t_ns - fromSeconds(keep_s)) {
    recent_frames.pop_front();
  }
  // IMU samples older than the oldest state with an IMU factor to its successor (minus a margin)
  // are no longer needed (an anchor's is in the prior).
  if (!states.empty()) {
    Timestamp t_ns = states.back()->t_ns;
    for (const auto& st : states) {
      if (st->to_next) {
        t_ns = st->t_ns;
        break;
      }
    }
    imu.dropBefore(t_ns - fromSeconds(o.initialisation.window_s + 1.0));
  }
}

void SlidingWindowEstimator::Impl::decideKeyframe() {
  State& s = *states.back();
  const State* kf = nullptr;
  for (auto it = states.rbegin() + 1; it != states.rend(); ++it) {
    if ((*it)->keyframe) {
      kf = it->get();
      break;
    }
  }
  if (kf == nullptr) {
    s.keyframe = true;
    return;
  }
  int common = 0;
  double parallax = 0.0;
  for (const auto& [id, px] : s.left_px) {
    auto it = kf->left_px.find(id);
    if (it == kf->left_px.end()) continue;
    ++common;
    parallax += (px - it->second).norm();
  }
  if (common > 0) parallax /= common;
  s.keyframe = common < o.window.keyframe_min_tracks ||
               parallax > o.window.keyframe_min_parallax_px ||
               toSeconds(s.t_ns - kf->t_ns) >= (s.zero_velocity ? o.standstill.keyframe_interval_s
                                                                : o.window.keyframe_max_interval_s);
}

void SlidingWindowEstimator::Impl::processPending() {
  while (!pending_frames.empty() && !imu.empty() && imu.newestNs() >= pending_frames.front().t_ns) {
    const FrameTracks f = std::move(pending_frames.front());
    pending_frames.pop_front();
    processFrame(f);
  }
}

}  // namespace quadvio::backend
