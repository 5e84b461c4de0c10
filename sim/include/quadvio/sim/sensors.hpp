#pragma once
// Sensor models of the simulator, each on the sim clock (int64 ns) with its own seeded noise
// stream, so that a given seed gives the same noise sequence whatever the trajectory does.
// Rates, noises and mountings come from config/sensors/*.yaml (keys in docs/config.md).
#include <cstdint>
#include <functional>
#include <random>
#include <string>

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
  double rate_hz = 200.0;
  ImuNoiseParams noise;  ///< continuous-time densities
  Vec3 initial_bias_gyro_rad_s = Vec3::Zero();
  Vec3 initial_bias_accel_m_s2 = Vec3::Zero();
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

/// IMU: the sample stamped at a.t_ns is what the IMU measures over [a, b] (the interval's
/// delta-angle and delta-velocity, as IMUs with internal integration report), so that
///   R_b = R_a Exp(w dt),  v_b = v_a + (R_a f + g_W) dt
/// hold exactly for the noise-free sample. White noise sigma_c / sqrt(dt), bias random walk
/// sigma_b sqrt(dt).
class ImuSimulator {
 public:
  ImuSimulator(const ImuSimParams& params, std::uint64_t seed, double gravity_m_s2 = 9.81);
  ImuSample measure(const TrueState& a, const TrueState& b);
  /// The noise-free sample over [a, b].
  ImuSample ideal(const TrueState& a, const TrueState& b) const;
  const Vec3& biasGyro() const { return bias_gyro_; }
  const Vec3& biasAccel() const { return bias_accel_; }
  Duration periodNs() const { return period_ns_; }

 private:
  ImuSimParams p_;
  double g_;
  Duration period_ns_;
  std::mt19937_64 rng_;
  Vec3 bias_gyro_, bias_accel_;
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
/// ReplaySimulator: after each step, emit() sends what is due at the new time (IMU over the
/// interval that just ended, attitude, ultrasonic, camera triggers (stereo, and the downward
/// camera when enabled) at the first tick at or after k / rate, since 13 Hz does not divide
/// 1 kHz).
class SensorSchedule {
 public:
  /// Distance to the first surface along a direction, negative when none (ultrasonic rays).
  using RayFn = std::function<double(const Vec3& from_W, const Vec3& dir_W, double max_m)>;
  /// Throws quadvio::Error when a sensor period is not a multiple of `step_ns`.
  SensorSchedule(const SensorSuiteParams& params, std::uint64_t seed, double gravity_m_s2,
                 Duration step_ns, const TrueState& initial);
  /// Measurements due at `truth.t_ns` (the first call, at t = 0, sends attitude, range and a
  /// camera trigger; the IMU's first sample follows one period later).
  void emit(const TrueState& truth, SensorSink* sink, const RayFn& ray);
  const ImuSimulator& imu() const { return imu_; }

 private:
  SensorSuiteParams p_;
  ImuSimulator imu_;
  AttitudeSimulator attitude_;
  UltrasonicSimulator ultrasonic_;
  Duration imu_period_, attitude_period_, range_period_;
  Timestamp next_imu_, next_attitude_ = 0, next_range_ = 0;
  std::int64_t camera_index_ = 0;
  std::int64_t down_camera_index_ = 0;
  TrueState imu_start_;
};

}  // namespace quadvio::sim
