#include "quadvio/sim/sensors.hpp"

#include <algorithm>
#include <cmath>

#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::sim {

namespace {

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

Vec3 gaussian3(std::mt19937_64& rng, double sigma) {
  std::normal_distribution<double> n(0.0, 1.0);
  const double a = n(rng), b = n(rng), c = n(rng);  // fixed evaluation order
  return sigma * Vec3(a, b, c);
}

Duration periodFromRate(double rate_hz, const char* what) {
  if (!(rate_hz > 0.0)) throw Error(std::string(what) + ": rate must be positive");
  return static_cast<Duration>(std::llround(1e9 / rate_hz));
}

SE3 mountingFromConfig(const ConfigNode& c, const std::string& key) {
  const ConfigNode m = c.child(key);
  m.requireOnlyKeys({"translation_m", "rpy_deg"});
  const auto t = m.getDoubleList("translation_m", 3);
  const auto r = m.getDoubleList("rpy_deg", 3);
  const double d = M_PI / 180.0;
  return SE3(rotationFromRollPitchYaw(r[0] * d, r[1] * d, r[2] * d), Vec3(t[0], t[1], t[2]));
}

}  // namespace

std::uint64_t sensorSeed(std::uint64_t run_seed, const std::string& sensor) {
  std::uint64_t h = 1469598103934665603ULL;  // FNV-1a of the sensor name
  for (unsigned char c : sensor) h = (h ^ c) * 1099511628211ULL;
  return splitmix64(splitmix64(run_seed) ^ h);
}

SensorSuiteParams loadSensorSuite(const std::string& path) {
  const ConfigNode root = ConfigNode::loadFile(path);
  root.requireOnlyKeys({"imu", "attitude", "ultrasonic", "camera", "down_camera"});
  SensorSuiteParams s;
  const ConfigNode imu = root.child("imu");
  imu.requireOnlyKeys({"rate_hz", "gyroscope_noise_density", "gyroscope_random_walk",
                       "accelerometer_noise_density", "accelerometer_random_walk",
                       "initial_bias_gyro_rad_s", "initial_bias_accel_m_s2", "lowpass_bandwidth_hz",
                       "gyroscope_range_deg_s", "accelerometer_range_m_s2"});
  s.imu.rate_hz = imu.getDouble("rate_hz", 1.0, 1000.0);
  s.imu.noise.gyro_noise_density = imu.getDouble("gyroscope_noise_density", 0.0, 1.0);
  s.imu.noise.gyro_random_walk = imu.getDouble("gyroscope_random_walk", 0.0, 1.0);
  s.imu.noise.accel_noise_density = imu.getDouble("accelerometer_noise_density", 0.0, 10.0);
  s.imu.noise.accel_random_walk = imu.getDouble("accelerometer_random_walk", 0.0, 10.0);
  const auto bg = imu.getDoubleList("initial_bias_gyro_rad_s", 3);
  const auto ba = imu.getDoubleList("initial_bias_accel_m_s2", 3);
  s.imu.initial_bias_gyro_rad_s = Vec3(bg[0], bg[1], bg[2]);
  s.imu.initial_bias_accel_m_s2 = Vec3(ba[0], ba[1], ba[2]);
  s.imu.lowpass_bandwidth_hz = imu.getDouble("lowpass_bandwidth_hz", 0.0, 500.0);
  s.imu.gyro_range_rad_s = imu.getDouble("gyroscope_range_deg_s", 1.0, 1e5) * M_PI / 180.0;
  s.imu.accel_range_m_s2 = imu.getDouble("accelerometer_range_m_s2", 1.0, 1e4);

  const ConfigNode att = root.child("attitude");
  att.requireOnlyKeys({"rate_hz", "angle_noise_deg", "angle_bias_deg", "rate_noise_rad_s"});
  s.attitude.rate_hz = att.getDouble("rate_hz", 1.0, 10000.0);
  s.attitude.angle_noise_rad = att.getDouble("angle_noise_deg", 0.0, 10.0) * M_PI / 180.0;
  s.attitude.angle_bias_rad = att.getDouble("angle_bias_deg", 0.0, 10.0) * M_PI / 180.0;
  s.attitude.rate_noise_rad_s = att.getDouble("rate_noise_rad_s", 0.0, 1.0);

  const ConfigNode us = root.child("ultrasonic");
  us.requireOnlyKeys({"rate_hz", "noise_m", "min_range_m", "max_range_m", "dropout_prob",
                      "outlier_prob", "T_B_U"});
  s.ultrasonic.rate_hz = us.getDouble("rate_hz", 0.1, 1000.0);
  s.ultrasonic.noise_m = us.getDouble("noise_m", 0.0, 1.0);
  s.ultrasonic.min_range_m = us.getDouble("min_range_m", 0.0, 10.0);
  s.ultrasonic.max_range_m = us.getDouble("max_range_m", 0.1, 100.0);
  if (s.ultrasonic.max_range_m <= s.ultrasonic.min_range_m) {
    throw ConfigError(us.where("max_range_m") + ": must exceed min_range_m");
  }
  s.ultrasonic.dropout_prob = us.getDouble("dropout_prob", 0.0, 1.0);
  s.ultrasonic.outlier_prob = us.getDouble("outlier_prob", 0.0, 1.0);
  s.ultrasonic.T_B_U = mountingFromConfig(us, "T_B_U");

  const ConfigNode cam = root.child("camera");
  cam.requireOnlyKeys({"rate_hz", "rig", "pixel_noise_px"});
  s.camera.rate_hz = cam.getDouble("rate_hz", 0.1, 1000.0);
  s.camera.rig_file = cam.getString("rig");
  s.camera.pixel_noise_px = cam.getDouble("pixel_noise_px", 0.0, 10.0);

  if (root.has("down_camera")) {
    const ConfigNode dc = root.child("down_camera");
    dc.requireOnlyKeys({"enabled", "rate_hz", "resolution", "intrinsics", "distortion", "T_B_C"});
    DownCameraSimParams& d = s.down_camera;
    d.enabled = dc.getBool("enabled");
    d.rate_hz = dc.getDouble("rate_hz", 0.1, 1000.0);
    const auto res = dc.getDoubleList("resolution", 2);
    const auto k = dc.getDoubleList("intrinsics", 4);
    const auto dist = dc.getDoubleList("distortion", 5);
    if (!(res[0] >= 1 && res[1] >= 1 && res[0] <= 10000 && res[1] <= 10000) ||
        res[0] != std::floor(res[0]) || res[1] != std::floor(res[1])) {
      throw ConfigError(dc.where("resolution") + ": expected two positive whole numbers");
    }
    if (!(k[0] > 0.0 && k[1] > 0.0)) {
      throw ConfigError(dc.where("intrinsics") + ": fx and fy must be positive");
    }
    d.camera.width = static_cast<int>(res[0]);
    d.camera.height = static_cast<int>(res[1]);
    d.camera.fx = k[0];
    d.camera.fy = k[1];
    d.camera.cx = k[2];
    d.camera.cy = k[3];
    d.camera.k1 = dist[0];
    d.camera.k2 = dist[1];
    d.camera.p1 = dist[2];
    d.camera.p2 = dist[3];
    d.camera.k3 = dist[4];
    d.T_B_C = mountingFromConfig(dc, "T_B_C");
  }
  return s;
}

