// The simulated quad-rotor and its sensors against closed forms.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "quadvio/control/mixer.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/sim/simulator.hpp"
#include "test_util.hpp"

using namespace quadvio;
using namespace quadvio::sim;

namespace {

VehicleParams vehicle() {
  return loadVehicleParams(std::string(QUADVIO_SOURCE_DIR) + "/config/vehicles/x_flyer.yaml");
}

SensorSuiteParams sensors() {
  return loadSensorSuite(std::string(QUADVIO_SOURCE_DIR) + "/config/sensors/book.yaml");
}

SensorSuiteParams noiseFree() {
  SensorSuiteParams s = sensors();
  s.imu.noise = ImuNoiseParams{};
  s.imu.initial_bias_gyro_rad_s.setZero();
  s.imu.initial_bias_accel_m_s2.setZero();
  s.attitude.angle_noise_rad = s.attitude.angle_bias_rad = s.attitude.rate_noise_rad_s = 0.0;
  s.ultrasonic.noise_m = s.ultrasonic.dropout_prob = s.ultrasonic.outlier_prob = 0.0;
  return s;
}

SimulatorConfig airborne(double z, const SensorSuiteParams& s) {
  SimulatorConfig c;
  c.vehicle = vehicle();
  c.sensors = s;
  c.initial_T_W_B = SE3(Quat::Identity(), Vec3(0, 0, z));
  c.initial_rotor_speeds = hoverRotorSpeeds(c.vehicle);
  return c;
}

struct Recorder : SensorSink {
  std::vector<ImuSample> imu;
  std::vector<AttitudeSample> att;
  std::vector<RangeSample> range;
  std::vector<TrueState> cam;
  std::vector<TrueState> down;
  void onDownCameraTrigger(const TrueState& s) override { down.push_back(s); }
  void onImu(const ImuSample& s) override { imu.push_back(s); }
  void onAttitude(const AttitudeSample& s) override { att.push_back(s); }
  void onRange(const RangeSample& s) override { range.push_back(s); }
  void onCameraTrigger(const TrueState& s) override { cam.push_back(s); }
};

}  // namespace

TEST(Quadrotor, WrenchMatchesTheMixerAllocation) {
  const VehicleParams p = vehicle();
  control::XConfigGeometry g;
  g.arm_length_m = p.arm_length_m;
  g.thrust_coeff = p.thrust_coeff;
  g.torque_coeff = p.torque_coeff;
  const control::XMixer mixer(g);
  const RotorSpeeds w{380.0, 400.0, 390.0, 410.0};
  const BodyWrench b = rotorWrench(p, w, Vec3::Zero(), Vec3::Zero());
  Eigen::Vector4d f;
  for (int i = 0; i < 4; ++i) f[i] = p.thrust_coeff * w[i] * w[i];
  const Eigen::Vector4d expected = mixer.allocation() * f;
  EXPECT_NEAR(b.thrust_N, expected[0], 1e-12);
  EXPECT_NEAR(b.torque_B_Nm.x(), expected[1], 1e-12);
  EXPECT_NEAR(b.torque_B_Nm.y(), expected[2], 1e-12);
  EXPECT_NEAR(b.torque_B_Nm.z(), expected[3], 1e-12);
  // Drag opposes motion.
  const BodyWrench d = rotorWrench(p, w, Vec3(1, 0, 0), Vec3(0, 0, 1));
  EXPECT_LT(d.force_B_N.x(), 0.0);
  EXPECT_LT(d.torque_B_Nm.z(), b.torque_B_Nm.z());
}

TEST(Simulator, HoverEquilibrium) {
  Simulator sim(airborne(1.5, noiseFree()));
  const RotorSpeeds hover = hoverRotorSpeeds(sim.config().vehicle);
  for (int i = 0; i < 2000; ++i) sim.step(hover, nullptr);
  EXPECT_NEAR(sim.lastWrench().thrust_N, sim.config().vehicle.mass_kg * 9.81,
              0.005 * sim.config().vehicle.mass_kg * 9.81);
  EXPECT_NEAR(sim.truth().T_W_B.translation().z(), 1.5, 1e-6);
  EXPECT_LT(sim.truth().v_W_m_s.norm(), 1e-6);
  EXPECT_FALSE(sim.crashed());
}

