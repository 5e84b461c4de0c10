#pragma once
// Sensor models of the simulator, each on the sim clock (int64 ns) with its own seeded noise
// stream, so that a given seed gives the same noise sequence whatever the trajectory does.
// Rates, noises and mountings come from config/sensors/*.yaml (keys in docs/config.md).
#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "quadvio/calib/camera.hpp"
#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/measurements.hpp"

namespace quadvio::sim {

/// Exact state of the vehicle at one physics tick.
struct TrueState {
  Timestamp t_ns = 0;
  SE3 T_W_B;
  Vec3 v_W_m_s = Vec3::Zero();
  Vec3 omega_B_rad_s = Vec3::Zero();
};

struct ImuSimParams {
  double rate_hz = 200.0;  ///< any rate up to the physics rate (1 kHz); stamps k / rate
  ImuNoiseParams noise;    ///< continuous-time densities
  Vec3 initial_bias_gyro_rad_s = Vec3::Zero();
  Vec3 initial_bias_accel_m_s2 = Vec3::Zero();
  /// The sensor's own low-pass filter (first order, run at the physics rate before sampling);
  /// 0: none. Its group delay at low frequencies is 1 / (2 pi f_c), reported, not compensated.
  double lowpass_bandwidth_hz = 0.0;
  /// Measurement range per axis (saturation); the book's 3DM-GX3-25: +-300 deg/s, +-5 g.
  double gyro_range_rad_s = 300.0 * M_PI / 180.0;
  double accel_range_m_s2 = 5.0 * 9.80665;
};

struct AttitudeSimParams {
  double rate_hz = 100.0;
  double angle_noise_rad = 0.0;   ///< white noise on each Euler angle
  double angle_bias_rad = 0.0;    ///< constant bias per axis, drawn uniformly in +-this per seed
  double rate_noise_rad_s = 0.0;  ///< white noise on each body rate
};

struct UltrasonicSimParams {
  double rate_hz = 20.0;
  double noise_m = 0.0;
  double min_range_m = 0.15;
  double max_range_m = 4.0;
  double dropout_prob = 0.0;  ///< no echo: an invalid sample
  double outlier_prob = 0.0;  ///< multipath: a range drawn uniformly in [min_range, true]
  SE3 T_B_U;                  ///< sensor mounting; the beam is U's +z axis
};

struct CameraSimParams {
  double rate_hz = 13.0;
  std::string rig_file;         ///< calib rig YAML, resolved against the sensors file's folder
  double pixel_noise_px = 0.0;  ///< feature mode: white noise on projected landmarks
};

/// The monocular camera of the book's chapter 6 (§5.4, §6.1.2: a Sony CTDM-5351, 640 x 480,
/// "installed in the lower part of the vehicle, placed pointing downwards"), K of (5.19).
struct DownCameraSimParams {
  bool enabled = false;  ///< off: no triggers (the chapter-7 stereo experiments do not carry it)
  double rate_hz = 15.0;
  calib::PinholeRadtan camera;
  SE3 T_B_C;  ///< mounting; z_C is the optical axis
};

struct SensorSuiteParams {
  ImuSimParams imu;
  AttitudeSimParams attitude;
  UltrasonicSimParams ultrasonic;
  CameraSimParams camera;
  DownCameraSimParams down_camera;
};

/// The downward camera as an ASL camera calibration (cam2/sensor.yaml of a saved dataset).
AslCameraCalibration aslCalibration(const DownCameraSimParams& p);

/// Reads config/sensors/*.yaml. Throws ConfigError naming file, line and key.
SensorSuiteParams loadSensorSuite(const std::string& path);

/// Seed of one sensor's noise stream from the run seed (independent streams per sensor).
std::uint64_t sensorSeed(std::uint64_t run_seed, const std::string& sensor);

/// What an ideal IMU senses at one instant: the body rate and the specific force, both in B.
struct ImuTruth {
  Timestamp t_ns = 0;
  Vec3 omega_B_rad_s = Vec3::Zero();
  Vec3 specific_force_B_m_s2 = Vec3::Zero();  ///< R_W_B^T (a_W - g_W)
};

/// The specific force of a body with acceleration a_W (gravity g along -z of W), in B.
Vec3 specificForceB(const Quat& q_W_B, const Vec3& a_W_m_s2, double gravity_m_s2);

/// IMU as real IMUs sample: the sample stamped t_k is the (filtered) body rate and specific
/// force AT t_k, as EuRoC's ADIS16448 and the book's 3DM-GX3 report, not a mean over the
/// interval after it. The caller feeds the true kinematics at every physics tick (the sensor's
/// internal rate); the optional first-order low-pass runs on those ticks (exact for an input
/// linear between ticks), and a stamp between
/// two ticks takes the value interpolated linearly between them. Stamps are first + round(k /
/// rate) ns, so any rate up to the tick rate works. White noise sigma_c / sqrt(dt) and bias
/// random walk sigma_b sqrt(dt) with dt = 1 / rate; then each axis saturates at its range.
class ImuSimulator {
 public:
  ImuSimulator(const ImuSimParams& params, std::uint64_t seed, Timestamp first_stamp_ns = 0);
  /// Feeds the truth at the next tick (times strictly increasing) and returns the samples whose
  /// stamps lie in (previous tick, this tick] (at the first tick: those at or before it).
  std::vector<ImuSample> addTick(const ImuTruth& tick);
  /// Noise, bias and saturation applied to one point sample of the truth (advances the bias
  /// random walk by one period); addTick() calls it at every stamp.
  ImuSample measure(const ImuTruth& truth_at_stamp);
  const Vec3& biasGyro() const { return bias_gyro_; }
  const Vec3& biasAccel() const { return bias_accel_; }
  Timestamp nextStampNs() const;
  /// Low-frequency group delay of the sensor's filter (0 without one).
  double groupDelayS() const;
  /// Samples clipped at the sensor's range so far (any axis).
  std::int64_t saturatedSamples() const { return saturated_; }

