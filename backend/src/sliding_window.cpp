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
  return ImuPreintegration::between(imu.samples(), t0, t1, noiseFor(t0, t1), b, pre_options);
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
  e.omega_B_rad_s = imu.rateAt(s.t_ns, b);
  return e;
}

// --- the public interface ---------------------------------------------------------------------

namespace {

// Inconsistent options are errors before anything is built from them.
const SlidingWindowOptions& checked(const SlidingWindowOptions& o) {
  if (o.window.size < 2) throw Error("SlidingWindowEstimator: window.size must be >= 2");
  if (!(o.vision.pixel_sigma_px > 0.0) || !(o.standstill.sigma_m_s > 0.0) ||
      !(o.ultrasonic.sigma_m > 0.0)) {
    throw Error("SlidingWindowEstimator: pixel, zero-velocity and range sigmas must be positive");
  }
  const ImuNoiseParams& n = o.imu.noise;
  if (!(n.gyro_noise_density > 0.0 && n.accel_noise_density > 0.0 && n.gyro_random_walk > 0.0 &&
        n.accel_random_walk > 0.0)) {
    throw Error("SlidingWindowEstimator: every IMU noise density must be positive");
  }
  return o;
}

PreintegrationOptions preintegrationOptions(const SlidingWindowOptions& o) {
  PreintegrationOptions p;
  p.method = o.imu.integration;
  p.gravity_W = gravityW(o.imu.gravity_m_s2);
  return p;
}

}  // namespace

SlidingWindowEstimator::Impl::Impl(const SlidingWindowOptions& options,
                                   const calib::StereoRig& rig_)
    : o(checked(options)),
      rig(rig_),
      pre_options(preintegrationOptions(options)),
      imu(options.imu.noise, pre_options),
      standstill(options.standstill, options.imu.gravity_m_s2),
      initialiser(options, rig_) {
  imu_gate = ImuGate(o.imu_gate);
  const SE3 T_B_C[2] = {rig.T_B_C0, rig.T_B_C1()};
  for (int c = 0; c < 2; ++c) {
    R_C_B[c] = T_B_C[c].rotationMatrix().transpose();
    t_B_C[c] = T_B_C[c].translation();
  }
  visual_loss.reset(makeRobustLoss(o.vision.loss, o.vision.loss_scale_sigma));
  range_loss.reset(makeRobustLoss(o.ultrasonic.loss, o.ultrasonic.loss_scale));
}

SlidingWindowEstimator::SlidingWindowEstimator(const SlidingWindowOptions& options,
                                               const calib::StereoRig& rig)
    : impl_(std::make_unique<Impl>(options, rig)) {}

SlidingWindowEstimator::~SlidingWindowEstimator() = default;

void SlidingWindowEstimator::addImu(const ImuSample& sample) {
  auto& im = *impl_;
  if (!sample.gyro_rad_s.allFinite() || !sample.accel_m_s2.allFinite()) return;
  if (im.addGatedImu(sample)) im.processPending();  // spikes and out-of-order ones dropped
}

void SlidingWindowEstimator::addRange(const RangeSample& sample) {
  // Kept for the standstill detector's airborne gate whether or not range factors are used.
  impl_->standstill.addRange(sample);
  if (!impl_->o.ultrasonic.enabled) return;
  impl_->pending_ranges.push_back(sample);
}

int SlidingWindowEstimator::imuHoldBackSamples() const {
  return impl_->o.imu_gate.enabled ? impl_->o.imu_gate.max_spike_samples : 0;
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
  e.omega_B_rad_s = impl_->imu.rateAt(t_ns, b);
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
                                                im.imu.noise(), b, im.pre_options);
    const NavState x = pre.predict(e.T_W_B, e.v_W_m_s, b);
    e.t_ns = with_pending.back().t_ns;
    e.T_W_B = x.T_W_B;
    e.v_W_m_s = x.v_W;
    e.omega_B_rad_s = with_pending.back().gyro_rad_s - b.gyro_rad_s;
    return e;
  }
  const Timestamp t = im.imu.newestNs();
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
  impl_->initialiser.setGauge(T_W_B0);
}

bool SlidingWindowEstimator::initialised() const {
  return impl_->initialised;
}
Timestamp SlidingWindowEstimator::initialisationTime() const {
  return impl_->initialised ? impl_->init_time_ns : 0;
}
const std::string& SlidingWindowEstimator::lastInitialisationFailure() const {
  return impl_->initialiser.failure();
}
const SlidingWindowEstimator::Stats& SlidingWindowEstimator::stats() const {
  return impl_->stats;
}
const SlidingWindowOptions& SlidingWindowEstimator::options() const {
  return impl_->o;
}

}  // namespace quadvio::backend