TEST(Simulator, RestsOnTheFloorWithIdleRotors) {
  SimulatorConfig c = airborne(0.0, noiseFree());
  c.initial_T_W_B = SE3(Quat::Identity(), Vec3(0, 0, c.vehicle.collision_half_extents_m.z()));
  c.initial_rotor_speeds.reset();
  Simulator sim(c);
  const double idle = c.vehicle.min_rotor_speed_rad_s;
  for (int i = 0; i < 2000; ++i) sim.step({idle, idle, idle, idle}, nullptr);
  EXPECT_NEAR(sim.truth().T_W_B.translation().z(), c.vehicle.collision_half_extents_m.z(), 5e-3);
  EXPECT_LT(sim.truth().v_W_m_s.norm(), 1e-2);
}

TEST(Simulator, NoiseFreeImuIntegratesToTheTrueTrajectory) {
  Simulator sim(airborne(1.5, noiseFree()));
  Recorder rec;
  std::vector<TrueState> truth_at_imu{sim.truth()};
  // Fly 10 s under a small truth-fed PD (attitude and height) tracking rocking references,
  // so the vehicle stays in the air and really moves on every axis.
  const VehicleParams& vp = sim.config().vehicle;
  control::XConfigGeometry g;
  g.arm_length_m = vp.arm_length_m;
  g.thrust_coeff = vp.thrust_coeff;
  g.torque_coeff = vp.torque_coeff;
  g.min_rotor_speed_rad_s = vp.min_rotor_speed_rad_s;
  g.max_rotor_speed_rad_s = vp.max_rotor_speed_rad_s;
  const control::XMixer mixer(g);
  double min_z = 10.0, max_tilt = 0.0;
  for (int i = 0; i < 10000; ++i) {
    const double t = i * 1e-3;
    const TrueState& s = sim.truth();
    const Vec3 rpy = rollPitchYawFromRotation(s.T_W_B.rotationMatrix());
    const Vec3 ref(0.08 * std::sin(1.7 * t), 0.06 * std::sin(1.1 * t + 0.5),
                   0.5 * std::sin(0.3 * t));
    const Vec3 tau = vp.inertia_kg_m2.cwiseProduct(-36.0 * (rpy - ref) - 12.0 * s.omega_B_rad_s);
    const double thrust =
        vp.mass_kg * (9.81 + 4.0 * (1.5 + 0.3 * std::sin(0.8 * t) - s.T_W_B.translation().z()) -
                      4.0 * s.v_W_m_s.z());
    sim.step(mixer.mix(thrust, tau).rotor_speed_rad_s, &rec);
    if (sim.now() % fromMilliseconds(5) == 0) truth_at_imu.push_back(sim.truth());
    min_z = std::min(min_z, sim.truth().T_W_B.translation().z());
    max_tilt = std::max({max_tilt, std::abs(rpy.x()), std::abs(rpy.y())});
  }
  EXPECT_GT(min_z, 0.5);
  EXPECT_GT(max_tilt, 2.0 * M_PI / 180.0);
  ASSERT_EQ(rec.imu.size(), 2000u);
  // Integrate: R+ = R Exp(w dt), v+ = v + (R f + g) dt, p+ = p + v dt + (R f + g) dt^2 / 2.
  Quat q = truth_at_imu[0].T_W_B.quaternion();
  Vec3 v = truth_at_imu[0].v_W_m_s, p = truth_at_imu[0].T_W_B.translation();
  const double dt = 0.005;
  for (const ImuSample& s : rec.imu) {
    const Vec3 a_W = q * s.accel_m_s2 + Vec3(0, 0, -9.81);
    p += v * dt + 0.5 * a_W * dt * dt;
    v += a_W * dt;
    q = (q * expSO3(s.gyro_rad_s * dt)).normalized();
  }
  const TrueState& end = truth_at_imu.back();
  const double moved = (end.T_W_B.translation() - truth_at_imu[0].T_W_B.translation()).norm();
  std::printf(
      "[ figures  ] 10 s flight, moved %.3f m, max tilt %.1f deg: IMU dead reckoning error "
      "%.3f mm, %.5f deg\n",
      moved, max_tilt * 180.0 / M_PI, (p - end.T_W_B.translation()).norm() * 1e3,
      angularDistance(q, end.T_W_B.quaternion()) * 180.0 / M_PI);
  EXPECT_GT(moved, 0.05);  // it really flew somewhere
  EXPECT_LT((p - end.T_W_B.translation()).norm(), 1e-3);
  EXPECT_LT(angularDistance(q, end.T_W_B.quaternion()) * 180.0 / M_PI, 0.01);
}

