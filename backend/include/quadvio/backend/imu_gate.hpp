#pragma once
// IMU sample gate (issue 18): drops single-sample spikes and flags saturated samples before an
// estimator integrates them. A pure class, no estimator inside; docs/backend.md, "IMU gate".
//
// The model: a spike is a glitch of one or a few samples (at most `max_spike_samples`) after which
// the signal is back where it was; real motion, however fast, is continuous at the IMU rate (a
// step in the rate or the specific force stays up). So sample k is tested once the next
// max_spike_samples samples have arrived, per axis of gyro and accelerometer, against the robust
// centre and spread of the last `past_samples` accepted samples (median and 1.4826 x MAD):
//   tol = max(threshold_mad * 1.4826 * MAD, min_jump)       (per axis)
//   spike  <=>  |x_k - median| > tol  and  some later x_j (j = k+1 .. k+max_spike_samples) has
//               |x_j - median| <= tol  and  |x_k - x_j| > tol
// on any axis. A reading beyond the sensor's range (more than saturation_margin above it) cannot
// come from the sensor, which clips there: a spike too. A spike is dropped (the integration
// bridges the gap); a step (the later samples stay off) is accepted. A sample with an axis at
// the range (within saturation_margin) is flagged saturated and kept: the clipped value is the
// best one there is. The gate holds max_spike_samples samples back; pending() shows them.
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "quadvio/core/config.hpp"
#include "quadvio/core/measurements.hpp"

namespace quadvio::backend {

struct ImuGateOptions {
  bool enabled = true;
  int past_samples = 8;               ///< accepted samples the centre and spread come from (>= 3)
  int max_spike_samples = 2;          ///< longest glitch dropped; also the samples held back (>= 1)
  double threshold_mad = 8.0;         ///< deviation in robust standard deviations (1.4826 MAD)
  double min_gyro_jump_rad_s = 1.0;   ///< deviations below this are never a spike
  double min_accel_jump_m_s2 = 10.0;  ///< (vibration and real motion stay under them)
  double gyro_range_rad_s = 0.0;      ///< sensor range per axis; 0: no saturation flag
  double accel_range_m_s2 = 0.0;
  double saturation_margin = 0.01;  ///< fraction of the range: |x| >= (1 - margin) range
                                    ///< saturated, |x| > (1 + margin) range impossible

  /// Reads an `imu_gate:` mapping; an omitted key keeps its value in `defaults` (the enclosing
  /// options' default, which equals its shipped file; docs/config.md, "Key policy").
  static ImuGateOptions fromConfig(const ConfigNode& node, const ImuGateOptions& defaults);
  /// The same with ImuGateOptions{} as the defaults.
  static ImuGateOptions fromConfig(const ConfigNode& node);
  std::string describe() const;
};

class ImuGate {
 public:
  enum class Verdict { kAccepted, kSpike, kSaturated };
  struct Decision {
    ImuSample sample;
    Verdict verdict = Verdict::kAccepted;
  };
  struct Counts {
    std::int64_t accepted = 0;   ///< released to the estimator (saturated ones included)
    std::int64_t spikes = 0;     ///< dropped
    std::int64_t saturated = 0;  ///< flagged (and released)
  };

  /// Throws quadvio::Error for past_samples < 3, max_spike_samples < 1 or a non-positive
  /// threshold.
  explicit ImuGate(const ImuGateOptions& options = {});

  /// Feeds the next sample (times increasing: the caller drops the others) and returns the
  /// decision on the oldest held-back sample, once max_spike_samples newer ones are in:
  /// kAccepted and kSaturated samples go on to the estimator, kSpike ones do not. Disabled: the
  /// sample itself is returned at once.
  std::optional<Decision> push(const ImuSample& sample);
  /// The causal variant, for users that cannot wait for later samples (the book filters, whose
  /// hooks run in time order with the other sensors): the sample is judged on the accepted past
  /// alone; a spike if it fails plausible() and fewer than max_spike_samples samples in a row
  /// were dropped before it (a longer run is a real step: accepted from then on, the first
  /// samples of the step lost). Do not mix with push() on one gate.
  Verdict check(const ImuSample& sample);
  /// The samples held back for the coming decisions, oldest first (empty when disabled).
  const std::deque<ImuSample>& pending() const { return pending_; }
  /// Whether `s` would pass the spike test against the accepted past alone (no look-ahead):
  /// for using the pending sample in an output before its decision.
  bool plausible(const ImuSample& s) const;
  /// Any axis (gyro x y z, accel x y z) at its range minus the margin or beyond.
  bool saturated(const ImuSample& s) const;
  /// Any axis beyond its range plus the margin (no sensor of that range reads this).
  bool outOfRange(const ImuSample& s) const;
  const Counts& counts() const { return counts_; }
  /// Time of the newest dropped spike / saturated sample (nullopt before the first).
  std::optional<Timestamp> lastSpikeNs() const { return last_spike_ns_; }
  std::optional<Timestamp> lastSaturatedNs() const { return last_saturated_ns_; }
  const ImuGateOptions& options() const { return o_; }

 private:
  struct AxisStats {
    double median[6];
    double tol[6];
  };
  AxisStats stats() const;
  static void axes(const ImuSample& s, double out[6]);

  ImuGateOptions o_;
  std::deque<ImuSample> past_;  // accepted, newest last
  std::deque<ImuSample> pending_;
  int dropped_in_a_row_ = 0;  // check()
  Counts counts_;
  std::optional<Timestamp> last_spike_ns_, last_saturated_ns_;
};

}  // namespace quadvio::backend
