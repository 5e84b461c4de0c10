// The "Done when" checks on the shipped scenarios themselves, flown in the Bullet world
// with truth feedback by the book's nested-saturation controller (the `quadvio sim` default).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "imu_dead_reckoning.hpp"
#include "quadvio/control/flight_controller.hpp"
#include "quadvio/sim/scenario.hpp"
#include "quadvio/sim/scene.hpp"
#include "quadvio/sim/simulator.hpp"
#include "test_util.hpp"
#include "truth_estimate.hpp"

using namespace quadvio;
using namespace quadvio::sim;

namespace {

const std::string kConfig = std::string(QUADVIO_SOURCE_DIR) + "/config";

struct Recorder : SensorSink {
  control::AttitudeState att;
  bool have_att = false;
  std::vector<ImuSample> imu;
  void onAttitude(const AttitudeSample& s) override {
    att = {s.t_ns, s.q_W_B, s.omega_B_rad_s};
    have_att = true;
  }
  void onImu(const ImuSample& s) override { imu.push_back(s); }
};

struct Flight {
  std::vector<TrueState> truth;  ///< every 5 ms (the IMU's interval starts)
  std::vector<ImuSample> imu;
  std::vector<double> thrust_N;  ///< commanded, every physics step
  std::vector<double> z_m;       ///< every physics step
  bool crashed = false;
};

/// Flies `scenario` for `duration_s` as the closed loop does (scene collision boxes, truth fed to
/// the controller at every step, the scenario's set-points), optionally without sensor noise.
Flight fly(const Scenario& scenario, double duration_s, bool noise_free) {
  SimulatorConfig c = scenario.simulatorConfig(scenario.seed);
  if (noise_free) {
    c.sensors.imu.noise = ImuNoiseParams{};
    c.sensors.imu.initial_bias_gyro_rad_s.setZero();
    c.sensors.imu.initial_bias_accel_m_s2.setZero();
  }
  const Scene scene = makeIndoorRoom(SceneOptions{});
  for (const SceneBox& b : scene.collisionBoxes())
    c.scene_boxes.push_back({b.T_W_box, b.half_extents_m});
  Simulator sim(c);
  control::FlightController ctl(
      control::loadFlightControllerConfig(kConfig + "/controllers/nested_saturation.yaml"),
      c.vehicle);
  Recorder rec;
  Flight f;
  f.truth.push_back(sim.truth());
  sim::RotorSpeeds cmd = sim.rotorSpeeds();
  while (sim.now() < fromSeconds(duration_s)) {
    if (rec.have_att) {
      const StateEstimate e = test::truthEstimate(sim.truth(), sim.now());
      const ScenarioSetpoint& sp = scenario.setpointAt(toSeconds(sim.now()));
      const control::FlightCommand u =
          ctl.update(sim.now(), e, rec.att, control::PositionSetpoint{sp.p_W_m, sp.yaw_rad});
      cmd = u.rotor_speed_rad_s;
      f.thrust_N.push_back(u.thrust_N);
    }
    sim.step(cmd, &rec);
    f.z_m.push_back(sim.truth().T_W_B.translation().z());
    if (sim.now() % fromMilliseconds(5) == 0) f.truth.push_back(sim.truth());
  }
  f.imu = std::move(rec.imu);
  f.crashed = sim.crashed();
  return f;
}

}  // namespace

TEST(ScenarioFlights, NoiseFreeImuReproducesTheSquareFlightOver10s) {
  const Scenario sq = loadScenario(kConfig + "/scenarios/square.yaml");
  const Flight f = fly(sq, 20.0, true);
  ASSERT_FALSE(f.crashed);
  ASSERT_EQ(f.imu.size(), 4000u);
  // Two 10 s windows: take-off to 0.5 m (0-10 s, with the floor contact) and the first leg,
  // 1.5 m forward (8-18 s). Midpoint dead reckoning of the point samples from the true state at
  // the window's start (imu_dead_reckoning.hpp).
  for (const double start_s : {0.0, 8.0}) {
    const size_t k0 = static_cast<size_t>(std::lround(start_s / 0.005));
    const TrueState& s0 = f.truth[k0];
    ASSERT_EQ(f.imu[k0].t_ns, s0.t_ns);
    ASSERT_EQ(f.imu[k0 + 2000 - 1].t_ns + fromMilliseconds(5), f.truth[k0 + 2000].t_ns);
    // The last sample of the window is at k0 + 2000 - 1; the state at k0 + 2000 needs sample
    // k0 + 2000, stamped at the window's end (emitted one tick later, still inside the flight).
    ASSERT_GT(f.imu.size(), k0 + 2000);
    const quadvio::test::DeadReckoned end = quadvio::test::deadReckonMidpoint(
        f.imu, k0, k0 + 2000, {s0.T_W_B.quaternion(), s0.v_W_m_s, s0.T_W_B.translation()});
    const Quat q = end.q_W_B;
    const Vec3 p = end.p_W_m;
    const TrueState& s1 = f.truth[k0 + 2000];
    const double moved = (s1.T_W_B.translation() - s0.T_W_B.translation()).norm();
    const double dp = (p - s1.T_W_B.translation()).norm();
    const double dq = angularDistance(q, s1.T_W_B.quaternion()) * 180.0 / M_PI;
    std::printf(
        "[ figures  ] square, %.0f-%.0f s (moved %.2f m): IMU dead reckoning %.3f mm, %.5f deg\n",
        start_s, start_s + 10, moved, dp * 1e3, dq);
    EXPECT_GT(moved, 0.4);
    // At lift-off (0-10 s) the floor's contact force ends inside one sample interval, a jump
    // of the specific force the midpoint rule cannot follow (as on a real IMU): 3 mm there.
    EXPECT_LT(dp, start_s == 0.0 ? 3e-3 : 1e-3);
    EXPECT_LT(dq, 0.01);
  }
}

TEST(ScenarioFlights, HoverThrustIsTheWeightAndHeightHolds) {
  const Scenario hover = loadScenario(kConfig + "/scenarios/hover.yaml");
  const double weight_N = hover.vehicle.mass_kg * 9.81;
  // Still air (turbulence off): the commanded thrust settles at m g.
  Scenario still = hover;
  still.turbulence_force_std_N.setZero();
  const Scenario* const runs[] = {&still, &hover};
  for (const Scenario* s : runs) {
    const Flight f = fly(*s, 40.0, false);
    ASSERT_FALSE(f.crashed);
    // 15-40 s: after the take-off transient.
    double thrust = 0, z = 0, zz = 0;
    int n = 0;
    for (size_t k = 15000; k < f.z_m.size(); ++k) {
      thrust += f.thrust_N[k - 1];
      z += f.z_m[k];
      zz += f.z_m[k] * f.z_m[k];
      ++n;
    }
    thrust /= n;
    z /= n;
    const double z_std = std::sqrt(std::max(0.0, zz / n - z * z));
    const bool turbulent = s->turbulence_force_std_N.maxCoeff() > 0;
    std::printf(
        "[ figures  ] hover%s, truth feedback, 15-40 s: mean thrust %.4f N = m g %+.3f %%, z %.4f "
        "+- %.4f m\n",
        turbulent ? " (turbulence)" : " (still air)", thrust,
        100.0 * (thrust - weight_N) / weight_N, z, z_std);
    EXPECT_NEAR(thrust, weight_N, 0.005 * weight_N);
    EXPECT_NEAR(z, 1.5, 0.02);
    EXPECT_LT(z_std, 0.02);
  }
}