TEST(Simulator, ImuNoiseGrowsAsTheDensitiesPredict) {
  // Standing truth, many seeds: integrated gyro white noise gives an angle error of
  // sigma_g sqrt(T) per axis; accelerometer white noise a velocity error of sigma_a sqrt(T); the
  // bias random walk a bias change of sigma_b sqrt(T).
  ImuSimParams p = sensors().imu;
  p.initial_bias_gyro_rad_s.setZero();
  p.initial_bias_accel_m_s2.setZero();
  const double T = 10.0, dt = 0.005;
  const int n = static_cast<int>(T / dt), seeds = 200;
  double sq_angle = 0, sq_vel = 0, sq_bg = 0, sq_ba = 0;
  for (int seed = 0; seed < seeds; ++seed) {
    ImuSimParams white = p;
    white.noise.gyro_random_walk = white.noise.accel_random_walk = 0.0;
    ImuSimulator imu(white, sensorSeed(seed, "imu0"));
    ImuSimulator walk(p, sensorSeed(seed, "imu0"));
    TrueState a, b;
    Vec3 angle = Vec3::Zero(), vel = Vec3::Zero();
    for (int k = 0; k < n; ++k) {
      a.t_ns = fromSeconds(k * dt);
      b.t_ns = fromSeconds((k + 1) * dt);
      const ImuSample s = imu.measure(a, b);
      angle += s.gyro_rad_s * dt;
      vel += (s.accel_m_s2 - Vec3(0, 0, 9.81)) * dt;
      walk.measure(a, b);
    }
    sq_angle += angle.squaredNorm() / 3;
    sq_vel += vel.squaredNorm() / 3;
    sq_bg += walk.biasGyro().squaredNorm() / 3;
    sq_ba += walk.biasAccel().squaredNorm() / 3;
  }
  // 600 samples of each: the RMS is within ~6% of the truth with high probability; allow 12%.
  EXPECT_NEAR(std::sqrt(sq_angle / seeds), p.noise.gyro_noise_density * std::sqrt(T),
              0.12 * p.noise.gyro_noise_density * std::sqrt(T));
  EXPECT_NEAR(std::sqrt(sq_vel / seeds), p.noise.accel_noise_density * std::sqrt(T),
              0.12 * p.noise.accel_noise_density * std::sqrt(T));
  EXPECT_NEAR(std::sqrt(sq_bg / seeds), p.noise.gyro_random_walk * std::sqrt(T),
              0.12 * p.noise.gyro_random_walk * std::sqrt(T));
  EXPECT_NEAR(std::sqrt(sq_ba / seeds), p.noise.accel_random_walk * std::sqrt(T),
              0.12 * p.noise.accel_random_walk * std::sqrt(T));
}

TEST(Simulator, UltrasonicMeasuresTheFloorAndBoxesAlongItsBeam) {
  SensorSuiteParams s = noiseFree();
  SimulatorConfig c = airborne(1.5, s);
  Recorder rec;
  {
    Simulator sim(c);
    sim.step(hoverRotorSpeeds(c.vehicle), &rec);
    ASSERT_FALSE(rec.range.empty());
    EXPECT_TRUE(rec.range[0].valid);
    EXPECT_NEAR(rec.range[0].range_m, 1.5 - 0.05, 1e-9);  // sensor 5 cm under the IMU
  }
  {  // tilted by 20 deg about x: the beam hits the floor at h / cos(20 deg)
    SimulatorConfig t = c;
    t.initial_T_W_B = SE3(expSO3(Vec3(20.0 * M_PI / 180.0, 0, 0)), Vec3(0, 0, 1.5));
    Simulator sim(t);
    Recorder r;
    sim.step(hoverRotorSpeeds(c.vehicle), &r);
    const Vec3 p_U = t.initial_T_W_B * Vec3(0, 0, -0.05);
    EXPECT_NEAR(r.range[0].range_m, p_U.z() / std::cos(20.0 * M_PI / 180.0), 1e-6);
  }
  {  // a 40 cm box under the vehicle
    SimulatorConfig b = c;
    b.scene_boxes.push_back({SE3(Quat::Identity(), Vec3(0, 0, 0.2)), Vec3(0.5, 0.5, 0.2)});
    Simulator sim(b);
    Recorder r;
    sim.step(hoverRotorSpeeds(c.vehicle), &r);
    EXPECT_NEAR(r.range[0].range_m, 1.45 - 0.4, 1e-6);
  }
  {  // out of range: invalid, never a made-up value
    Simulator sim(airborne(6.0, s));
    Recorder r;
    sim.step(hoverRotorSpeeds(c.vehicle), &r);
    EXPECT_FALSE(r.range[0].valid);
  }
}

