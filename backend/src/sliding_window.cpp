#include "quadvio/backend/sliding_window.hpp"

#include <algorithm>
#include <cmath>

#include "quadvio/backend/visual_inertial_alignment.hpp"
#include "quadvio/core/error.hpp"
#include "sliding_window_impl.hpp"

namespace quadvio::backend {

using namespace sliding_window_detail;

SlidingWindowEstimator::Impl::State* SlidingWindowEstimator::Impl::stateByUid(
    std::uint64_t uid) const {
  for (const auto& s : states) {
    if (s->uid == uid) return s.get();
  }
  return nullptr;
}

ImuPreintegration SlidingWindowEstimator::Impl::preintegrate(Timestamp t0, Timestamp t1,
                                                             const ImuBias& b) const {
  return ImuPreintegration::between(imu, t0, t1, noiseFor(t0, t1), b, pre_options);
}

void SlidingWindowEstimator::Impl::attachRange(State& s, const RangeSample& r) {
  if (r.t_ns - s.t_ns > fromSeconds(o.range_max_propagation_s)) return;
  RangeAttachment ra{r, std::nullopt, nullptr};
  SE3 T_W_B_t = poseFromBlock(s.pose);
  if (r.t_ns > s.t_ns) {
    ra.to_range = preintegrate(s.t_ns, r.t_ns, biasOf(s));
    T_W_B_t =
        ra.to_range->predict(poseFromBlock(s.pose), Eigen::Map<const Vec3>(s.vel), biasOf(s)).T_W_B;
  }
  if (isRangeOutlier(r, T_W_B_t, o.T_B_U, o.range)) {
    ++stats.num_range_rejected;
    return;
  }
  s.ranges.push_back(std::move(ra));
}

std::optional<Vec3> SlidingWindowEstimator::Impl::triangulate(const State& s,
                                                              const Eigen::Vector2d& left,
                                                              const Eigen::Vector2d& right) const {
  const auto X = triangulateStereoPoint(rig, left, right, o.min_depth_m, o.max_depth_m,
                                        o.max_reprojection_error_px);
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
  double keep_s = o.standstill_window_s + 1.0;
  if (o.moving_start) keep_s = std::max(keep_s, o.moving_window_s + 0.5);
  while (!recent_frames.empty() && recent_frames.front().t_ns < f.t_ns - fromSeconds(keep_s)) {
    recent_frames.pop_front();
  }
  // IMU samples older than the oldest state (minus a margin) are no longer needed.
  if (!states.empty()) {
    const Timestamp keep = states.front()->t_ns - fromSeconds(o.init_window_s + 1.0);
    auto it =
        std::find_if(imu.begin(), imu.end(), [&](const ImuSample& x) { return x.t_ns >= keep; });
    if (it != imu.begin() && it != imu.end()) imu.erase(imu.begin(), it - 1);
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
  s.keyframe = common < o.keyframe_min_tracks || parallax > o.keyframe_min_parallax_px ||
               toSeconds(s.t_ns - kf->t_ns) >=
                   (s.zero_velocity ? o.standstill_keyframe_interval_s : o.keyframe_max_interval_s);
}

// One frame: the new state predicted by the IMU from the newest one, the previous newest state
// dropped if it was no keyframe, ranges attached, the rest test, the observations; then one
// problem for the solve, the outlier removal, the covariance and the marginalisation.
void SlidingWindowEstimator::Impl::processFrame(const FrameTracks& f) {
  const double t_update = threadCpuMs();
  ++stats.frames_processed;
  stats.build_ms = stats.solve_ms = stats.covariance_ms = stats.marginalisation_ms = 0.0;
  if (!initialised) {
    NavState x;
    ImuBias b;
    bool moving = false;
    if (waitForVision(f)) {  // lost: the restart waits for a frame with features
      rememberFrame(f);
      return;
    }
    if (init_state) {
      x = *init_state;
      b = *init_bias;
      if (f.t_ns > init_time_ns) {
        const auto pre = preintegrate(init_time_ns, f.t_ns, b);
        x = pre.predict(x.T_W_B, x.v_W, b);
      }
    } else if (tryStaticInit(f, &x, &b)) {
      if (start_gauge) {
        const Vec3 rpy = rollPitchYawFromRotation(x.T_W_B.rotationMatrix());
        const double yaw0 = rollPitchYawFromRotation(start_gauge->rotationMatrix()).z();
        x.T_W_B =
            SE3(Quat(rotationFromRollPitchYaw(rpy.x(), rpy.y(), yaw0)), start_gauge->translation());
      }
      initialHeightFromRange(f.t_ns, &x);
    } else {
      // Not at rest: the moving start, if on; the failure reports both reasons.
      std::string moving_failure;
      if (!o.moving_start || !tryMovingInit(f, &x, &b, &moving_failure)) {
        if (o.moving_start) init_failure += "; " + moving_failure;
        rememberFrame(f);
        stats.update_ms = threadCpuMs() - t_update;
        return;
      }
      moving = true;
      init_failure.clear();
    }
    startWindow(f.t_ns, x, b, f, startSigmas(moving || restarting));
    restarting = false;
    last_visual_ns = f.t_ns;
    rememberFrame(f);
    Built built = build({});
    updateCovariance(&built);
    stats.update_ms = threadCpuMs() - t_update;
    return;
  }
  State* newest = states.back().get();
  if (f.t_ns <= newest->t_ns) return;  // out of order or duplicate: ignored
  if (visionOutageTooLong(f)) {
    restartFromNewest();
    rememberFrame(f);
    return;
  }
  // Predict the new state from the newest one.
  auto s = std::make_unique<State>();
  s->uid = next_uid++;
  s->t_ns = f.t_ns;
  const ImuBias newest_bias = biasOf(*newest);
  {
    const auto pre = preintegrate(newest->t_ns, f.t_ns, newest_bias);
    const NavState x =
        pre.predict(poseFromBlock(newest->pose), Eigen::Map<const Vec3>(newest->vel), newest_bias);
    poseToBlock(x.T_W_B, s->pose);
    Eigen::Map<Vec3>(s->vel) = x.v_W;
    std::copy(newest->bias, newest->bias + kBiasSize, s->bias);
  }
  // A frame that keeps almost none of the newest state's tracks (a camera outage: a black,
  // blank or lost exposure): the newest state, the last one that saw them, stays as a keyframe,
  // so the IMU alone bridges the outage only, not the span back to the last keyframe (up to
  // standstill_keyframe_interval_s at rest, where a vibrating accelerometer double-integrates
  // to centimetres: 29 mm at one black frame of euroc_v1_01_micro without this).
  if (!newest->keyframe) {
    int shared = 0;
    for (const FeatureTrack& t : f.features) shared += newest->left_px.count(t.id) > 0 ? 1 : 0;
    if (shared < o.keyframe_min_tracks / 2) newest->keyframe = true;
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
  State& prev = *states.back();
  // Ranges before the frame.
  while (!pending_ranges.empty() && pending_ranges.front().t_ns < f.t_ns) {
    if (pending_ranges.front().t_ns >= prev.t_ns) attachRange(prev, pending_ranges.front());
    pending_ranges.pop_front();
  }
  // The rest test first: at rest it may raise the IMU densities (vibration) for this span.
  s->zero_velocity = o.zero_velocity && detectStandstill(f, newest_bias);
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
  rememberFrame(f);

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
  if (states.back()->keyframe && !o.full_batch) {
    int kf = 0;
    for (const auto& st : states) kf += st->keyframe ? 1 : 0;
    if (kf > o.window_size) {
      t0 = threadCpuMs();
      marginaliseOldest(&built);
      stats.marginalisation_ms = threadCpuMs() - t0;
    }
  }
  stats.num_states = static_cast<int>(states.size());
  stats.num_keyframes = 0;
  for (const auto& st : states) stats.num_keyframes += st->keyframe ? 1 : 0;
  stats.update_ms = threadCpuMs() - t_update;
  stats.gyro_noise_density = o.imu_noise.gyro_noise_density;
  stats.accel_noise_density = o.imu_noise.accel_noise_density;
}

StateEstimate SlidingWindowEstimator::Impl::stateEstimate(const State& s) const {
  StateEstimate e;
  e.t_ns = s.t_ns;
  e.T_W_B = poseFromBlock(s.pose);
  e.v_W_m_s = Eigen::Map<const Vec3>(s.vel);
  const ImuBias b = biasOf(s);
  e.bias_gyro_rad_s = b.gyro_rad_s;
  e.bias_accel_m_s2 = b.accel_m_s2;
  e.covariance = covariance;
  setHealth(&e);
  for (auto it = imu.rbegin(); it != imu.rend(); ++it) {
    if (it->t_ns <= s.t_ns) {
      e.omega_B_rad_s = it->gyro_rad_s - b.gyro_rad_s;
      break;
    }
  }
  return e;
}

void SlidingWindowEstimator::Impl::processPending() {
  while (!pending_frames.empty() && !imu.empty() &&
         imu.back().t_ns >= pending_frames.front().t_ns) {
    const FrameTracks f = std::move(pending_frames.front());
    pending_frames.pop_front();
    processFrame(f);
  }
}

// --- the public interface ---------------------------------------------------------------------

SlidingWindowEstimator::SlidingWindowEstimator(const SlidingWindowOptions& options,
                                               const calib::StereoRig& rig)
    : impl_(std::make_unique<Impl>()) {
  const auto& o = options;
  if (o.window_size < 2) throw Error("SlidingWindowEstimator: window_size must be >= 2");
  if (!(o.pixel_sigma_px > 0.0) || !(o.zero_velocity_sigma_m_s > 0.0) || !(o.range.sigma_m > 0.0)) {
    throw Error("SlidingWindowEstimator: pixel, zero-velocity and range sigmas must be positive");
  }
  if (!(o.imu_noise.gyro_noise_density > 0.0 && o.imu_noise.accel_noise_density > 0.0 &&
        o.imu_noise.gyro_random_walk > 0.0 && o.imu_noise.accel_random_walk > 0.0)) {
    throw Error("SlidingWindowEstimator: every IMU noise density must be positive");
  }
  impl_->o = options;
  impl_->imu_gate = ImuGate(o.imu_gate);
  impl_->rig = rig;
  const SE3 T_B_C[2] = {rig.T_B_C0, rig.T_B_C1()};
  for (int c = 0; c < 2; ++c) {
    impl_->R_C_B[c] = T_B_C[c].rotationMatrix().transpose();
    impl_->t_B_C[c] = T_B_C[c].translation();
  }
  impl_->pre_options.method = o.integration;
  impl_->pre_options.gravity_W = gravityW(o.gravity_m_s2);
  impl_->visual_loss.reset(makeRobustLoss(o.visual_loss, o.visual_loss_scale));
  impl_->range_loss.reset(makeRobustLoss(o.range.loss, o.range.loss_scale));
}

SlidingWindowEstimator::~SlidingWindowEstimator() = default;

void SlidingWindowEstimator::addImu(const ImuSample& sample) {
  auto& im = *impl_;
  if (!sample.gyro_rad_s.allFinite() || !sample.accel_m_s2.allFinite()) return;
  if (im.addGatedImu(sample)) im.processPending();  // spikes and out-of-order ones dropped
}

void SlidingWindowEstimator::addRange(const RangeSample& sample) {
  // Kept for the standstill detector's airborne gate whether or not range factors are used.
  if (sample.valid && std::isfinite(sample.range_m)) {
    auto& recent = impl_->recent_ranges;
    recent.push_back(sample);
    const Timestamp keep_ns = fromSeconds(impl_->o.standstill_window_s + 1.0);
    while (!recent.empty() && recent.front().t_ns < sample.t_ns - keep_ns) recent.pop_front();
  }
  if (!impl_->o.use_range) return;
  impl_->pending_ranges.push_back(sample);
}

void SlidingWindowEstimator::addTracks(const FrameTracks& tracks) {
  impl_->pending_frames.push_back(impl_->screenRepeatedFrame(tracks));
  impl_->processPending();
}

StateEstimate SlidingWindowEstimator::frameEstimate() const {
  if (!impl_->initialised || impl_->states.empty()) {
    StateEstimate e;
    e.status = StateEstimate::Status::kNotInitialised;
    return e;
  }
  return impl_->stateEstimate(*impl_->states.back());
}

StateEstimate SlidingWindowEstimator::propagatedEstimate(Timestamp t_ns) const {
  if (!impl_->initialised || impl_->states.empty()) {
    throw Error("SlidingWindowEstimator::propagatedEstimate: not initialised");
  }
  const State& s = *impl_->states.back();
  StateEstimate e = impl_->stateEstimate(s);
  if (t_ns == s.t_ns) return e;
  if (t_ns < s.t_ns) {
    throw Error("SlidingWindowEstimator::propagatedEstimate: " + formatSeconds(t_ns) +
                " s is before the newest state");
  }
  const ImuBias b = impl_->biasOf(s);
  const auto pre = impl_->preintegrate(s.t_ns, t_ns, b);
  const NavState x = pre.predict(e.T_W_B, e.v_W_m_s, b);
  e.t_ns = t_ns;
  e.T_W_B = x.T_W_B;
  e.v_W_m_s = x.v_W;
  for (auto it = impl_->imu.rbegin(); it != impl_->imu.rend(); ++it) {
    if (it->t_ns <= t_ns) {
      e.omega_B_rad_s = it->gyro_rad_s - b.gyro_rad_s;
      break;
    }
  }
  return e;
}

StateEstimate SlidingWindowEstimator::estimate() const {
  const auto& im = *impl_;
  if (!im.initialised && im.restarting) return im.restartEstimate();
  if (!im.initialised || im.states.empty()) return frameEstimate();
  // Through the gate's held-back sample too when it looks sound (no output latency).
  const std::vector<ImuSample> with_pending = im.imuWithPending();
  if (!with_pending.empty()) {
    const State& s = *im.states.back();
    StateEstimate e = im.stateEstimate(s);
    const ImuBias b = im.biasOf(s);
    const auto pre = ImuPreintegration::between(with_pending, s.t_ns, with_pending.back().t_ns,
                                                im.o.imu_noise, b, im.pre_options);
    const NavState x = pre.predict(e.T_W_B, e.v_W_m_s, b);
    e.t_ns = with_pending.back().t_ns;
    e.T_W_B = x.T_W_B;
    e.v_W_m_s = x.v_W;
    e.omega_B_rad_s = with_pending.back().gyro_rad_s - b.gyro_rad_s;
    return e;
  }
  const Timestamp t = im.imu.empty() ? 0 : im.imu.back().t_ns;
  if (t <= im.states.back()->t_ns) return frameEstimate();
  return propagatedEstimate(t);
}

void SlidingWindowEstimator::initialiseWith(Timestamp t_ns, const SE3& T_W_B, const Vec3& v_W,
                                            const ImuBias& bias) {
  impl_->init_state = NavState{T_W_B, v_W};
  impl_->init_bias = bias;
  impl_->init_time_ns = t_ns;
}

void SlidingWindowEstimator::setStartGauge(const SE3& T_W_B0) {
  impl_->start_gauge = T_W_B0;
}

bool SlidingWindowEstimator::initialised() const {
  return impl_->initialised;
}
Timestamp SlidingWindowEstimator::initialisationTime() const {
  return impl_->initialised ? impl_->init_time_ns : 0;
}
const std::string& SlidingWindowEstimator::lastInitialisationFailure() const {
  return impl_->init_failure;
}
const SlidingWindowEstimator::Stats& SlidingWindowEstimator::stats() const {
  return impl_->stats;
}
const SlidingWindowOptions& SlidingWindowEstimator::options() const {
  return impl_->o;
}

}  // namespace quadvio::backend
