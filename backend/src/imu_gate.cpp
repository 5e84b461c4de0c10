#include "quadvio/backend/imu_gate.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "quadvio/core/error.hpp"

namespace quadvio::backend {

namespace {

// 1 / Phi^-1(3/4): MAD times this estimates a Gaussian's standard deviation.
constexpr double kMadToSigma = 1.4826;

double medianOf(std::vector<double>* v) {
  const size_t n = v->size();
  std::nth_element(v->begin(), v->begin() + n / 2, v->end());
  const double hi = (*v)[n / 2];
  if (n % 2 == 1) return hi;
  const double lo = *std::max_element(v->begin(), v->begin() + n / 2);
  return 0.5 * (lo + hi);
}

/// Whether an axis with a range (> 0) has a |value| that `beyond(|value|, range)` accepts
/// (axes as ImuGate::axes: gyro x y z, accel x y z).
template <typename Beyond>
bool anyRangedAxis(const double x[6], const ImuGateOptions& o, Beyond beyond) {
  for (int ax = 0; ax < 6; ++ax) {
    const double range = ax < 3 ? o.gyro_range_rad_s : o.accel_range_m_s2;
    if (range > 0.0 && beyond(std::abs(x[ax]), range)) return true;
  }
  return false;
}

}  // namespace

ImuGateOptions ImuGateOptions::fromConfig(const ConfigNode& n, const ImuGateOptions& d) {
  n.requireOnlyKeys({"enabled", "past_samples", "max_spike_samples", "threshold_mad",
                     "min_gyro_jump_rad_s", "min_accel_jump_m_s2", "gyro_range_rad_s",
                     "accel_range_m_s2", "saturation_margin"});
  ImuGateOptions o;
  o.enabled = n.getBoolOr("enabled", d.enabled);
  o.past_samples = static_cast<int>(n.getIntOr("past_samples", d.past_samples, 3, 1000));
  o.max_spike_samples =
      static_cast<int>(n.getIntOr("max_spike_samples", d.max_spike_samples, 1, 100));
  o.threshold_mad = n.getDoubleOr("threshold_mad", d.threshold_mad, 1e-3, 1e6);
  o.min_gyro_jump_rad_s = n.getDoubleOr("min_gyro_jump_rad_s", d.min_gyro_jump_rad_s, 0.0, 1e6);
  o.min_accel_jump_m_s2 = n.getDoubleOr("min_accel_jump_m_s2", d.min_accel_jump_m_s2, 0.0, 1e6);
  o.gyro_range_rad_s = n.getDoubleOr("gyro_range_rad_s", d.gyro_range_rad_s, 0.0, 1e6);
  o.accel_range_m_s2 = n.getDoubleOr("accel_range_m_s2", d.accel_range_m_s2, 0.0, 1e6);
  o.saturation_margin = n.getDoubleOr("saturation_margin", d.saturation_margin, 0.0, 0.5);
  return o;
}

ImuGateOptions ImuGateOptions::fromConfig(const ConfigNode& n) {
  return fromConfig(n, ImuGateOptions{});
}

std::string ImuGateOptions::describe() const {
  std::ostringstream os;
  os << "imu_gate: " << (enabled ? "on" : "off") << ", glitches of <= " << max_spike_samples
     << " samples beyond max(" << threshold_mad << " x 1.4826 MAD of the last " << past_samples
     << " samples, " << min_gyro_jump_rad_s << " rad/s | " << min_accel_jump_m_s2
     << " m/s^2) or beyond the range dropped; saturation at " << (1.0 - saturation_margin)
     << " x range (" << gyro_range_rad_s << " rad/s, " << accel_range_m_s2
     << " m/s^2; 0: off) flagged";
  return os.str();
}

ImuGate::ImuGate(const ImuGateOptions& options) : o_(options) {
  if (o_.past_samples < 3) throw Error("ImuGate: past_samples must be >= 3");
  if (o_.max_spike_samples < 1) throw Error("ImuGate: max_spike_samples must be >= 1");
  if (!(o_.threshold_mad > 0.0)) throw Error("ImuGate: threshold_mad must be positive");
}

void ImuGate::axes(const ImuSample& s, double out[6]) {
  for (int k = 0; k < 3; ++k) {
    out[k] = s.gyro_rad_s[k];
    out[3 + k] = s.accel_m_s2[k];
  }
}

ImuGate::AxisStats ImuGate::stats() const {
  AxisStats a{};
  std::vector<double> v(past_.size()), dev(past_.size());
  for (int ax = 0; ax < 6; ++ax) {
    for (size_t i = 0; i < past_.size(); ++i) {
      double x[6];
      axes(past_[i], x);
      v[i] = x[ax];
    }
    std::vector<double> tmp = v;
    const double med = medianOf(&tmp);
    for (size_t i = 0; i < v.size(); ++i) dev[i] = std::abs(v[i] - med);
    const double mad = medianOf(&dev);
    const double floor = ax < 3 ? o_.min_gyro_jump_rad_s : o_.min_accel_jump_m_s2;
    a.median[ax] = med;
    a.tol[ax] = std::max(o_.threshold_mad * kMadToSigma * mad, floor);
  }
  return a;
}

bool ImuGate::saturated(const ImuSample& s) const {
  double x[6];
  axes(s, x);
  const double limit = 1.0 - o_.saturation_margin;
  return anyRangedAxis(x, o_, [limit](double v, double range) { return v >= limit * range; });
}

bool ImuGate::outOfRange(const ImuSample& s) const {
  double x[6];
  axes(s, x);
  const double limit = 1.0 + o_.saturation_margin;
  return anyRangedAxis(x, o_, [limit](double v, double range) { return v > limit * range; });
}

bool ImuGate::plausible(const ImuSample& s) const {
  if (outOfRange(s)) return false;
  if (!o_.enabled || past_.size() < 3) return true;
  const AxisStats a = stats();
  double x[6];
  axes(s, x);
  for (int ax = 0; ax < 6; ++ax) {
    if (std::abs(x[ax] - a.median[ax]) > a.tol[ax]) return false;
  }
  return true;
}

std::optional<ImuGate::Decision> ImuGate::push(const ImuSample& sample) {
  if (!o_.enabled) {
    Decision d{sample, saturated(sample) ? Verdict::kSaturated : Verdict::kAccepted};
    // Off: nothing is dropped (an impossible reading is still flagged saturated).
    ++counts_.accepted;
    if (d.verdict == Verdict::kSaturated) {
      ++counts_.saturated;
      last_saturated_ns_ = sample.t_ns;
    }
    return d;
  }
  pending_.push_back(sample);
  if (static_cast<int>(pending_.size()) <= o_.max_spike_samples) return std::nullopt;
  Decision d{pending_.front(), Verdict::kAccepted};
  pending_.pop_front();
  if (outOfRange(d.sample)) {
    d.verdict = Verdict::kSpike;
  } else if (past_.size() >= 3) {  // before: too little history, the spread is unknown
    const AxisStats a = stats();
    double xk[6];
    axes(d.sample, xk);
    for (int ax = 0; ax < 6 && d.verdict == Verdict::kAccepted; ++ax) {
      const double tol = a.tol[ax];
      if (std::abs(xk[ax] - a.median[ax]) <= tol) continue;
      for (const ImuSample& later : pending_) {  // back to the past's level soon after?
        double xj[6];
        axes(later, xj);
        if (std::abs(xj[ax] - a.median[ax]) <= tol && std::abs(xk[ax] - xj[ax]) > tol) {
          d.verdict = Verdict::kSpike;
          break;
        }
      }
    }
  }
  if (d.verdict == Verdict::kSpike) {
    ++counts_.spikes;
    last_spike_ns_ = d.sample.t_ns;
    return d;
  }
  if (saturated(d.sample)) {
    d.verdict = Verdict::kSaturated;
    ++counts_.saturated;
    last_saturated_ns_ = d.sample.t_ns;
  }
  ++counts_.accepted;
  past_.push_back(d.sample);
  while (static_cast<int>(past_.size()) > o_.past_samples) past_.pop_front();
  return d;
}

ImuGate::Verdict ImuGate::check(const ImuSample& sample) {
  const bool off = o_.enabled && !plausible(sample);
  if (o_.enabled && (outOfRange(sample) || (off && dropped_in_a_row_ < o_.max_spike_samples))) {
    ++dropped_in_a_row_;
    ++counts_.spikes;
    last_spike_ns_ = sample.t_ns;
    return Verdict::kSpike;
  }
  // Off for longer than a glitch: a real step; the history restarts at the new level.
  if (off) past_.clear();
  dropped_in_a_row_ = 0;
  ++counts_.accepted;
  Verdict v = Verdict::kAccepted;
  if (saturated(sample)) {
    v = Verdict::kSaturated;
    ++counts_.saturated;
    last_saturated_ns_ = sample.t_ns;
  }
  if (o_.enabled) {
    past_.push_back(sample);
    while (static_cast<int>(past_.size()) > o_.past_samples) past_.pop_front();
  }
  return v;
}

}  // namespace quadvio::backend
