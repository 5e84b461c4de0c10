#include "quadvio/backend/filters/book_filter_inputs.hpp"

#include <cmath>
#include <sstream>

#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

Vec3 vec3(const ConfigNode& node, const std::string& key) {
  const std::vector<double> v = node.getDoubleList(key, 3);
  return Vec3(v[0], v[1], v[2]);
}

}  // namespace

UltrasonicOptions UltrasonicOptions::fromConfig(const ConfigNode& us, const UltrasonicOptions& d) {
  us.requireOnlyKeys({"enabled", "t_B_U_m", "floor_z_W_m", "min_range_m", "max_range_m",
                      "max_tilt_deg", "max_innovation_m", "relock_after_samples",
                      "relock_consistency_m", "max_age_s"});
  UltrasonicOptions u;
  u.enabled = us.getBoolOr("enabled", d.enabled);
  u.t_B_U_m = us.has("t_B_U_m") ? vec3(us, "t_B_U_m") : d.t_B_U_m;
  if (u.t_B_U_m.norm() > 2.0) {
    throw ConfigError(us.where("t_B_U_m") + ": lever arm longer than 2 m");
  }
  u.floor_z_W_m = us.getDoubleOr("floor_z_W_m", d.floor_z_W_m, -1e4, 1e4);
  u.min_range_m = us.getDoubleOr("min_range_m", d.min_range_m, 0.0, 100.0);
  u.max_range_m = us.getDoubleOr("max_range_m", d.max_range_m, 0.01, 100.0);
  if (u.max_range_m <= u.min_range_m) {
    throw ConfigError(us.where("max_range_m") + ": must exceed min_range_m");
  }
  u.max_tilt_deg = us.getDoubleOr("max_tilt_deg", d.max_tilt_deg, 0.0, 80.0);
  u.max_innovation_m = us.getDoubleOr("max_innovation_m", d.max_innovation_m, 0.0, 100.0);
  u.relock_after_samples =
      static_cast<int>(us.getIntOr("relock_after_samples", d.relock_after_samples, 0, 10000));
  u.relock_consistency_m =
      us.getDoubleOr("relock_consistency_m", d.relock_consistency_m, 0.0, 10.0);
  u.max_age_s = us.getDoubleOr("max_age_s", d.max_age_s, 1e-3, 10.0);
  return u;
}

UltrasonicOptions UltrasonicOptions::fromConfig(const ConfigNode& us) {
  return fromConfig(us, UltrasonicOptions{});
}

BookFilterInputOptions BookFilterInputOptions::fromConfig(const ConfigNode& node) {
  node.requireOnlyKeys({"gravity_m_s2", "attitude_max_age_s", "vo_use_degraded",
                        "vo_degraded_after_s", "vo_lost_after_s", "imu_gate", "ultrasonic"});
  const BookFilterInputOptions d;
  BookFilterInputOptions o;
  o.gravity_m_s2 = node.getDoubleOr("gravity_m_s2", d.gravity_m_s2, 9.0, 10.5);
  o.attitude_max_age_s = node.getDoubleOr("attitude_max_age_s", d.attitude_max_age_s, 1e-3, 1.0);
  o.vo_use_degraded = node.getBoolOr("vo_use_degraded", d.vo_use_degraded);
  o.vo_degraded_after_s =
      node.getDoubleOr("vo_degraded_after_s", d.vo_degraded_after_s, 0.01, 60.0);
  o.vo_lost_after_s = node.getDoubleOr("vo_lost_after_s", d.vo_lost_after_s, 0.01, 600.0);
  if (o.vo_lost_after_s <= o.vo_degraded_after_s) {
    throw ConfigError(node.where("vo_lost_after_s") + ": must exceed vo_degraded_after_s");
  }
  o.imu_gate = ImuGateOptions::fromConfig(node.childOrEmpty("imu_gate"), d.imu_gate);
  o.ultrasonic = UltrasonicOptions::fromConfig(node.childOrEmpty("ultrasonic"), d.ultrasonic);
  return o;
}

