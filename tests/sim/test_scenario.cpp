#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/sim/replay_track.hpp"
#include "quadvio/sim/scenario.hpp"
#include "quadvio/sim/simulator.hpp"
#include "quadvio/sim/trajectory_spline.hpp"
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
    const std::string msg =
        test::errorOf<ConfigError>([&] { loadScenario((dir / "s.yaml").string()); });
    EXPECT_NE(msg.find(needle), std::string::npos) << "for " << to << ": " << msg;
  };
  expectError("duration_s: 50", "duration_s: -5", "'duration_s'");
  expectError("{t_s: 18.0,", "{t_s: 5.0,", "setpoints[2].t_s': set-point times must increase");
  expectError("yaw_deg: 0.0}\n  - {t_s: 8.0", "yaw: 0.0}\n  - {t_s: 8.0", "setpoints[0].yaw");
  expectError("kind: closed_loop", "kind: teleport", "one of closed_loop");
  expectError("wind: []", "wind: [{start_s: 1, duration_s: 1, force_N: [1, 2]}]",
              "expected 3 numbers");
}

// ---- scenes from the scenario, replays from positions only (issue 15, items 4 and 5) ----

namespace {

std::string configDir() {
  return std::string(QUADVIO_SOURCE_DIR) + "/config/";
}

/// A replay scenario naming `track` (absolute), with extra lines appended.
std::string replayScenario(const std::string& track, const std::string& extra) {
  return "name: r\nkind: replay\nduration_s: 30\nseed: 1\nvehicle: " + configDir() +
         "vehicles/x_flyer.yaml\nsensors: " + configDir() +
         "sensors/book.yaml\ntrajectory: " + track +
         "\nknot_spacing_s: 0.05\nstart_at_origin: false\n" + extra;
}

const std::string kFlatYaw = "attitude: flatness\nyaw: {rule: constant, yaw_deg: 0}\n";

// A circle of radius r at angular rate w, with a vertical wave: p, v, a in closed form.
struct Circle {
  double r = 2.0, w = 0.8, z0 = 1.5, dz = 0.3;
  Vec3 p(double t) const {
    // Centred at (0, -1.5) so that it stays inside the default room.
    return Vec3(r * std::cos(w * t), r * std::sin(w * t) - 1.5, z0 + dz * std::sin(2 * w * t));
  }
  Vec3 v(double t) const {
    return Vec3(-r * w * std::sin(w * t), r * w * std::cos(w * t),
                2 * w * dz * std::cos(2 * w * t));
  }
  Vec3 a(double t) const {
    return Vec3(-r * w * w * std::cos(w * t), -r * w * w * std::sin(w * t),
                -4 * w * w * dz * std::sin(2 * w * t));
  }
};

/// t,x,y,z CSV of the circle at `rate_hz` for `span_s`, with optional position noise.
void writeCircle(const std::filesystem::path& file, double rate_hz, double span_s,
                 double noise_m = 0.0, std::uint32_t seed = 3) {
  const Circle c;
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::string text = "t,x,y,z\n";
  char line[128];
  for (int i = 0; i <= static_cast<int>(span_s * rate_hz); ++i) {
    const double t = i / rate_hz;
    const Vec3 p = c.p(t) + noise_m * Vec3(n(rng), n(rng), n(rng));
    std::snprintf(line, sizeof line, "%.6f,%.9f,%.9f,%.9f\n", t, p.x(), p.y(), p.z());
    text += line;
  }
  quadvio::test::writeFile(file, text);
}

/// Largest roll/pitch difference (rad) between the spline and the closed-form flatness attitude
/// of the circle with yaw `yaw(t)`, over [1 s, span - 1 s] at 7 ms steps (between the knots).
template <typename Yaw>
double worstTilt(const TrajectorySpline& sp, double span_s, Yaw yaw, double* worst_yaw = nullptr) {
  const Circle c;
  double worst = 0.0, wy = 0.0;
  for (double t = 1.0; t < span_s - 1.0; t += 0.007) {
    const Timestamp ts = sp.startNs() + fromSeconds(t);
    const Vec3 rpy = rollPitchYawFromRotation(sp.pose(ts).rotationMatrix());
    const Vec3 ref = rollPitchYawFromRotation(flatnessRotation(c.a(t), yaw(t)));
    worst = std::max({worst, std::abs(rpy.x() - ref.x()), std::abs(rpy.y() - ref.y())});
    wy = std::max(wy,
                  std::abs(std::atan2(std::sin(rpy.z() - ref.z()), std::cos(rpy.z() - ref.z()))));
  }
  if (worst_yaw) *worst_yaw = wy;
  return worst;
}

}  // namespace

