// The sliding window's IMU gate, camera-outage bookkeeping, restart when lost and health status
// (issue 18; docs/backend.md, "IMU gate" and "Health").
#include <algorithm>
#include <cmath>

#include "sliding_window_impl.hpp"

namespace quadvio::backend {

using namespace sliding_window_detail;

namespace {

int usableFeatures(const FrameTracks& f) {
  int n = 0;
  for (const FeatureTrack& t : f.features) n += t.left_px.allFinite() ? 1 : 0;
  return n;
}

// An IMU gap: more than this many nominal periods without a sample (the rate is not known here:
// 5 periods of 200 Hz).
constexpr Duration kImuGapNs = 25'000'000;

}  // namespace

bool SlidingWindowEstimator::Impl::addGatedImu(const ImuSample& sample) {
  const std::deque<ImuSample>& held = imu_gate.pending();
  const Timestamp last =
      !held.empty() ? held.back().t_ns : (imu.empty() ? sample.t_ns - 1 : imu.newestNs());
  if (sample.t_ns <= last) return false;  // out of order or repeated: dropped
  if (!held.empty() || !imu.empty()) {
    if (sample.t_ns - last > kImuGapNs) last_imu_gap_ns = sample.t_ns;
  }
  const auto d = imu_gate.push(sample);
  stats.imu_spikes = imu_gate.counts().spikes;
  stats.imu_saturated = imu_gate.counts().saturated;
  if (!d || d->verdict == ImuGate::Verdict::kSpike) return false;
  if (!imu.add(d->sample)) return false;
  if (d->verdict == ImuGate::Verdict::kSaturated) saturated_ns.push_back(d->sample.t_ns);
  while (!saturated_ns.empty() && saturated_ns.front() < imu.samples().front().t_ns) {
    saturated_ns.pop_front();
  }
  return true;
}

std::vector<ImuSample> SlidingWindowEstimator::Impl::imuWithPending() const {
  const std::deque<ImuSample>& held = imu_gate.pending();
  if (held.empty() || imu.empty() || held.front().t_ns <= imu.newestNs()) return {};
  // The held-back samples that look sound on the past alone, up to the first that does not.
  std::vector<ImuSample> sound;
  for (const ImuSample& h : held) {
    if (!imu_gate.plausible(h)) break;
    sound.push_back(h);
  }
  if (sound.empty()) return {};
  // From the sample at or before the newest state (what propagation starts from).
  const std::vector<ImuSample>& buffered = imu.samples();
  const Timestamp t0 = states.empty() ? imu.newestNs() : states.back()->t_ns;
  auto it = std::lower_bound(buffered.begin(), buffered.end(), t0,
                             [](const ImuSample& s, Timestamp t) { return s.t_ns < t; });
  if (it != buffered.begin() && (it == buffered.end() || it->t_ns > t0)) --it;
  std::vector<ImuSample> out(it, buffered.end());
  out.insert(out.end(), sound.begin(), sound.end());
  return out;
}

ImuNoiseParams SlidingWindowEstimator::Impl::noiseFor(Timestamp t0, Timestamp t1) const {
  ImuNoiseParams n = imu.noise();
  const auto sat = std::lower_bound(saturated_ns.begin(), saturated_ns.end(), t0);
  if (sat == saturated_ns.end() || *sat > t1) return n;
  Vec3 g_sq = Vec3::Zero(), a_sq = Vec3::Zero();
  int k = 0;
  const std::vector<ImuSample>& buffered = imu.samples();
  auto it = std::lower_bound(buffered.begin(), buffered.end(), t0,
                             [](const ImuSample& s, Timestamp t) { return s.t_ns < t; });
  if (it != buffered.begin()) --it;
  const ImuSample* prev = nullptr;
  Timestamp first = 0, last = 0;
  for (; it != buffered.end() && (prev == nullptr || prev->t_ns < t1); ++it) {
    if (prev != nullptr) {
      g_sq += (it->gyro_rad_s - prev->gyro_rad_s).cwiseAbs2();
      a_sq += (it->accel_m_s2 - prev->accel_m_s2).cwiseAbs2();
      ++k;
    } else {
      first = it->t_ns;
    }
    last = it->t_ns;
    prev = &*it;
  }
  if (k < 1) return n;
  const double period_s = toSeconds(last - first) / k;
  n.gyro_noise_density =
      std::max(n.gyro_noise_density, std::sqrt(g_sq.maxCoeff() / (2.0 * k) * period_s));
  n.accel_noise_density =
      std::max(n.accel_noise_density, std::sqrt(a_sq.maxCoeff() / (2.0 * k) * period_s));
  return n;
}

bool SlidingWindowEstimator::Impl::visionOutageTooLong(const FrameTracks& f) {
  if (usableFeatures(f) >= o.health.min_tracks) {
    last_visual_ns = f.t_ns;
    return false;
  }
  return toSeconds(f.t_ns - last_visual_ns) > o.health.max_imu_only_s;
}

void SlidingWindowEstimator::Impl::restartFromNewest() {
  const State& s = *states.back();
  lost_reason = "lost: IMU only for " + fmt(toSeconds(s.t_ns - last_visual_ns)) +
                " s (health.max_imu_only_s " + fmt(o.health.max_imu_only_s) + ")";
  init_state = NavState{poseFromBlock(s.pose), Eigen::Map<const Vec3>(s.vel)};
  init_bias = biasOf(s);
  init_time_ns = s.t_ns;
  lost_at_ns = s.t_ns;
  states.clear();
  landmarks.clear();
  prior.reset();
  prior_uids.clear();
  prior_factor.reset();
  static_gravity.reset();
  covariance.reset();
  initialised = false;
  restarting = true;
  initialiser.setFailure(lost_reason + "; restarting from the last estimate");
  ++stats.reinitialisations;
}

bool SlidingWindowEstimator::Impl::waitForVision(const FrameTracks& f) const {
  return restarting && usableFeatures(f) < o.health.min_tracks;
}

StateEstimate SlidingWindowEstimator::Impl::restartEstimate() const {
  StateEstimate e;
  e.t_ns = init_time_ns;
  e.T_W_B = init_state->T_W_B;
  e.v_W_m_s = init_state->v_W;
  e.bias_gyro_rad_s = init_bias->gyro_rad_s;
  e.bias_accel_m_s2 = init_bias->accel_m_s2;
  const std::vector<ImuSample>& buffered = imu.samples();
  if (!buffered.empty() && buffered.back().t_ns > init_time_ns &&
      buffered.front().t_ns <= init_time_ns) {
    const auto pre = preintegrate(init_time_ns, buffered.back().t_ns, *init_bias);
    const NavState x = pre.predict(e.T_W_B, e.v_W_m_s, *init_bias);
    e.t_ns = buffered.back().t_ns;
    e.T_W_B = x.T_W_B;
    e.v_W_m_s = x.v_W;
    e.omega_B_rad_s = buffered.back().gyro_rad_s - init_bias->gyro_rad_s;
  }
  setHealth(&e);
  return e;
}

void SlidingWindowEstimator::Impl::setHealth(StateEstimate* e) const {
  e->status = StateEstimate::Status::kTracking;
  e->status_reason.clear();
  const auto recent = [&](const std::optional<Timestamp>& t) {
    return t && e->t_ns - *t <= fromSeconds(o.health.recent_fault_s) && e->t_ns >= *t;
  };
  std::vector<std::string> why;
  if (!states.empty() && states.back()->t_ns > last_visual_ns) {
    why.push_back("camera outage: IMU only for " +
                  fmt(toSeconds(states.back()->t_ns - last_visual_ns)) + " s");
  }
  if (recent(imu_gate.lastSpikeNs())) {
    why.push_back("IMU spike dropped at " + formatSeconds(*imu_gate.lastSpikeNs()) + " s (" +
                  std::to_string(imu_gate.counts().spikes) + " so far)");
  }
  if (recent(imu_gate.lastSaturatedNs())) {
    why.push_back("IMU saturated at " + formatSeconds(*imu_gate.lastSaturatedNs()) + " s");
  }
  if (recent(last_imu_gap_ns)) {
    why.push_back("IMU gap before " + formatSeconds(*last_imu_gap_ns) + " s");
  }
  if (restarting) {
    e->status = StateEstimate::Status::kReinitialising;
    e->status_reason = lost_reason + "; restarting from the last estimate";
    return;
  }
  if (recent(lost_at_ns)) why.push_back("restarted after: " + lost_reason);
  if (why.empty()) return;
  e->status = StateEstimate::Status::kDegraded;
  for (size_t i = 0; i < why.size(); ++i) e->status_reason += (i ? "; " : "") + why[i];
}

}  // namespace quadvio::backend