TEST(Simulator, UltrasonicDropoutsAndOutliersAtTheirRates) {
  UltrasonicSimParams p = sensors().ultrasonic;
  p.dropout_prob = 0.1;
  p.outlier_prob = 0.05;
  UltrasonicSimulator us(p, 42);
  int dropped = 0, outliers = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const RangeSample r = us.fromTrueRange(i, 2.0);
    if (!r.valid)
      ++dropped;
    else if (std::abs(r.range_m - 2.0) > 6 * p.noise_m)
      ++outliers;
  }
  EXPECT_NEAR(dropped / double(n), 0.1, 0.01);
  // Outliers drawn in [min, true] that land within 6 sigma of the truth are not counted.
  EXPECT_NEAR(outliers / double(n), 0.05 * 0.9 * (1.0 - 0.06 / 1.85), 0.01);
}

TEST(Simulator, SensorRatesAndCameraTimes) {
  Simulator sim(airborne(1.5, noiseFree()));
  Recorder rec;
  const RotorSpeeds hover = hoverRotorSpeeds(sim.config().vehicle);
  for (int i = 0; i < 1000; ++i) sim.step(hover, &rec);
  EXPECT_EQ(rec.imu.size(), 200u);
  EXPECT_EQ(rec.att.size(), 101u);  // t = 0 .. 1 s inclusive
  EXPECT_EQ(rec.range.size(), 21u);
  ASSERT_EQ(rec.cam.size(), 14u);                    // 13 Hz: k / 13 s for k = 0..13
  EXPECT_EQ(rec.cam[1].t_ns, fromMilliseconds(77));  // first tick at or after 76.92 ms
  EXPECT_EQ(rec.imu[0].t_ns, 0);                     // stamped at the start of its interval
  EXPECT_TRUE(rec.down.empty());                     // the downward camera is off by default
}

TEST(Simulator, DownwardCameraTriggersAt15HzWhenEnabled) {
  SensorSuiteParams s = noiseFree();
  s.down_camera.enabled = true;
  Simulator sim(airborne(1.5, s));
  Recorder rec;
  for (int i = 0; i < 1000; ++i) sim.step(hoverRotorSpeeds(sim.config().vehicle), &rec);
  ASSERT_EQ(rec.down.size(), 16u);  // k / 15 s for k = 0..15
  for (size_t k = 0; k < rec.down.size(); ++k) {
    // The first physics tick at or after k / 15 s.
    const Timestamp due = static_cast<Timestamp>(std::ceil(k * 1e9 / 15.0));
    EXPECT_GE(rec.down[k].t_ns, due);
    EXPECT_LT(rec.down[k].t_ns, due + fromMilliseconds(1));
  }
  EXPECT_EQ(rec.cam.size(), 14u);  // the stereo camera is unchanged
}

TEST(Simulator, SameSeedSameNoiseDifferentSeedDifferentNoise) {
  const auto run = [](std::uint64_t seed) {
    SimulatorConfig c = airborne(1.5, sensors());
    c.seed = seed;
    Simulator sim(c);
    Recorder rec;
    for (int i = 0; i < 500; ++i) sim.step(hoverRotorSpeeds(c.vehicle), &rec);
    return rec;
  };
  const Recorder a = run(7), b = run(7), c = run(8);
  ASSERT_EQ(a.imu.size(), b.imu.size());
  for (size_t i = 0; i < a.imu.size(); ++i) {
    EXPECT_EQ(a.imu[i].gyro_rad_s, b.imu[i].gyro_rad_s);
    EXPECT_EQ(a.imu[i].accel_m_s2, b.imu[i].accel_m_s2);
  }
  EXPECT_NE(a.imu[3].gyro_rad_s, c.imu[3].gyro_rad_s);
  EXPECT_EQ(a.range[5].range_m, b.range[5].range_m);
}

TEST(Simulator, WindGustPushesTheVehicle) {
  SimulatorConfig c = airborne(1.5, noiseFree());
  c.vehicle.linear_drag_N_s_m.setZero();
  c.wind.push_back({0.5, 0.2, Vec3(2.0, 0, 0)});
  Simulator sim(c);
  for (int i = 0; i < 1000; ++i) sim.step(hoverRotorSpeeds(c.vehicle), nullptr);
  EXPECT_NEAR(sim.truth().v_W_m_s.x(), 2.0 / c.vehicle.mass_kg * 0.2, 1e-3);
}

TEST(Simulator, RejectsRatesThatDoNotDivideThePhysicsClock) {
  SensorSuiteParams s = noiseFree();
  s.imu.rate_hz = 300.0;
  EXPECT_THROW(Simulator sim(airborne(1.5, s)), Error);
}