TEST(Scenario, WithoutASceneSectionTheDefaultRoom) {
  for (const char* name : {"hover", "square", "altitude_sweep", "takeoff_land"}) {
    const Scenario s = loadScenario(configDir() + "scenarios/" + name + ".yaml");
    EXPECT_TRUE(s.scene_file.empty()) << name;
    const SceneOptions d;
    EXPECT_EQ(s.scene.room_min_W, d.room_min_W);
    EXPECT_EQ(s.scene.room_max_W, d.room_max_W);
    EXPECT_EQ(s.scene.num_boxes, d.num_boxes);
    EXPECT_EQ(s.scene.seed, d.seed);
    EXPECT_TRUE(s.scene.fixed_boxes.empty());
  }
}

TEST(Scenario, HallLoopFliesFortyMetresThroughTheHall) {
  const Scenario s = loadScenario(configDir() + "scenarios/hall_loop.yaml");
  EXPECT_NE(s.scene_file.find("config/scenes/hall.yaml"), std::string::npos);
  const Vec3 size = s.scene.room_max_W - s.scene.room_min_W;
  EXPECT_NEAR(size.x(), 30.0, 1e-12);
  EXPECT_NEAR(size.y(), 20.0, 1e-12);
  EXPECT_NEAR(size.z(), 8.0, 1e-12);
  EXPECT_GE(s.duration_s, 60.0);
  double path_m = 0.0;
  for (size_t i = 1; i < s.setpoints.size(); ++i) {
    path_m += (s.setpoints[i].p_W_m - s.setpoints[i - 1].p_W_m).norm();
  }
  std::printf("[ figures  ] hall_loop: %.1f m between %zu set-points over %.0f s\n", path_m,
              s.setpoints.size(), s.duration_s);
  EXPECT_GE(path_m, 40.0);
  // The straight lines between set-points keep 0.8 m from every box (pillars, clutter), and the
  // Bullet world gets the pillars and the hall's slabs.
  const Scene scene = makeIndoorRoom(s.scene);
  ASSERT_GE(scene.boxes().size(), 9u + 40u);
  double closest = 1e9;
  for (size_t i = 1; i < s.setpoints.size(); ++i) {
    for (double f = 0.0; f <= 1.0; f += 0.02) {
      const Vec3 p = (1 - f) * s.setpoints[i - 1].p_W_m + f * s.setpoints[i].p_W_m;
      for (const SceneBox& b : scene.boxes()) {
        const Vec3 q = b.T_W_box.inverse() * p;
        const Vec3 out = (q.cwiseAbs() - b.half_extents_m).cwiseMax(0.0);
        closest = std::min(closest, out.norm());
      }
    }
  }
  EXPECT_GT(closest, 0.8);
  const auto boxes = scene.collisionBoxes();
  EXPECT_EQ(boxes.size(), scene.boxes().size() + 6);
  int pillars = 0;
  for (const auto& b : boxes) pillars += b.name.rfind("pillar", 0) == 0 ? 1 : 0;
  EXPECT_EQ(pillars, 9);
}