std::string BookFilterInputOptions::describe() const {
  std::ostringstream os;
  const UltrasonicOptions& u = ultrasonic;
  os << "inputs: gravity_m_s2 " << gravity_m_s2 << ", attitude_max_age_s " << attitude_max_age_s
     << "\n"
     << "vo: use_degraded " << (vo_use_degraded ? "yes" : "no") << ", degraded_after_s "
     << vo_degraded_after_s << ", lost_after_s " << vo_lost_after_s << "\n"
     << "ultrasonic: " << (u.enabled ? "on" : "off") << ", t_B_U_m [" << u.t_B_U_m.x() << ", "
     << u.t_B_U_m.y() << ", " << u.t_B_U_m.z() << "], floor_z_W_m " << u.floor_z_W_m
     << ", range_m [" << u.min_range_m << ", " << u.max_range_m << "], max_tilt_deg "
     << u.max_tilt_deg << ", max_innovation_m " << u.max_innovation_m << " (relock after "
     << u.relock_after_samples << " samples within " << u.relock_consistency_m << " m), max_age_s "
     << u.max_age_s << "\n";
  return os.str();
}

BookFilterBase::BookFilterBase(const BookFilterInputOptions& inputs)
    : inputs_(inputs), gate_(inputs.imu_gate) {}

Vec3 BookFilterBase::worldAcceleration(const Quat& q_W_B, const Vec3& f_B_m_s2,
                                       double gravity_m_s2) {
  // The accelerometer reads f = R^T (a - g); g_W = (0, 0, -g).
  return q_W_B * f_B_m_s2 - Vec3(0.0, 0.0, gravity_m_s2);
}

std::optional<double> BookFilterBase::heightFromRange(const Quat& q_W_B, double range_m,
                                                      const UltrasonicOptions& us) {
  const Mat3 R = q_W_B.toRotationMatrix();
  const double cos_tilt = R(2, 2);
  if (cos_tilt < std::cos(us.max_tilt_deg * kDegToRad)) return std::nullopt;
  return us.floor_z_W_m + range_m * cos_tilt - (R * us.t_B_U_m).z();
}

bool BookFilterBase::checkTime(Timestamp t_ns, const char* /*what*/) {
  // A late sample (IMU jitter, a swapped pair: issue 18) is dropped and counted: the filters
  // run forward in time only.
  if (last_t_ns_ && t_ns < *last_t_ns_) {
    ++diag_.out_of_order_dropped;
    return false;
  }
  last_t_ns_ = t_ns;
  return true;
}

std::optional<Quat> attitudeCarriedTo(const std::optional<AttitudeSample>& a, Timestamp t_ns,
                                      double max_age_s) {
  if (!a) return std::nullopt;
  const double age_s = toSeconds(t_ns - a->t_ns);
  if (age_s > max_age_s) return std::nullopt;
  return (a->q_W_B * expSO3(a->omega_B_rad_s * age_s)).normalized();
}

bool usableAttitude(const AttitudeSample& a) {
  return a.q_W_B.coeffs().allFinite() && a.omega_B_rad_s.allFinite() && a.q_W_B.norm() >= 0.5;
}

std::optional<Quat> BookFilterBase::attitudeAt(Timestamp t_ns) const {
  return attitudeCarriedTo(attitude_, t_ns, inputs_.attitude_max_age_s);
}

void BookFilterBase::addAttitude(const AttitudeSample& sample) {
  if (!checkTime(sample.t_ns, "attitude sample")) return;
  if (!usableAttitude(sample)) {
    ++diag_.non_finite_dropped;
    return;
  }
  attitude_ = sample;
  attitude_->q_W_B.normalize();
}

void BookFilterBase::addImu(const ImuSample& sample) {
  if (!checkTime(sample.t_ns, "IMU sample")) return;
  if (!sample.accel_m_s2.allFinite() || !sample.gyro_rad_s.allFinite()) {
    ++diag_.non_finite_dropped;
    return;
  }
  // The IMU gate (issue 18), causal: the hooks run in time order with the other sensors, so
  // nothing is held back; spikes and impossible readings are dropped.
  if (gate_.check(sample) == ImuGate::Verdict::kSpike) {
    ++diag_.imu_spikes_dropped;
    return;
  }
  const std::optional<Quat> q = attitudeAt(sample.t_ns);
  if (!q) {
    ++diag_.imu_skipped_no_attitude;
    return;
  }
  ++diag_.imu_used;
  onAccel(sample.t_ns, worldAcceleration(*q, sample.accel_m_s2, inputs_.gravity_m_s2));
}