AslCameraCalibration aslCalibration(const DownCameraSimParams& p) {
  if (p.camera.k3 != 0.0) {
    throw Error(
        "down_camera: an ASL sensor.yaml holds four radial-tangential coefficients; k3 "
        "must be 0");
  }
  AslCameraCalibration a;
  a.camera_model = "pinhole";
  a.distortion_model = "radial-tangential";
  a.intrinsics = {p.camera.fx, p.camera.fy, p.camera.cx, p.camera.cy};
  a.distortion = {p.camera.k1, p.camera.k2, p.camera.p1, p.camera.p2};
  a.width = p.camera.width;
  a.height = p.camera.height;
  a.rate_hz = p.rate_hz;
  a.T_B_C = p.T_B_C;
  return a;
}

Vec3 specificForceB(const Quat& q_W_B, const Vec3& a_W, double g) {
  return q_W_B.conjugate() * (a_W - Vec3(0.0, 0.0, -g));
}

ImuSimulator::ImuSimulator(const ImuSimParams& p, std::uint64_t seed, Timestamp first_stamp_ns)
    : p_(p),
      period_s_(1.0 / p.rate_hz),
      first_stamp_ns_(first_stamp_ns),
      rng_(seed),
      bias_gyro_(p.initial_bias_gyro_rad_s),
      bias_accel_(p.initial_bias_accel_m_s2) {
  if (!(p.rate_hz > 0.0)) throw Error("imu: rate must be positive");
  if (!(p.lowpass_bandwidth_hz >= 0.0)) throw Error("imu: low-pass bandwidth must be >= 0");
  if (!(p.gyro_range_rad_s > 0.0 && p.accel_range_m_s2 > 0.0)) {
    throw Error("imu: measurement ranges must be positive");
  }
}