// Issue 19's scenarios: the road scene, the road_following plan, its strict keys.
TEST(Scenario, RoadScenariosCarryTheirPlan) {
  const Scenario f = loadScenario(configDir() + "scenarios/road_follow.yaml");
  ASSERT_TRUE(f.road_following.enabled);
  EXPECT_EQ(f.road_following.engage_s, 8.0);
  EXPECT_EQ(f.road_following.forwardFlowAt(5.0), 0.0);
  EXPECT_EQ(f.road_following.forwardFlowAt(10.0), 0.0);
  EXPECT_EQ(f.road_following.forwardFlowAt(20.0), 120.0);
  EXPECT_NE(f.road_following.controller_file.find("config/controllers/road.yaml"),
            std::string::npos);
  EXPECT_TRUE(f.scene.road);
  EXPECT_GE(f.scene.road_pattern.length_m, 15.0);
  const Scenario h = loadScenario(configDir() + "scenarios/road_hover.yaml");
  EXPECT_EQ(h.road_following.forwardFlowAt(30.0), 0.0);
  const Scenario plain = loadScenario(configDir() + "scenarios/hover.yaml");
  EXPECT_FALSE(plain.road_following.enabled);
  // Strict keys, and the dark patch's scene option.
  const auto dir = quadvio::test::scratchDir("scn_road");
  std::string text = quadvio::test::readFile(configDir() + "scenarios/road_hover.yaml");
  for (const char* key : {"../vehicles/", "../sensors/", "../scenes/", "../controllers/"}) {
    const size_t p = text.find(key);
    text.replace(p, 3, configDir());
  }
  quadvio::test::writeFile(dir / "ok.yaml", text);
  EXPECT_NO_THROW(loadScenario((dir / "ok.yaml").string()));
  std::string bad = text;
  bad.replace(bad.find("settle_s"), 8, "settle_x");
  quadvio::test::writeFile(dir / "bad.yaml", bad);
  const std::string m = test::errorOf<Error>([&] { loadScenario((dir / "bad.yaml").string()); });
  EXPECT_NE(m.find("settle_x"), std::string::npos) << m;
  const SceneOptions dark = readSceneOptions(ConfigNode::fromString(
      "road: {enabled: true, dark_patch: {enabled: true, along_m: [3.0, 4.5]}}", "t.yaml"));
  EXPECT_TRUE(dark.road_pattern.dark_patch);
  EXPECT_EQ(dark.road_pattern.dark_patch_v_m, Eigen::Vector2d(3.0, 4.5));
  EXPECT_THROW(readSceneOptions(ConfigNode::fromString(
                   "road: {enabled: true, dark_patch: {enabled: true, along_m: [3.0, 2.0]}}", "t")),
               ConfigError);
}

TEST(Scenario, SceneSectionKeysAreStrict) {
  const auto dir = quadvio::test::scratchDir("scn_scene");
  const std::string text = quadvio::test::readFile(configDir() + "scenarios/square.yaml");
  const auto load = [&](const std::string& scene) {
    std::string t = text;
    for (const char* key : {"../vehicles/", "../sensors/"}) {
      const size_t p = t.find(key);
      t.replace(p, 3, configDir());
    }
    quadvio::test::writeFile(dir / "s.yaml", t + scene);
    return loadScenario((dir / "s.yaml").string());
  };
  // Inline: a larger room, a pad and two boxes by hand.
  const Scenario ok = load(
      "scene:\n  room: {min_m: [-4, -6, 0], max_m: [6, 2, 4]}\n  landing_pad: {enabled: true, "
      "centre_m: [1, -1]}\n  boxes:\n    - {name: a, centre_m: [4, 1], size_m: [0.5, 0.5, 1]}\n"
      "  random_boxes: {count: 3}\n");
  EXPECT_EQ(ok.scene.room_min_W, Vec3(-4, -6, 0));
  EXPECT_TRUE(ok.scene.landing_pad);
  EXPECT_EQ(ok.scene.landing_pad_centre_W, Eigen::Vector2d(1, -1));
  ASSERT_EQ(ok.scene.fixed_boxes.size(), 1u);
  EXPECT_EQ(ok.scene.num_boxes, 3);
  const Scene scene = makeIndoorRoom(ok.scene);
  EXPECT_EQ(scene.boxes().size(), 4u);
  EXPECT_EQ(scene.boxes().front().name, "a");
  EXPECT_TRUE(scene.landingPad().has_value());
  // Unknown keys, at any depth, name file, line and key.
  std::string m = test::errorOf<Error>([&] { load("scene:\n  colour: red\n"); });
  EXPECT_NE(m.find("s.yaml:"), std::string::npos) << m;
  EXPECT_NE(m.find("'scene.colour'"), std::string::npos) << m;
  m = test::errorOf<Error>(
      [&] { load("scene:\n  room: {min_m: [0, 0, 0], size_m: [1, 1, 1]}\n"); });
  EXPECT_NE(m.find("'scene.room.size_m'"), std::string::npos) << m;
  m = test::errorOf<Error>(
      [&] { load("scene:\n  boxes:\n    - {name: a, centre_m: [1, 1], size_m: [1, 1]}\n"); });
  EXPECT_NE(m.find("'scene.boxes[0].size_m'"), std::string::npos) << m;
  m = test::errorOf<Error>([&] { load("scene: no_such_scene.yaml\n"); });
  EXPECT_NE(m.find("no_such_scene.yaml"), std::string::npos) << m;
  // A set-point outside the room.
  m = test::errorOf<Error>([&] {
    load("scene:\n  room: {min_m: [-1, -1, 0], max_m: [1, 1, 3]}\n  random_boxes: {count: 0}\n");
  });
  EXPECT_NE(m.find("setpoints[1].position_m"), std::string::npos) << m;
  EXPECT_NE(m.find("outside the scene's room"), std::string::npos) << m;
}

