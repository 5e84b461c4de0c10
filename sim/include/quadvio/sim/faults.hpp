#pragma once
// Sensor faults injected between the simulated sensors and what the estimators see (issue 18),
// so that every estimator meets the same fault. Declared in a scenario's `faults:` list or in a
// fault file (config/faults/*.yaml, a `faults:` list) given to `sim` and `compare` as --faults.
// Each fault has a type, start_s and duration_s, and its own parameters (strict keys,
// docs/config.md "Fault files"); random draws come from a stream per fault seeded from the run
// seed, so a seed gives the same faults whatever else happens. docs/sim.md, "Faults".
#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "quadvio/core/config.hpp"
#include "quadvio/core/measurements.hpp"
#include "quadvio/sim/sensors.hpp"

namespace quadvio::sim {

enum class FaultType {
  kCameraBlackout,      ///< both images black; features mode: no features
  kCameraFrozen,        ///< the last frame before the fault repeated with new stamps
  kFrameDrops,          ///< each stereo frame lost with `probability`
  kRightCameraMissing,  ///< no right image; features mode: no right pixels
  kExposureJump,        ///< images x `gain` (clipped at 255); features mode: no effect
  kMotionBlur,          ///< horizontal box blur of `length_px`; features mode: no effect
  kImuSpikes,           ///< with `probability` per sample: + gyro_rad_s or + accel_m_s2 on one axis
  kImuSaturation,       ///< accel vibration of `vibration_m_s2` at `frequency_hz`, clipped at range
  kImuGap,              ///< no IMU sample
  kImuJitter,           ///< stamps + N(0, jitter_s) (may reorder them)
  kImuDuplicates,       ///< each sample sent twice with `probability`
  kImuOutOfOrder,       ///< with `probability` a sample swapped with the next
  kRangeOutliers,       ///< with `probability` a range uniform in [min_range_m, true]
  kRangeDropouts,       ///< with `probability` no echo (an invalid sample)
  kAttitudeFrozen,      ///< the last attitude before the fault repeated with new stamps
};

std::string toString(FaultType type);
/// Every type's name as written in fault files, in the enum's order.
const std::vector<std::string>& faultTypeNames();

struct Fault {
  FaultType type = FaultType::kCameraBlackout;
  double start_s = 0.0;
  double duration_s = 0.0;
  double probability = 0.0;     ///< frame_drops, imu_spikes/duplicates/out_of_order, range_*
  double gyro_rad_s = 0.0;      ///< imu_spikes: spike on a gyro axis
  double accel_m_s2 = 0.0;      ///< imu_spikes: spike on an accelerometer axis
  double vibration_m_s2 = 0.0;  ///< imu_saturation: amplitude per accelerometer axis
  double frequency_hz = 0.0;    ///< imu_saturation
  double jitter_s = 0.0;        ///< imu_jitter: standard deviation of the stamp error
  double gain = 1.0;            ///< exposure_jump
  double length_px = 0.0;       ///< motion_blur

  Timestamp startNs() const;
  Timestamp endNs() const;
  bool activeAt(Timestamp t_ns) const { return t_ns >= startNs() && t_ns < endNs(); }
  std::string describe() const;
};

/// The `key:` list of faults below `node` (strict keys per type). Throws ConfigError.
std::vector<Fault> readFaults(const ConfigNode& node, const std::string& key = "faults");
/// A fault file: a `faults:` list (and nothing else). Throws ConfigError naming file/line/key.
std::vector<Fault> loadFaultFile(const std::string& path);

/// Applies the faults to measurements as they pass. Times are the sim clock.
class FaultInjector {
 public:
  struct Counts {
    std::int64_t frames_dropped = 0, frames_blacked = 0, frames_frozen = 0, right_removed = 0,
                 images_altered = 0, imu_spiked = 0, imu_clipped = 0, imu_removed = 0,
                 imu_jittered = 0, imu_duplicated = 0, imu_swapped = 0, range_outliers = 0,
                 range_dropouts = 0, attitude_frozen = 0;
  };
  /// `imu` gives the sensor's ranges (saturation). Throws quadvio::Error for a fault with
  /// negative duration or a probability outside [0, 1].
  FaultInjector(std::vector<Fault> faults, std::uint64_t seed, const ImuSimParams& imu);

  /// The samples to deliver for one measured sample (0, 1 or 2; out-of-order ones come later).
  std::vector<ImuSample> imu(const ImuSample& s);
  RangeSample range(const RangeSample& r, double min_range_m);
  AttitudeSample attitude(const AttitudeSample& a);
  /// Whether the stereo frame at t_ns is lost (frame drops). Called once per frame.
  bool dropFrame(Timestamp t_ns);
  /// Features-mode camera faults (blackout, frozen, right camera missing).
  FrameTracks tracks(const FrameTracks& f);
  /// Images-mode camera faults (blackout, frozen, right missing, exposure, blur).
  StereoFrame images(const StereoFrame& f);

  const std::vector<Fault>& faults() const { return faults_; }
  const Counts& counts() const { return counts_; }
  /// [start, end) of every fault, sorted by start (for the fault figures).
  std::vector<std::pair<Timestamp, Timestamp>> intervals() const;

 private:
  bool active(FaultType type, Timestamp t_ns, size_t* index = nullptr) const;
  double uniform(size_t fault_index);
  double normal(size_t fault_index);

  std::vector<Fault> faults_;
  std::vector<std::mt19937_64> rng_;  // one stream per fault
  ImuSimParams imu_params_;
  std::optional<ImuSample> held_;  // out of order: sent after the next
  std::optional<AttitudeSample> last_attitude_;
  std::optional<FrameTracks> last_tracks_;
  std::optional<StereoFrame> last_images_;
  Counts counts_;
};

/// A SensorSink that passes the IMU, ultrasonic and attitude streams and the camera triggers
/// through a FaultInjector to `inner` (camera contents are the caller's: it renders or projects
/// the frame, then calls tracks() or images()).
class FaultSink final : public SensorSink {
 public:
  FaultSink(FaultInjector* injector, SensorSink* inner, double range_min_m)
      : injector_(injector), inner_(inner), range_min_m_(range_min_m) {}
  void onImu(const ImuSample& s) override;
  void onAttitude(const AttitudeSample& a) override;
  void onRange(const RangeSample& r) override;
  void onCameraTrigger(const TrueState& s) override;
  void onDownCameraTrigger(const TrueState& s) override { inner_->onDownCameraTrigger(s); }

 private:
  FaultInjector* injector_;
  SensorSink* inner_;
  double range_min_m_;
};

}  // namespace quadvio::sim
