// The simulated quad-rotor and its sensors against closed forms.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "imu_dead_reckoning.hpp"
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

// 10 s (or `steps` ticks) under a small truth-fed PD (attitude and height) tracking rocking
// references, so the vehicle stays in the air and really moves on every axis. Returns the truth
// at every tick (index = ms).
std::vector<TrueState> flyRocking(const SensorSuiteParams& s, int steps, Recorder* rec) {
  Simulator sim(airborne(1.5, s));
  std::vector<TrueState> truth{sim.truth()};
  const VehicleParams& vp = sim.config().vehicle;
  control::XConfigGeometry g;
  g.arm_length_m = vp.arm_length_m;
  g.thrust_coeff = vp.thrust_coeff;
  g.torque_coeff = vp.torque_coeff;
  g.min_rotor_speed_rad_s = vp.min_rotor_speed_rad_s;
  g.max_rotor_speed_rad_s = vp.max_rotor_speed_rad_s;
  const control::XMixer mixer(g);
  for (int i = 0; i < steps; ++i) {
    const double t = i * 1e-3;
    const TrueState& x = sim.truth();
    const Vec3 rpy = rollPitchYawFromRotation(x.T_W_B.rotationMatrix());
    const Vec3 ref(0.08 * std::sin(1.7 * t), 0.06 * std::sin(1.1 * t + 0.5),
                   0.5 * std::sin(0.3 * t));
    const Vec3 tau = vp.inertia_kg_m2.cwiseProduct(-36.0 * (rpy - ref) - 12.0 * x.omega_B_rad_s);
    const double thrust =
        vp.mass_kg * (9.81 + 4.0 * (1.5 + 0.3 * std::sin(0.8 * t) - x.T_W_B.translation().z()) -
                      4.0 * x.v_W_m_s.z());
    sim.step(mixer.mix(thrust, tau).rotor_speed_rad_s, rec);
    truth.push_back(sim.truth());
  }
  return truth;
}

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
  // 10 s of the rocking flight (flyRocking): the vehicle stays in the air and moves on every axis.
  Recorder rec;
  const std::vector<TrueState> truth = flyRocking(noiseFree(), 10000, &rec);
  std::vector<TrueState> truth_at_imu;  // every 5 ms, the samples' stamps
  double min_z = 10.0, max_tilt = 0.0;
  for (size_t k = 0; k < truth.size(); ++k) {
    if (k % 5 == 0) truth_at_imu.push_back(truth[k]);
    const Vec3 rpy = rollPitchYawFromRotation(truth[k].T_W_B.rotationMatrix());
    min_z = std::min(min_z, truth[k].T_W_B.translation().z());
    max_tilt = std::max({max_tilt, std::abs(rpy.x()), std::abs(rpy.y())});
  }
  EXPECT_GT(min_z, 0.5);
  EXPECT_GT(max_tilt, 2.0 * M_PI / 180.0);
  ASSERT_EQ(rec.imu.size(), 2000u);
  // Midpoint dead reckoning of the point samples 0..1999 (stamps 0..9.995 s) from the truth.
  const quadvio::test::DeadReckoned dr = quadvio::test::deadReckonMidpoint(
      rec.imu, 0, 1999,
      {truth_at_imu[0].T_W_B.quaternion(), truth_at_imu[0].v_W_m_s,
       truth_at_imu[0].T_W_B.translation()});
  const Quat q = dr.q_W_B;
  const Vec3 p = dr.p_W_m;
  const TrueState& end = truth_at_imu[1999];
  ASSERT_EQ(rec.imu[1999].t_ns, end.t_ns);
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

TEST(Simulator, ImuSamplesAtAnyRateFrom100To1000Hz) {
  // Point samples at stamps round(k 1e9 / rate): on the 1 ms ticks for 100, 250 and 1000 Hz,
  // between them (interpolated) for 150 and 300 Hz. Midpoint dead reckoning over 5 s of the
  // rocking flight: the error falls with the rate (second order) and stays small at 100 Hz.
  double prev_err = 1e9;
  for (const double rate : {100.0, 150.0, 250.0, 300.0, 1000.0}) {
    SensorSuiteParams s = noiseFree();
    s.imu.rate_hz = rate;
    Recorder rec;
    const std::vector<TrueState> truth = flyRocking(s, 5000, &rec);
    ASSERT_GT(rec.imu.size(), 10u);
    for (size_t k = 0; k < rec.imu.size(); ++k) {
      ASSERT_EQ(rec.imu[k].t_ns, static_cast<Timestamp>(std::llround(k * 1e9 / rate)));
    }
    // Samples stamped up to 4.999 s reach the sink (each one tick after its stamp).
    EXPECT_EQ(rec.imu.size(), static_cast<size_t>(std::floor(4.999 * rate)) + 1);
    // The last sample on a tick, so the truth is known there.
    size_t last = rec.imu.size() - 1;
    while (rec.imu[last].t_ns % fromMilliseconds(1) != 0) --last;
    const TrueState& end = truth[static_cast<size_t>(rec.imu[last].t_ns / fromMilliseconds(1))];
    ASSERT_EQ(end.t_ns, rec.imu[last].t_ns);
    const auto dr = quadvio::test::deadReckonMidpoint(
        rec.imu, 0, last,
        {truth[0].T_W_B.quaternion(), truth[0].v_W_m_s, truth[0].T_W_B.translation()});
    const double err = (dr.p_W_m - end.T_W_B.translation()).norm();
    const double rot = angularDistance(dr.q_W_B, end.T_W_B.quaternion()) * 180.0 / M_PI;
    std::printf(
        "[ figures  ] IMU at %.0f Hz, 5 s rocking flight: midpoint dead reckoning %.4f mm, "
        "%.6f deg\n",
        rate, err * 1e3, rot);
    EXPECT_LT(err, 2e-3);
    EXPECT_LT(rot, 0.01);
    if (rate == 100.0 || rate == 250.0 || rate == 1000.0) {  // on-tick rates: monotone in rate
      EXPECT_LT(err, prev_err);
      prev_err = err;
    }
  }
}