TEST(ReplayTrack, ReadsTumEurocAndPlainPositions) {
  const auto dir = quadvio::test::scratchDir("track_formats");
  quadvio::test::writeFile(dir / "a.tum",
                           "# t x y z qx qy qz qw\n0.0 1 2 3 0 0 0 1\n0.5 1.5 2 3 0 0 0.6 0.8\n"
                           "1.0 2 2 3 0 0 0 1\n1.5 2.5 2 3 0 0 0 1\n");
  quadvio::test::writeFile(dir / "a.csv",
                           "#timestamp [ns],x,y,z,qw,qx,qy,qz\n0,1,2,3,1,0,0,0\n"
                           "500000000,1.5,2,3,0.8,0,0,0.6\n1000000000,2,2,3,1,0,0,0\n"
                           "1500000000,2.5,2,3,1,0,0,0\n");
  quadvio::test::writeFile(dir / "a.txyz", "t,x,y,z\n0,1,2,3\n0.5,1.5,2,3\n1,2,2,3\n1.5,2.5,2,3\n");
  quadvio::test::writeFile(dir / "b.txyz", "0 1 2 3\n0.5 1.5 2 3\n1.0 2 2 3\n1.5 2.5 2 3\n");
  const Track tum = readTrack((dir / "a.tum").string());
  const Track eu = readTrack((dir / "a.csv").string());
  const Track txyz = readTrack((dir / "a.txyz").string());
  const Track blank = readTrack((dir / "b.txyz").string());
  EXPECT_EQ(tum.format, "tum");
  EXPECT_EQ(eu.format, "euroc");
  EXPECT_EQ(txyz.format, "txyz");
  EXPECT_EQ(blank.format, "txyz");
  EXPECT_TRUE(tum.has_orientation && eu.has_orientation);
  EXPECT_FALSE(txyz.has_orientation || blank.has_orientation);
  for (const Track* t : {&eu, &txyz, &blank}) {
    ASSERT_EQ(t->poses.size(), 4u);
    for (size_t i = 0; i < 4; ++i) {
      EXPECT_EQ(t->poses[i].t_ns, tum.poses[i].t_ns);
      EXPECT_EQ(t->poses[i].T_W_B.translation(), tum.poses[i].T_W_B.translation());
    }
  }
  EXPECT_EQ(txyz.lines, (std::vector<int>{2, 3, 4, 5}));
  EXPECT_LT(angularDistance(eu.poses[1].T_W_B.quaternion(), tum.poses[1].T_W_B.quaternion()),
            1e-12);
  EXPECT_NEAR(rollPitchYawFromRotation(tum.poses[1].T_W_B.rotationMatrix()).z(),
              2 * std::atan2(0.6, 0.8), 1e-12);
  // The real ground truth reads as the core's EuRoC reader reads it, bit for bit.
  const std::string gt =
      quadvio::test::imuGtDataset() + "/mav0/state_groundtruth_estimate0/data.csv";
  if (std::filesystem::exists(gt)) {
    const Track v = readTrack(gt);
    const auto ref = readGroundTruthCsv(gt);
    ASSERT_EQ(v.poses.size(), ref.size());
    for (size_t i = 0; i < ref.size(); ++i) {
      ASSERT_EQ(v.poses[i].t_ns, ref[i].t_ns);
      ASSERT_EQ(v.poses[i].T_W_B.translation(), ref[i].T_W_B.translation());
      ASSERT_EQ(v.poses[i].T_W_B.quaternion().coeffs(), ref[i].T_W_B.quaternion().coeffs());
    }
  }
}