Timestamp ImuSimulator::nextStampNs() const {
  return first_stamp_ns_ +
         static_cast<Timestamp>(std::llround(static_cast<double>(index_) * 1e9 / p_.rate_hz));
}

double ImuSimulator::groupDelayS() const {
  return p_.lowpass_bandwidth_hz > 0.0 ? 1.0 / (2.0 * M_PI * p_.lowpass_bandwidth_hz) : 0.0;
}

std::vector<ImuSample> ImuSimulator::addTick(const ImuTruth& tick) {
  std::vector<ImuSample> out;
  if (have_tick_ && tick.t_ns <= filtered_.t_ns) {
    throw Error("imu: ticks must come in increasing time");
  }
  const ImuTruth prev = filtered_;
  ImuTruth now = tick;
  if (have_tick_ && p_.lowpass_bandwidth_hz > 0.0) {
    // First-order low-pass tau dy/dt = x - y, solved exactly over the tick for an input linear
    // between the two ticks: y1 = x1 - s tau + (y0 - x0 + s tau) e^(-h / tau), s = (x1 - x0) / h.
    const double h = toSeconds(tick.t_ns - prev.t_ns);
    const double tau = groupDelayS();
    const double e = std::exp(-h / tau);
    const auto lowpass = [&](const Vec3& x0, const Vec3& x1, const Vec3& y0) -> Vec3 {
      const Vec3 s_tau = (x1 - x0) / h * tau;
      return x1 - s_tau + (y0 - x0 + s_tau) * e;
    };
    now.omega_B_rad_s = lowpass(raw_.omega_B_rad_s, tick.omega_B_rad_s, prev.omega_B_rad_s);
    now.specific_force_B_m_s2 =
        lowpass(raw_.specific_force_B_m_s2, tick.specific_force_B_m_s2, prev.specific_force_B_m_s2);
  }
  for (Timestamp ts = nextStampNs(); ts <= tick.t_ns; ts = nextStampNs()) {
    ImuTruth at = now;
    at.t_ns = ts;
    if (have_tick_ && ts < tick.t_ns) {
      // Between two ticks: linear in time (stamps off the tick grid, e.g. 300 Hz on 1 kHz).
      const double u = toSeconds(ts - prev.t_ns) / toSeconds(tick.t_ns - prev.t_ns);
      at.omega_B_rad_s = (1.0 - u) * prev.omega_B_rad_s + u * now.omega_B_rad_s;
      at.specific_force_B_m_s2 =
          (1.0 - u) * prev.specific_force_B_m_s2 + u * now.specific_force_B_m_s2;
    }
    out.push_back(measure(at));
    ++index_;
  }
  filtered_ = now;
  raw_ = tick;
  have_tick_ = true;
  return out;
}

ImuSample ImuSimulator::measure(const ImuTruth& truth) {
  const double dt = period_s_;
  ImuSample s;
  s.t_ns = truth.t_ns;
  // Discrete white noise of a continuous density: sigma_d = sigma_c / sqrt(dt).
  s.gyro_rad_s = truth.omega_B_rad_s + bias_gyro_ +
                 gaussian3(rng_, p_.noise.gyro_noise_density / std::sqrt(dt));
  s.accel_m_s2 = truth.specific_force_B_m_s2 + bias_accel_ +
                 gaussian3(rng_, p_.noise.accel_noise_density / std::sqrt(dt));
  // Bias random walk over one period: sigma_b sqrt(dt).
  bias_gyro_ += gaussian3(rng_, p_.noise.gyro_random_walk * std::sqrt(dt));
  bias_accel_ += gaussian3(rng_, p_.noise.accel_random_walk * std::sqrt(dt));
  // The sensor's range: each axis clips (the estimators see the clipped value, as on a real IMU).
  bool clipped = false;
  for (int i = 0; i < 3; ++i) {
    const double g = std::clamp(s.gyro_rad_s[i], -p_.gyro_range_rad_s, p_.gyro_range_rad_s);
    const double f = std::clamp(s.accel_m_s2[i], -p_.accel_range_m_s2, p_.accel_range_m_s2);
    clipped = clipped || g != s.gyro_rad_s[i] || f != s.accel_m_s2[i];
    s.gyro_rad_s[i] = g;
    s.accel_m_s2[i] = f;
  }
  if (clipped) ++saturated_;
  return s;
}

AttitudeSimulator::AttitudeSimulator(const AttitudeSimParams& p, std::uint64_t seed)
    : p_(p), rng_(seed) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double a = u(rng_), b = u(rng_), c = u(rng_);
  bias_ = p.angle_bias_rad * Vec3(a, b, c);
}