TEST(Simulator, ImuSaturatesAtItsRange) {
  ImuSimParams p = noiseFree().imu;
  p.gyro_range_rad_s = 2.0;
  p.accel_range_m_s2 = 20.0;
  ImuSimulator imu(p, 1);
  ImuTruth t;
  t.omega_B_rad_s = Vec3(3.0, -1.0, -5.0);
  t.specific_force_B_m_s2 = Vec3(0.0, 25.0, -30.0);
  const ImuSample s = imu.measure(t);
  EXPECT_EQ(s.gyro_rad_s, Vec3(2.0, -1.0, -2.0));
  EXPECT_EQ(s.accel_m_s2, Vec3(0.0, 20.0, -20.0));
  EXPECT_EQ(imu.saturatedSamples(), 1);
  t.omega_B_rad_s = Vec3(1.0, 1.0, 1.0);
  t.specific_force_B_m_s2 = Vec3(0.0, 0.0, 9.81);
  EXPECT_EQ(imu.measure(t).gyro_rad_s, t.omega_B_rad_s);
  EXPECT_EQ(imu.saturatedSamples(), 1);
  // The shipped sensor: the 3DM-GX3-25's +-300 deg/s and +-5 g.
  EXPECT_NEAR(sensors().imu.gyro_range_rad_s, 300.0 * M_PI / 180.0, 1e-12);
  EXPECT_NEAR(sensors().imu.accel_range_m_s2, 49.0, 1e-12);
}

TEST(Simulator, ImuLowPassDelaysARampByItsGroupDelay) {
  // A first-order filter at f_c: a ramp comes out late by 1 / (2 pi f_c) once settled, and a
  // step reaches 1 - 1/e after the same time.
  ImuSimParams p = noiseFree().imu;
  p.lowpass_bandwidth_hz = 50.0;
  p.rate_hz = 1000.0;
  const double tau = 1.0 / (2.0 * M_PI * 50.0);
  ImuSimulator ramp(p, 1);
  EXPECT_NEAR(ramp.groupDelayS(), tau, 1e-15);
  std::vector<ImuSample> out;
  for (int k = 0; k <= 200; ++k) {
    ImuTruth t;
    t.t_ns = fromMilliseconds(k);
    t.omega_B_rad_s = Vec3(2.0 * k * 1e-3, 0, 0);  // 2 rad/s^2
    for (const ImuSample& s : ramp.addTick(t)) out.push_back(s);
  }
  ASSERT_EQ(out.size(), 201u);
  const double lag_s = (2.0 * 0.2 - out.back().gyro_rad_s.x()) / 2.0;
  EXPECT_NEAR(lag_s, tau, 1e-3 * tau);  // exact for a ramp, up to the start transient e^-63
  ImuSimulator step(p, 1);
  std::vector<ImuSample> st;
  for (int k = 0; k <= 50; ++k) {
    ImuTruth t;
    t.t_ns = fromMilliseconds(k);
    t.specific_force_B_m_s2 = Vec3(0, 0, k == 0 ? 0.0 : 1.0);
    for (const ImuSample& s : step.addTick(t)) st.push_back(s);
  }
  // tau = 3.18 ms: at 3 ms below 1 - 1/e, at 4 ms above it (the step seen as a 1 ms ramp).
  EXPECT_LT(st[3].accel_m_s2.z(), 1.0 - std::exp(-1.0));
  EXPECT_GT(st[4].accel_m_s2.z(), 1.0 - std::exp(-1.0));
  ImuSimParams none = p;
  none.lowpass_bandwidth_hz = 0.0;
  EXPECT_EQ(ImuSimulator(none, 1).groupDelayS(), 0.0);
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
    ImuTruth still;
    still.specific_force_B_m_s2 = Vec3(0, 0, 9.81);
    Vec3 angle = Vec3::Zero(), vel = Vec3::Zero();
    for (int k = 0; k < n; ++k) {
      still.t_ns = fromSeconds(k * dt);
      const ImuSample s = imu.measure(still);
      angle += s.gyro_rad_s * dt;
      vel += (s.accel_m_s2 - Vec3(0, 0, 9.81)) * dt;
      walk.measure(still);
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
  ASSERT_EQ(rec.cam.size(), 14u);                         // 13 Hz: k / 13 s for k = 0..13
  EXPECT_EQ(rec.cam[1].t_ns, fromMilliseconds(77));       // first tick at or after 76.92 ms
  EXPECT_EQ(rec.imu[0].t_ns, 0);                          // a point sample at t = 0 ...
  EXPECT_EQ(rec.imu.back().t_ns, fromMilliseconds(995));  // ... sent one tick after its stamp
  EXPECT_TRUE(rec.down.empty());                          // the downward camera is off by default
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
  s.attitude.rate_hz = 300.0;
  EXPECT_THROW(Simulator sim(airborne(1.5, s)), Error);
  SensorSuiteParams fast = noiseFree();
  fast.imu.rate_hz = 2000.0;  // the IMU may take any rate, but not above the physics ticks
  EXPECT_THROW(Simulator sim(airborne(1.5, fast)), Error);
}
