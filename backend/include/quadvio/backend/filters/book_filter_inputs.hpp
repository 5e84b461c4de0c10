#pragma once
// What the book's three filters (§7.2) share: how raw measurements become the filters' linear
// outputs. The IMU's specific force is rotated to W with the attitude sensor's attitude and gravity
// is removed (the x_a,imu of (7.26)); an ultrasonic range along the body's down axis becomes the
// body's height z_as with the same attitude; time order, stale attitude and non-finite samples are
// checked here once. Frames: W z-up (gravity -z), B body (docs/conventions.md).
#include <cstdint>
#include <optional>
#include <string>

#include "quadvio/backend/estimator.hpp"
#include "quadvio/backend/imu_gate.hpp"
#include "quadvio/core/constants.hpp"
#include "quadvio/core/measurements.hpp"
#include "quadvio/core/state.hpp"

namespace quadvio {
class ConfigNode;
}

namespace quadvio::backend {

/// The ultrasonic altimeter as the filters use it: its beam is the body's -z axis.
struct UltrasonicOptions {
  bool enabled = true;
  Vec3 t_B_U_m = Vec3(0.0, 0.0, -0.05);  ///< sensor position in B (config/sensors/book.yaml)
  double floor_z_W_m = 0.0;              ///< height of the floor in W (sim: 0)
  double min_range_m = 0.15;             ///< readings outside [min, max] are ignored
  double max_range_m = 4.0;
  double max_tilt_deg = 30.0;  ///< beyond this tilt the echo is not the floor below: ignored
  /// Heights farther than this from the filter's altitude are ignored (outliers); 0 = no gate.
  double max_innovation_m = 0.5;
  /// ... unless the last this-many heights agree with each other (each within
  /// relock_consistency_m of the previous one): then the filter's altitude is what is off (a
  /// drifting VO pulled it away), not the sensor, and the heights are used again. 0 = never.
  int relock_after_samples = 10;
  double relock_consistency_m = 0.1;
  double max_age_s = 0.2;  ///< Luenberger/complementary: a height older than this is not used

  /// Reads an `ultrasonic:` mapping, shared by the book's filters, the pad and the road
  /// estimator; an omitted key keeps its value in `defaults` (docs/config.md, "Key policy").
  static UltrasonicOptions fromConfig(const ConfigNode& us, const UltrasonicOptions& defaults);
  /// The same with UltrasonicOptions{} as the defaults.
  static UltrasonicOptions fromConfig(const ConfigNode& us);
};

/// The outlier rule for ultrasonic heights, shared by the book filters, the pad estimator and the
/// road estimator: a height farther than max_innovation_m from the estimator's altitude is
/// rejected, unless it ends a run of relock_after_samples mutually consistent heights (each within
/// relock_consistency_m of the one before). Gating against the estimator's own altitude alone
/// would lock the sensor out for good once something else (a drifting VO, a lost road) has pulled
/// that altitude away.
class RangeHeightGate {
 public:
  enum class Verdict { kUsed, kRelocked, kRejected };

  /// `height_m`: this reading's height; `estimate_m`: the estimator's altitude now, nullopt when
  /// it has none (then nothing is gated). Every reading counts for the consistency run, used or
  /// not.
  Verdict check(double height_m, std::optional<double> estimate_m, const UltrasonicOptions& us);

 private:
  std::optional<double> last_height_m_;
  int consistent_run_ = 0;
};

/// The attitude sensor's last reading carried to t_ns with its body rates, q(t) = q_a Exp(omega_B
/// dt); nullopt without a reading or when it is older than max_age_s. Shared by the book filters
/// and the pad estimator.
std::optional<Quat> attitudeCarriedTo(const std::optional<AttitudeSample>& a, Timestamp t_ns,
                                      double max_age_s);
/// The start of the StateEstimate of an estimator whose attitude is the attitude sensor's (the book
/// filters, the pad estimator): at t_ns, the reading carried there (held when older than
/// max_age_s), its body rates, the position at W's origin; status kNotInitialised (the caller
/// fills in position, velocity and status once it is initialised).
StateEstimate attitudeSensorEstimate(Timestamp t_ns, const std::optional<AttitudeSample>& a,
                                     double max_age_s);
/// A reading an estimator can use: finite, with a quaternion not far from unit length.
bool usableAttitude(const AttitudeSample& a);

/// Options shared by the three filters (the `inputs:` mapping of config/estimators/*.yaml).
struct BookFilterInputOptions {
  double gravity_m_s2 = kGravity_m_s2;
  /// An IMU or range sample is used only if an attitude sample at most this old exists; the
  /// attitude is carried to the sample's time with the attitude sensor's body rates.
  double attitude_max_age_s = 0.1;
  bool vo_use_degraded = true;       ///< use VO measurements with status degraded
  double vo_degraded_after_s = 0.5;  ///< no usable VO for this long: status degraded
  double vo_lost_after_s = 2.0;      ///< no usable VO for this long: status lost
  /// The IMU gate before the accelerometer is used (imu_gate.hpp; config/sensors/book.yaml's
  /// ranges).
  ImuGateOptions imu_gate = [] {
    ImuGateOptions g;
    g.gyro_range_rad_s = 5.23599;
    g.accel_range_m_s2 = 49.0;
    return g;
  }();
  UltrasonicOptions ultrasonic;