TEST(ReplayTrack, BadTracksNameFileAndLine) {
  const auto dir = quadvio::test::scratchDir("track_bad");
  const auto expectError = [&](const std::string& name, const std::string& text,
                               const std::vector<std::string>& needles) {
    quadvio::test::writeFile(dir / name, text);
    const std::string m = test::errorOf<Error>([&] { readTrack((dir / name).string()); });
    for (const auto& n : needles) EXPECT_NE(m.find(n), std::string::npos) << m;
  };
  expectError("three.csv", "t,x,y,z\n0,0,0,0\n1,0,0,0\n2,0,0,0\n",
              {"three.csv", "3 poses", "at least 4"});
  expectError("back.csv", "0,0,0,0\n1,0,0,0\n3,0,0,0\n2,0,0,0\n4,0,0,0\n",
              {"back.csv:4:", "does not increase", "line 3"});
  expectError("same.tum", "0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n",
              {"same.tum:3:", "does not increase"});
  expectError("cols.csv", "0,0,0,0\n1,0,0\n", {"cols.csv:2:", "expected 4 columns"});
  expectError("five.tum", "0 0 0 0 0\n", {"five.tum:1:", "expected 8 columns"});
  expectError("nan.csv", "0,0,0,0\n1,0,nan,0\n", {"nan.csv:2:", "column 3"});
  expectError("quat.tum", "0 0 0 0 0 0 0 2\n", {"quat.tum:1:", "not unit"});
  expectError("empty.csv", "# nothing\n", {"empty.csv", "no poses"});
  // Through a scenario: the error names the scenario's key and the track's line.
  quadvio::test::writeFile(dir / "back.yaml",
                           replayScenario((dir / "back.csv").string(), kFlatYaw));
  const std::string m = test::errorOf<Error>([&] { loadScenario((dir / "back.yaml").string()); });
  EXPECT_NE(m.find("back.yaml:"), std::string::npos) << m;
  EXPECT_NE(m.find("'trajectory'"), std::string::npos) << m;
  EXPECT_NE(m.find("back.csv:4:"), std::string::npos) << m;
}

TEST(ReplayTrack, AReplayLeavingItsSceneNamesTheFirstPoseOutside) {
  const auto dir = quadvio::test::scratchDir("track_leaves");
  // Along +x at 1 m/s from x = 0: the default room ends at x = 5, so the pose at t = 5.5 s (line
  // 13 of the file, pose 11) is the first outside.
  std::string text = "t,x,y,z\n";
  for (int i = 0; i <= 20; ++i)
    text += std::to_string(0.5 * i) + "," + std::to_string(0.5 * i) + ",0,1\n";
  quadvio::test::writeFile(dir / "long.csv", text);
  quadvio::test::writeFile(dir / "long.yaml",
                           replayScenario((dir / "long.csv").string(), kFlatYaw));
  const std::string m = test::errorOf<Error>([&] { loadScenario((dir / "long.yaml").string()); });
  for (const char* n : {"long.yaml", "leaves its scene", "pose 11 ", "long.csv:13", "t = 5.500 s",
                        "default room"}) {
    EXPECT_NE(m.find(n), std::string::npos) << n << " in: " << m;
  }
  // In a room large enough it loads; with a shorter duration too (only the replayed part counts).
  quadvio::test::writeFile(
      dir / "big.yaml",
      replayScenario((dir / "long.csv").string(),
                     kFlatYaw + "scene: {room: {min_m: [-3, -3, 0], max_m: [12, 3, 3]}}\n"));
  EXPECT_NO_THROW(loadScenario((dir / "big.yaml").string()));
  std::string shorter = replayScenario((dir / "long.csv").string(), kFlatYaw);
  shorter.replace(shorter.find("duration_s: 30"), 14, "duration_s: 5");
  quadvio::test::writeFile(dir / "short.yaml", shorter);
  EXPECT_NO_THROW(loadScenario((dir / "short.yaml").string()));
}