 private:
  ImuSimParams p_;
  double period_s_;
  Timestamp first_stamp_ns_;
  std::int64_t index_ = 0;  ///< of the next stamp
  std::mt19937_64 rng_;
  Vec3 bias_gyro_, bias_accel_;
  bool have_tick_ = false;
  ImuTruth filtered_;  ///< filter output at the last tick
  ImuTruth raw_;       ///< filter input at the last tick
  std::int64_t saturated_ = 0;
};

class AttitudeSimulator {
 public:
  AttitudeSimulator(const AttitudeSimParams& params, std::uint64_t seed);
  AttitudeSample measure(const TrueState& s);
  const Vec3& biasRad() const { return bias_; }

 private:
  AttitudeSimParams p_;
  std::mt19937_64 rng_;
  Vec3 bias_;
};

/// Ultrasonic altimeter. `ray` returns the distance from a point along a direction to the first
/// surface (negative when none within max_range); the simulator passes a Bullet ray test.
class UltrasonicSimulator {
 public:
  UltrasonicSimulator(const UltrasonicSimParams& params, std::uint64_t seed);
  template <typename RayFn>
  RangeSample measure(const TrueState& s, RayFn&& ray) {
    const SE3 T_W_U = s.T_W_B * p_.T_B_U;
    const Vec3 dir = T_W_U.quaternion() * Vec3::UnitZ();
    return fromTrueRange(s.t_ns, ray(T_W_U.translation(), dir, p_.max_range_m));
  }
  /// The noise, dropout and outlier model applied to a true range (negative = no surface).
  RangeSample fromTrueRange(Timestamp t_ns, double true_range_m);

 private:
  UltrasonicSimParams p_;
  std::mt19937_64 rng_;
};

/// Receives measurements as the simulation produces them (all times on the sim clock).
class SensorSink {
 public:
  virtual ~SensorSink() = default;
  virtual void onImu(const ImuSample&) {}
  virtual void onAttitude(const AttitudeSample&) {}
  virtual void onRange(const RangeSample&) {}
  /// A synchronised stereo exposure at `truth.t_ns`; the caller renders or projects landmarks.
  virtual void onCameraTrigger(const TrueState&) {}
  /// An exposure of the downward camera (only when it is enabled); the caller renders it.
  virtual void onDownCameraTrigger(const TrueState&) {}
};

/// Every sensor of the suite on one clock, shared by the closed-loop Simulator and the open-loop
/// ReplaySimulator. emit() sends what is due at a tick: attitude, ultrasonic, camera triggers
/// (stereo, and the downward camera when enabled) at the first tick at or after k / rate, since
/// 13 Hz does not divide 1 kHz. emitImu() takes the IMU truth at a tick and sends the samples
/// stamped up to it; the closed loop calls it one tick late (the acceleration at a tick is known
/// once the next step is taken), so a sample reaches the sink 1 ms after its stamp.
class SensorSchedule {
 public:
  /// Distance to the first surface along a direction, negative when none (ultrasonic rays).
  using RayFn = std::function<double(const Vec3& from_W, const Vec3& dir_W, double max_m)>;
  /// Throws quadvio::Error when an attitude or ultrasonic period is not a multiple of `step_ns`
  /// or the IMU is faster than the ticks.
  SensorSchedule(const SensorSuiteParams& params, std::uint64_t seed, double gravity_m_s2,
                 Duration step_ns, const TrueState& initial);
  /// Measurements other than the IMU due at `truth.t_ns` (the first call, at t = 0, sends
  /// attitude, range and a camera trigger).
  void emit(const TrueState& truth, SensorSink* sink, const RayFn& ray);
  /// The IMU's samples stamped up to `tick.t_ns` (the first at the initial time).
  void emitImu(const ImuTruth& tick, SensorSink* sink);
  const ImuSimulator& imu() const { return imu_; }
  double gravity() const { return g_; }

 private:
  SensorSuiteParams p_;
  double g_;
  ImuSimulator imu_;
  AttitudeSimulator attitude_;
  UltrasonicSimulator ultrasonic_;
  Duration attitude_period_, range_period_;
  Timestamp next_attitude_ = 0, next_range_ = 0;
  std::int64_t camera_index_ = 0;
  std::int64_t down_camera_index_ = 0;
};

}  // namespace quadvio::sim
