#include "quadvio/backend/filters/complementary_filter.hpp"

#include <cmath>
#include <sstream>

#include "quadvio/core/config.hpp"

namespace quadvio::backend {

ComplementaryFilterOptions ComplementaryFilterOptions::fromConfig(const ConfigNode& node) {
  node.requireOnlyKeys({"cutoff_hz", "ultrasonic_weight"});
  const ComplementaryFilterOptions d;
  ComplementaryFilterOptions o;
  o.cutoff_hz = node.getDoubleOr("cutoff_hz", d.cutoff_hz, 1e-3, 100.0);
  o.ultrasonic_weight = node.getDoubleOr("ultrasonic_weight", d.ultrasonic_weight, 0.0, 1.0);
  return o;
}

std::string ComplementaryFilterOptions::describe() const {
  std::ostringstream os;
  os << "complementary: cutoff_hz " << cutoff_hz << " (tau_s " << 1.0 / (2.0 * M_PI * cutoff_hz)
     << "), ultrasonic_weight " << ultrasonic_weight << "\n";
  return os.str();
}

ComplementaryFilter::ComplementaryFilter(const ComplementaryFilterOptions& options,
                                         const BookFilterInputOptions& inputs)
    : BookFilterBase(inputs), options_(options), tau_s_(1.0 / (2.0 * M_PI * options.cutoff_hz)) {}

std::string ComplementaryFilter::describe() const {
  return options_.describe() + inputOptions().describe();
}

void ComplementaryFilter::onAccel(Timestamp t_ns, const Vec3& a_W_m_s2) {
  if (initialised() && have_accel_) {
    dv_ += 0.5 * (last_a_W_ + a_W_m_s2) * toSeconds(t_ns - t_int_ns_);  // trapezoid
  }
  t_int_ns_ = t_ns;
  last_a_W_ = a_W_m_s2;
  have_accel_ = true;
}

Vec3 ComplementaryFilter::deltaVAt(Timestamp t_ns) const {
  if (!have_accel_) return dv_;
  return dv_ + last_a_W_ * toSeconds(t_ns - std::max(t_int_ns_, t_k_ns_));  // held acceleration
}

void ComplementaryFilter::onVo(Timestamp t_ns, const Vec3& p_W_m, bool after_loss) {
  Vec3 p = p_W_m;
  p.z() = heldHeightBlend(t_ns, p_W_m.z(), options_.ultrasonic_weight);
  if (!initialised() || after_loss) {
    // Start (or restart after a loss) at rest: both parts and the position difference zero.
    markStarted();
    x_D_k_.setZero();
    x_I_k_.setZero();
    u_D_k_.setZero();
  } else {
    const double T = toSeconds(t_ns - t_k_ns_);
    if (T <= 0.0) return;  // a second VO at the same time: nothing to differentiate
    const double b = std::exp(-T / tau_s_);
    const Vec3 dv = deltaVAt(t_ns);
    x_D_k_ = b * x_D_k_ + (1.0 - b) * u_D_k_;  // intended (7.49): G1 with its z^-1
    x_I_k_ = b * x_I_k_ + dv;                  // G2 of (7.47) on v_I
    u_D_k_ = (p - p_k_) / T;                   // differentiated position for the next step
  }
  t_k_ns_ = t_ns;
  p_k_ = p;
  dv_.setZero();
  t_int_ns_ = std::max(t_int_ns_, t_ns);
}

Vec3 ComplementaryFilter::velocityAt(Timestamp t_ns) const {
  // The step recursion run to t_ns: equals v^[k+1] of (7.50) when t_ns is the next step.
  const double b = std::exp(-toSeconds(t_ns - t_k_ns_) / tau_s_);
  return b * x_D_k_ + (1.0 - b) * u_D_k_ + b * x_I_k_ + deltaVAt(t_ns);
}

BookFilterBase::FilterOutput ComplementaryFilter::outputAt(Timestamp t_ns) const {
  FilterOutput out;
  out.v_W_m_s = velocityAt(t_ns);
  // The book uses the VO position itself; carried to t_ns with the velocity so that the output
  // is not a vision period old.
  out.p_W_m = p_k_ + out.v_W_m_s * toSeconds(t_ns - t_k_ns_);
  return out;
}

double ComplementaryFilter::altitudeForGate(Timestamp t_ns) const {
  return outputAt(t_ns).p_W_m.z();
}

}  // namespace quadvio::backend