TEST(Flatness, RotationHasThrustAlongZAndTheGivenYaw) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  for (int i = 0; i < 50; ++i) {
    const double roll = u(rng), pitch = u(rng), yaw = 5 * u(rng), f = 9.81 * (1.0 + u(rng));
    const Mat3 R = rotationFromRollPitchYaw(roll, pitch, yaw);
    const Vec3 a_W = f * R.col(2) - Vec3(0, 0, 9.81);  // m a = R f e3 + m g
    const Mat3 R_hat = flatnessRotation(a_W, yaw);
    EXPECT_LT((R_hat - R).norm(), 1e-12) << i;
  }
  EXPECT_THROW(flatnessRotation(Vec3(0, 0, -9.81), 0.0), Error);  // free fall
}

TEST(Flatness, PositionsOnlyTrackRecoversRollAndPitch) {
  // The circle's positions at 100 Hz, no orientation: flatness gives its attitude.
  const auto dir = quadvio::test::scratchDir("flat");
  writeCircle(dir / "circle.csv", 100.0, 20.0);
  const Circle c;
  const auto load = [&](const std::string& yaw) {
    quadvio::test::writeFile(
        dir / "c.yaml",
        replayScenario((dir / "circle.csv").string(), "attitude: flatness\nyaw: " + yaw + "\n"));
    const Scenario s = loadScenario((dir / "c.yaml").string());
    return TrajectorySpline(replayPoses(s), s.knot_spacing_s);
  };
  double yaw_err = 0.0;
  const TrajectorySpline constant = load("{rule: constant, yaw_deg: 30}");
  const double tilt_c = worstTilt(
      constant, 20.0, [](double) { return 30.0 * M_PI / 180.0; }, &yaw_err);
  std::printf(
      "[ figures  ] flatness, circle 2 m at 0.8 rad/s (tilt %.1f deg): roll/pitch error "
      "max %.4f deg, yaw %.4f deg\n",
      std::atan(c.r * c.w * c.w / 9.81) * 180 / M_PI, tilt_c * 180 / M_PI, yaw_err * 180 / M_PI);
  EXPECT_LT(tilt_c, 0.1 * M_PI / 180.0);
  EXPECT_LT(yaw_err, 1e-3);
  // Along the velocity: the circle's heading is w t + 90 deg.
  const TrajectorySpline vel =
      load("{rule: velocity, yaw_deg: 90, min_speed_m_s: 0.2, max_rate_deg_s: 90}");
  const double tilt_v = worstTilt(
      vel, 20.0, [&](double t) { return c.w * t + M_PI / 2; }, &yaw_err);
  EXPECT_LT(tilt_v, 0.1 * M_PI / 180.0);
  EXPECT_LT(yaw_err, 0.2 * M_PI / 180.0);
  const TrajectorySpline sine =
      load("{rule: sinusoid, yaw_deg: 10, amplitude_deg: 40, period_s: 8}");
  const double tilt_s = worstTilt(
      sine, 20.0,
      [](double t) { return (10.0 + 40.0 * std::sin(2 * M_PI * t / 8.0)) * M_PI / 180; }, &yaw_err);
  EXPECT_LT(tilt_s, 0.1 * M_PI / 180.0);
  EXPECT_LT(yaw_err, 0.1 * M_PI / 180.0);
  // Physically consistent: the replayed specific force in B is along z_B.
  double worst_side = 0.0;
  for (double t = 1.0; t < 19.0; t += 0.013) {
    const Timestamp ts = constant.startNs() + fromSeconds(t);
    const Vec3 f_B = constant.pose(ts).rotationMatrix().transpose() *
                     (constant.accelerationW(ts) + Vec3(0, 0, 9.81));
    worst_side = std::max(worst_side, f_B.head<2>().norm() / f_B.z());
  }
  EXPECT_LT(worst_side, 2e-3);
  // Without flatness a positions-only track is an error naming the key.
  quadvio::test::writeFile(dir / "t.yaml",
                           replayScenario((dir / "circle.csv").string(),
                                          "T_Btraj_B: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n"));
  const std::string m = test::errorOf<Error>([&] { loadScenario((dir / "t.yaml").string()); });
  EXPECT_NE(m.find("'attitude'"), std::string::npos) << m;
  EXPECT_NE(m.find("positions only"), std::string::npos) << m;
}

