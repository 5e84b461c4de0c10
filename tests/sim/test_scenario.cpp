#include <gtest/gtest.h>

#include "quadvio/core/error.hpp"
#include "quadvio/sim/scenario.hpp"
#include "test_util.hpp"

using namespace quadvio;
using namespace quadvio::sim;

TEST(Scenario, ShippedScenariosLoad) {
  for (const char* name : {"hover", "square", "altitude_sweep", "takeoff_land"}) {
    const Scenario s =
        loadScenario(std::string(QUADVIO_SOURCE_DIR) + "/config/scenarios/" + name + ".yaml");
    EXPECT_EQ(s.name, name);
    EXPECT_GT(s.duration_s, 10.0);
    EXPECT_EQ(s.setpoints.front().t_s, 0.0);
    EXPECT_NEAR(s.vehicle.mass_kg, 1.35, 1e-12);
    EXPECT_NE(s.sensors.camera.rig_file.find("config/rigs/book_uEye_stereo.yaml"),
              std::string::npos);
  }
  const Scenario sq =
      loadScenario(std::string(QUADVIO_SOURCE_DIR) + "/config/scenarios/square.yaml");
  EXPECT_TRUE(sq.setpointAt(20.0).p_W_m.isApprox(Vec3(1.5, -3.0, 0.5)));
  EXPECT_TRUE(sq.setpointAt(0.0).p_W_m.isApprox(Vec3(0.0, 0.0, 0.5)));
  const SimulatorConfig c = sq.simulatorConfig(9);
  EXPECT_EQ(c.seed, 9u);
  EXPECT_NEAR(c.initial_T_W_B.translation().z(), sq.vehicle.collision_half_extents_m.z(), 1e-12);
}

TEST(Scenario, ShippedReplayScenarioNamesTheV1_02GroundTruth) {
  QUADVIO_REQUIRE_DATA(quadvio::test::imuGtDataset());
  const Scenario s =
      loadScenario(std::string(QUADVIO_SOURCE_DIR) + "/config/scenarios/replay_v1_02.yaml");
  EXPECT_EQ(s.name, "replay_v1_02");
  EXPECT_EQ(s.kind, "replay");
  EXPECT_NE(s.trajectory_file.find("euroc_v1_02_imu_gt/mav0/state_groundtruth_estimate0/data.csv"),
            std::string::npos);
  EXPECT_EQ(s.duration_s, 40.0);
  EXPECT_TRUE(s.start_at_origin);
  // T_Btraj_B is a rotation: level body in the MAV's IMU frame.
  EXPECT_LT(
      (s.T_Btraj_B.rotationMatrix() * s.T_Btraj_B.rotationMatrix().transpose() - Mat3::Identity())
          .norm(),
      1e-6);
}

TEST(Scenario, BadFilesNameTheKey) {
  const auto dir = quadvio::test::scratchDir("scn");
  const std::string text =
      quadvio::test::readFile(std::string(QUADVIO_SOURCE_DIR) + "/config/scenarios/square.yaml");
  const auto expectError = [&](const std::string& from, const std::string& to,
                               const std::string& needle) {
    std::string t = text;
    t.replace(t.find(from), from.size(), to);
    // Keep the relative vehicle/sensor paths valid from the scratch folder.
    for (const char* key : {"../vehicles/", "../sensors/"}) {
      const size_t p = t.find(key);
      t.replace(p, 3, std::string(QUADVIO_SOURCE_DIR) + "/config/");
    }
    quadvio::test::writeFile(dir / "s.yaml", t);
    try {
      loadScenario((dir / "s.yaml").string());
      ADD_FAILURE() << "no error for " << to;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expectError("duration_s: 50", "duration_s: -5", "'duration_s'");
  expectError("{t_s: 18.0,", "{t_s: 5.0,", "setpoints[2].t_s': set-point times must increase");
  expectError("yaw_deg: 0.0}\n  - {t_s: 8.0", "yaw: 0.0}\n  - {t_s: 8.0", "setpoints[0].yaw");
  expectError("kind: closed_loop", "kind: teleport", "one of closed_loop");
  expectError("wind: []", "wind: [{start_s: 1, duration_s: 1, force_N: [1, 2]}]",
              "expected 3 numbers");
}