  /// Reads an `inputs:` mapping; an omitted key or section takes the default above (docs/config.md,
  /// "Key policy").
  static BookFilterInputOptions fromConfig(const ConfigNode& node);
  std::string describe() const;
};

/// Counters of what the filter did with its input (for reports and tests).
struct BookFilterDiagnostics {
  std::int64_t imu_used = 0;
  std::int64_t imu_skipped_no_attitude = 0;
  std::int64_t vo_used = 0;
  std::int64_t vo_skipped_status = 0;
  std::int64_t range_used = 0;
  std::int64_t range_rejected = 0;  ///< invalid, out of limits, too tilted or gated
  std::int64_t range_relocked = 0;  ///< gated, but used: part of a consistent run (relock)
  std::int64_t non_finite_dropped = 0;
  std::int64_t reinitialisations = 0;     ///< Luenberger/complementary: restarts after VO loss
  std::int64_t imu_spikes_dropped = 0;    ///< by the IMU gate
  std::int64_t out_of_order_dropped = 0;  ///< earlier than the previous measurement (any stream)
};

/// Base of the three filters: implements the Estimator calls, converts the measurements and hands
/// the filters their linear outputs through the on*() hooks, which are called in time order.
class BookFilterBase : public Estimator {
 public:
  explicit BookFilterBase(const BookFilterInputOptions& inputs);

  /// All add* calls (but addTracks, ignored) are taken in non-decreasing time over every stream;
  /// a measurement earlier than the previous one is dropped and counted (out_of_order_dropped),
  /// as are non-finite samples.
  void addImu(const ImuSample& sample) final;
  void addRange(const RangeSample& sample) final;
  void addAttitude(const AttitudeSample& sample) final;
  void addTracks(const FrameTracks& tracks) final;
  void addVo(const VoMeasurement& vo) final;
  StateEstimate estimate() const final;

  const BookFilterDiagnostics& diagnostics() const { return diag_; }
  const BookFilterInputOptions& inputOptions() const { return inputs_; }
  /// Options of the filter itself, one key per line.
  virtual std::string describe() const = 0;

  /// a_W = R_W_B f_B + g_W: specific force to world acceleration, gravity removed.
  static Vec3 worldAcceleration(const Quat& q_W_B, const Vec3& f_B_m_s2, double gravity_m_s2);
  /// Height of B above W's origin from a range along -z_B measured at t_B_U: the beam hits the
  /// floor at z_W = floor, so p_z = floor + r R22 - (R t_B_U)_z. nullopt when the tilt (angle of
  /// z_B from z_W) exceeds max_tilt_deg.
  static std::optional<double> heightFromRange(const Quat& q_W_B, double range_m,
                                               const UltrasonicOptions& us);

 protected:
  struct FilterOutput {
    Vec3 p_W_m = Vec3::Zero();
    Vec3 v_W_m_s = Vec3::Zero();
    /// In StateEstimate's order; only filters that have one set it.
    std::optional<StateEstimate::Covariance> covariance;
  };
  virtual void onAccel(Timestamp t_ns, const Vec3& a_W_m_s2) = 0;
  /// `z_W_m`: height of B from the ultrasonic, already limit-checked and gated. By default it is
  /// held for heldHeightBlend() (the Luenberger observer and the complementary filter).
  virtual void onHeight(Timestamp t_ns, double z_W_m);
  /// A usable VO position. `after_loss`: no usable VO for vo_lost_after_s before this one.
  virtual void onVo(Timestamp t_ns, const Vec3& p_W_m, bool after_loss) = 0;
  /// The filter's state at t_ns (>= every time passed to the hooks).
  virtual FilterOutput outputAt(Timestamp t_ns) const = 0;
  /// Filters' altitude now, for the range gate (only called once initialised).
  virtual double altitudeForGate(Timestamp t_ns) const = 0;

  /// Started by a first usable VO (markStarted()); until then estimate() is not_initialised.
  bool initialised() const { return initialised_; }
  /// The filter (re)starts now; a start after the first counts as a reinitialisation.
  void markStarted();
  /// (1 - w) z_vo + w z_as with the height held by the default onHeight() if it is at most
  /// ultrasonic.max_age_s old at t_ns (and w > 0); else z_vo.
  double heldHeightBlend(Timestamp t_ns, double z_vo_m, double w) const;

  BookFilterDiagnostics diag_;

 private:
  /// False (and counted) for a time earlier than the previous measurement's.
  bool checkTime(Timestamp t_ns, const char* what);
  std::optional<Quat> attitudeAt(Timestamp t_ns) const;

  BookFilterInputOptions inputs_;
  ImuGate gate_;
  std::optional<Timestamp> last_t_ns_;
  std::optional<AttitudeSample> attitude_;
  std::optional<Timestamp> last_vo_ns_;  // last usable VO
  RangeHeightGate range_gate_;
  bool last_vo_degraded_ = false;
  bool initialised_ = false;
  std::optional<Timestamp> held_height_t_ns_;  // the default onHeight()'s latest height
  double held_height_m_ = 0.0;
};

}  // namespace quadvio::backend