TEST(Flatness, SmoothingTamesNoisyPositions) {
  const auto dir = quadvio::test::scratchDir("flat_noisy");
  writeCircle(dir / "noisy.csv", 200.0, 20.0, 0.002);
  const auto tilt = [&](const std::string& extra) {
    quadvio::test::writeFile(dir / "n.yaml",
                             replayScenario((dir / "noisy.csv").string(), kFlatYaw + extra));
    const Scenario s = loadScenario((dir / "n.yaml").string());
    return worstTilt(TrajectorySpline(replayPoses(s), s.knot_spacing_s), 20.0,
                     [](double) { return 0.0; });
  };
  const double raw = tilt(""), smooth = tilt("smoothing_s: 0.1\n");
  std::printf(
      "[ figures  ] flatness of 2 mm noisy positions: worst tilt error %.3f deg raw, "
      "%.3f deg with smoothing_s 0.1\n",
      raw * 180 / M_PI, smooth * 180 / M_PI);
  EXPECT_LT(smooth, 0.5 * raw);
  EXPECT_LT(smooth, 0.5 * M_PI / 180.0);
}

TEST(Flatness, TimeScaleChangesDurationsAndVelocities) {
  const auto dir = quadvio::test::scratchDir("flat_scale");
  writeCircle(dir / "circle.csv", 100.0, 20.0);
  const Circle c;
  const auto spline = [&](const std::string& extra) {
    quadvio::test::writeFile(dir / "s.yaml",
                             replayScenario((dir / "circle.csv").string(), kFlatYaw + extra));
    const Scenario s = loadScenario((dir / "s.yaml").string());
    return TrajectorySpline(replayPoses(s), s.knot_spacing_s);
  };
  const TrajectorySpline one = spline(""), fast = spline("time_scale: 2\n"),
                         slow = spline("time_scale: 0.5\n");
  const double d1 = toSeconds(one.endNs() - one.startNs());
  EXPECT_NEAR(d1, 20.0, 0.15);
  EXPECT_NEAR(toSeconds(fast.endNs() - fast.startNs()), 0.5 * d1, 0.15);
  EXPECT_NEAR(toSeconds(slow.endNs() - slow.startNs()), 2.0 * d1, 0.15);
  for (double t : {3.0, 5.5, 8.0}) {  // track time t is replay time t / time_scale
    const Vec3 v = c.v(t);
    EXPECT_LT((one.velocityW(one.startNs() + fromSeconds(t)) - v).norm(), 2e-3 * v.norm());
    EXPECT_LT((fast.velocityW(fast.startNs() + fromSeconds(t / 2)) - 2 * v).norm(),
              4e-3 * v.norm());
    EXPECT_LT((slow.velocityW(slow.startNs() + fromSeconds(t * 2)) - 0.5 * v).norm(),
              1e-3 * v.norm());
    EXPECT_LT((fast.pose(fast.startNs() + fromSeconds(t / 2)).translation() - c.p(t)).norm(), 1e-3);
  }
  const std::string m = test::errorOf<Error>([&] { spline("time_scale: 2.5\n"); });
  EXPECT_NE(m.find("'time_scale'"), std::string::npos) << m;
}

TEST(Flatness, ReplayKeysAreStrict) {
  const auto dir = quadvio::test::scratchDir("flat_keys");
  writeCircle(dir / "circle.csv", 50.0, 5.0);
  const auto error = [&](const std::string& extra) {
    quadvio::test::writeFile(dir / "k.yaml", replayScenario((dir / "circle.csv").string(), extra));
    return test::errorOf<Error>([&] { loadScenario((dir / "k.yaml").string()); });
  };
  EXPECT_NE(error("attitude: flatness\n").find("'yaw'"), std::string::npos);
  EXPECT_NE(error("attitude: flat\nyaw: {rule: constant, yaw_deg: 0}\n").find("'attitude'"),
            std::string::npos);
  EXPECT_NE(
      error(kFlatYaw + "T_Btraj_B: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n").find("'T_Btraj_B'"),
      std::string::npos);
  EXPECT_NE(error("attitude: flatness\nyaw: {rule: sinusoid, yaw_deg: 0, amplitude_deg: 5}\n")
                .find("'yaw.period_s'"),
            std::string::npos);
  EXPECT_NE(error("attitude: flatness\nyaw: {rule: constant, yaw_deg: 0, period_s: 3}\n")
                .find("'yaw.period_s'"),
            std::string::npos);
  EXPECT_NE(error(kFlatYaw + "smoothing: 0.1\n").find("'smoothing'"), std::string::npos);
}