AttitudeSample AttitudeSimulator::measure(const TrueState& s) {
  const Vec3 rpy = rollPitchYawFromRotation(s.T_W_B.rotationMatrix()) + bias_ +
                   gaussian3(rng_, p_.angle_noise_rad);
  AttitudeSample out;
  out.t_ns = s.t_ns;
  out.q_W_B = Quat(rotationFromRollPitchYaw(rpy.x(), rpy.y(), rpy.z()));
  out.omega_B_rad_s = s.omega_B_rad_s + gaussian3(rng_, p_.rate_noise_rad_s);
  return out;
}

UltrasonicSimulator::UltrasonicSimulator(const UltrasonicSimParams& p, std::uint64_t seed)
    : p_(p), rng_(seed) {}

RangeSample UltrasonicSimulator::fromTrueRange(Timestamp t_ns, double true_range_m) {
  // Draw every random number every time, so the stream does not depend on the geometry.
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> n(0.0, 1.0);
  const double drop = u(rng_), outlier = u(rng_), frac = u(rng_), noise = n(rng_);
  RangeSample r;
  r.t_ns = t_ns;
  if (true_range_m < p_.min_range_m || true_range_m > p_.max_range_m || drop < p_.dropout_prob) {
    r.valid = false;
    r.range_m = 0.0;
    return r;
  }
  r.range_m = outlier < p_.outlier_prob ? p_.min_range_m + frac * (true_range_m - p_.min_range_m)
                                        : true_range_m + p_.noise_m * noise;
  r.valid = true;
  return r;
}

SensorSchedule::SensorSchedule(const SensorSuiteParams& p, std::uint64_t seed, double g,
                               Duration step_ns, const TrueState& initial)
    : p_(p),
      g_(g),
      imu_(p.imu, sensorSeed(seed, "imu0"), initial.t_ns),
      attitude_(p.attitude, sensorSeed(seed, "attitude0")),
      ultrasonic_(p.ultrasonic, sensorSeed(seed, "range0")),
      attitude_period_(periodFromRate(p.attitude.rate_hz, "attitude")),
      range_period_(periodFromRate(p.ultrasonic.rate_hz, "ultrasonic")),
      next_attitude_(initial.t_ns),
      next_range_(initial.t_ns) {
  if (!(p.camera.rate_hz > 0.0)) throw Error("camera: rate must be positive");
  if (p.down_camera.enabled && !(p.down_camera.rate_hz > 0.0)) {
    throw Error("down_camera: rate must be positive");
  }
  if (periodFromRate(p.imu.rate_hz, "imu") < step_ns) {
    throw Error("simulator: IMU rate " + std::to_string(p.imu.rate_hz) +
                " Hz is above the physics rate (step " + std::to_string(step_ns) + " ns)");
  }
  for (Duration d : {attitude_period_, range_period_}) {
    if (d % step_ns != 0) {
      throw Error("simulator: sensor period " + std::to_string(d) +
                  " ns is not a multiple of the physics step " + std::to_string(step_ns) +
                  " ns (choose rates that divide 1 kHz)");
    }
  }
}

void SensorSchedule::emitImu(const ImuTruth& tick, SensorSink* sink) {
  const std::vector<ImuSample> samples = imu_.addTick(tick);
  if (!sink) return;
  for (const ImuSample& s : samples) sink->onImu(s);
}

void SensorSchedule::emit(const TrueState& truth, SensorSink* sink, const RayFn& ray) {
  if (!sink) return;
  if (truth.t_ns >= next_attitude_) {
    sink->onAttitude(attitude_.measure(truth));
    next_attitude_ += attitude_period_;
  }
  if (truth.t_ns >= next_range_) {
    sink->onRange(ultrasonic_.measure(truth, ray));
    next_range_ += range_period_;
  }
  const Timestamp next_cam = static_cast<Timestamp>(
      std::ceil(static_cast<double>(camera_index_) * 1e9 / p_.camera.rate_hz));
  if (truth.t_ns >= next_cam) {
    sink->onCameraTrigger(truth);
    ++camera_index_;
  }
  if (p_.down_camera.enabled) {
    const Timestamp next_down = static_cast<Timestamp>(
        std::ceil(static_cast<double>(down_camera_index_) * 1e9 / p_.down_camera.rate_hz));
    if (truth.t_ns >= next_down) {
      sink->onDownCameraTrigger(truth);
      ++down_camera_index_;
    }
  }
}

}  // namespace quadvio::sim