void BookFilterBase::addRange(const RangeSample& sample) {
  if (!checkTime(sample.t_ns, "range sample")) return;
  const UltrasonicOptions& us = inputs_.ultrasonic;
  if (!us.enabled) return;
  if (!sample.valid) {
    ++diag_.range_rejected;
    return;
  }
  if (!std::isfinite(sample.range_m)) {
    ++diag_.non_finite_dropped;
    return;
  }
  const std::optional<Quat> q = attitudeAt(sample.t_ns);
  if (sample.range_m < us.min_range_m || sample.range_m > us.max_range_m || !q) {
    ++diag_.range_rejected;
    return;
  }
  const std::optional<double> z = heightFromRange(*q, sample.range_m, us);
  if (!z) {
    ++diag_.range_rejected;
    return;
  }
  const RangeHeightGate::Verdict verdict = range_gate_.check(
      *z, initialised() ? std::optional<double>(altitudeForGate(sample.t_ns)) : std::nullopt, us);
  if (verdict == RangeHeightGate::Verdict::kRejected) {
    ++diag_.range_rejected;
    return;
  }
  if (verdict == RangeHeightGate::Verdict::kRelocked) ++diag_.range_relocked;
  ++diag_.range_used;
  onHeight(sample.t_ns, *z);
}

void BookFilterBase::onHeight(Timestamp t_ns, double z_W_m) {
  held_height_t_ns_ = t_ns;
  held_height_m_ = z_W_m;
}

double BookFilterBase::heldHeightBlend(Timestamp t_ns, double z_vo_m, double w) const {
  if (w > 0.0 && held_height_t_ns_ &&
      toSeconds(t_ns - *held_height_t_ns_) <= inputs_.ultrasonic.max_age_s) {
    return (1.0 - w) * z_vo_m + w * held_height_m_;
  }
  return z_vo_m;
}

void BookFilterBase::markStarted() {
  if (initialised_) ++diag_.reinitialisations;
  initialised_ = true;
}

void BookFilterBase::addTracks(const FrameTracks& /*tracks*/) {
  // The book's filters consume the VO pose (addVo), not raw tracks.
}

void BookFilterBase::addVo(const VoMeasurement& vo) {
  if (!checkTime(vo.t_ns, "VO measurement")) return;
  const bool usable = vo.status == VoMeasurement::Status::kOk ||
                      (vo.status == VoMeasurement::Status::kDegraded && inputs_.vo_use_degraded);
  if (!usable) {
    ++diag_.vo_skipped_status;
    return;
  }
  const Vec3& p = vo.T_W_B.translation();
  if (!p.allFinite()) {
    ++diag_.non_finite_dropped;
    return;
  }
  const bool after_loss =
      last_vo_ns_ && toSeconds(vo.t_ns - *last_vo_ns_) > inputs_.vo_lost_after_s;
  last_vo_ns_ = vo.t_ns;
  last_vo_degraded_ = vo.status == VoMeasurement::Status::kDegraded;
  ++diag_.vo_used;
  onVo(vo.t_ns, p, after_loss);
}

StateEstimate attitudeSensorEstimate(Timestamp t_ns, const std::optional<AttitudeSample>& a,
                                     double max_age_s) {
  StateEstimate e;
  e.t_ns = t_ns;
  Quat q = Quat::Identity();
  if (a) {
    q = attitudeCarriedTo(a, t_ns, max_age_s).value_or(a->q_W_B);
    e.omega_B_rad_s = a->omega_B_rad_s;
  }
  e.T_W_B = SE3(q, Vec3::Zero());
  e.status = StateEstimate::Status::kNotInitialised;
  return e;
}

StateEstimate BookFilterBase::estimate() const {
  StateEstimate e =
      attitudeSensorEstimate(last_t_ns_.value_or(0), attitude_, inputs_.attitude_max_age_s);
  if (!initialised()) return e;
  const FilterOutput out = outputAt(e.t_ns);
  e.T_W_B = SE3(e.T_W_B.quaternion(), out.p_W_m);
  e.v_W_m_s = out.v_W_m_s;
  e.covariance = out.covariance;
  const double since_vo_s = toSeconds(e.t_ns - last_vo_ns_.value_or(e.t_ns));
  if (since_vo_s > inputs_.vo_lost_after_s) {
    e.status = StateEstimate::Status::kLost;
  } else if (since_vo_s > inputs_.vo_degraded_after_s || last_vo_degraded_) {
    e.status = StateEstimate::Status::kDegraded;
  } else {
    e.status = StateEstimate::Status::kTracking;
  }
  return e;
}

}  // namespace quadvio::backend