TEST(Scenario, ReplayV1_02PosesAreTheOnesBeforeFlatnessExisted) {
  // replay_v1_02 (attitude trajectory, no smoothing, time_scale 1) replays the poses the closed
  // loop built before replayPoses existed: core's EuRoC reader, the shift, T_Btraj_B; bit for bit.
  QUADVIO_REQUIRE_DATA(quadvio::test::imuGtDataset());
  const Scenario s = loadScenario(configDir() + "scenarios/replay_v1_02.yaml");
  std::vector<StampedPose> old;
  for (const GroundTruthSample& g : readGroundTruthCsv(s.trajectory_file)) {
    old.push_back({g.t_ns, g.T_W_B});
  }
  const Vec3 shift(-old.front().T_W_B.translation().x(), -old.front().T_W_B.translation().y(), 0);
  for (auto& p : old) p.T_W_B = SE3(p.T_W_B.quaternion(), p.T_W_B.translation() + shift);
  for (auto& p : old) p.T_W_B = p.T_W_B * s.T_Btraj_B;
  const std::vector<StampedPose> now = replayPoses(s);
  ASSERT_EQ(now.size(), old.size());
  for (size_t i = 0; i < old.size(); ++i) {
    ASSERT_EQ(now[i].t_ns, old[i].t_ns);
    ASSERT_EQ(now[i].T_W_B.translation(), old[i].T_W_B.translation());
    ASSERT_EQ(now[i].T_W_B.quaternion().coeffs(), old[i].T_W_B.quaternion().coeffs());
  }
}

TEST(Scenario, TheHallsBoxesAreInTheBulletWorldToo) {
  // The closed loop gives the Bullet world the scene's collision boxes (apps/closed_loop.cpp);
  // in the hall, a vehicle dropped at idle over the widest clutter box comes to rest on its top,
  // and without the boxes on the floor.
  const Scenario s = loadScenario(configDir() + "scenarios/hall_loop.yaml");
  const Scene scene = makeIndoorRoom(s.scene);
  const SceneBox* widest = nullptr;
  for (const SceneBox& b : scene.boxes()) {
    if (b.name.rfind("box", 0) != 0) continue;
    if (!widest ||
        b.half_extents_m.head<2>().minCoeff() > widest->half_extents_m.head<2>().minCoeff())
      widest = &b;
  }
  ASSERT_NE(widest, nullptr);
  const double top = widest->T_W_box.translation().z() + widest->half_extents_m.z();
  const auto drop = [&](bool with_boxes) {
    SimulatorConfig c = s.simulatorConfig(1);
    c.turbulence_force_std_N.setZero();
    const Vec3 p = widest->T_W_box.translation();
    c.initial_T_W_B = SE3(Quat::Identity(), Vec3(p.x(), p.y(), top + 0.3));
    if (with_boxes) {
      for (const SceneBox& b : scene.collisionBoxes())
        c.scene_boxes.push_back({b.T_W_box, b.half_extents_m});
    }
    Simulator sim(c);
    SensorSink none;
    const RotorSpeeds idle = sim.rotorSpeeds();
    while (sim.now() < 3 * kNsPerSecond) sim.step(idle, &none);
    return sim.truth().T_W_B.translation().z();
  };
  const double hz = s.vehicle.collision_half_extents_m.z();
  std::printf(
      "[ figures  ] dropped over %s (top at %.2f m): rests at %.3f m with the hall's boxes, "
      "%.3f m without\n",
      widest->name.c_str(), top, drop(true), drop(false));
  EXPECT_NEAR(drop(true), top + hz, 0.03);
  EXPECT_NEAR(drop(false), hz, 0.03);
}
