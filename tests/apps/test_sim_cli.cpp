// `quadvio sim` end to end: the closed loop flies, its outputs are deterministic, its saved
// dataset reads back as a clean ASL folder.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_runner.hpp"
#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/image_io.hpp"
#include "quadvio/core/trajectory_io.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using namespace quadvio;
using namespace quadvio::test;

namespace {
// `quadvio sim ARGS -q --out OUT` and OUT/frames.csv: its header and rows split at the commas (a
// row ending in an empty field has one field fewer).
struct FramesCsv {
  std::string header;
  std::vector<std::vector<std::string>> rows;
};
FramesCsv simFrames(const std::string& args, const fs::path& out, std::string* log) {
  FramesCsv r;
  if (runQuadvio("sim " + args + " -q --out " + out.string(), log) != 0) return r;
  std::ifstream f(out / "frames.csv");
  std::getline(f, r.header);
  for (std::string line; std::getline(f, line);) {
    std::vector<std::string> c;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) c.push_back(x);
    r.rows.push_back(std::move(c));
  }
  return r;
}
}  // namespace

TEST(SimCli, HoverWithTruthFeedbackHolds1p5m) {
  const fs::path out = scratchDir("hover");
  std::string log;
  ASSERT_EQ(runQuadvio("sim --scenario hover --duration 40 -q --out " + out.string(), &log), 0)
      << log;
  const auto gt = readTum((out / "groundtruth.tum").string());
  ASSERT_GT(gt.size(), 3000u);
  // After take-off (10 s), the height stays at 1.5 m within 2 cm standard deviation.
  double sum = 0, sq = 0;
  int n = 0;
  for (const auto& p : gt) {
    if (p.t_ns < 10 * kNsPerSecond) continue;
    const double z = p.T_W_B.translation().z();
    sum += z;
    sq += z * z;
    ++n;
  }
  const double mean = sum / n, std = std::sqrt(std::max(0.0, sq / n - mean * mean));
  std::printf("[ figures  ] hover, truth feedback, 10-40 s: z mean %.4f m, std %.4f m\n", mean,
              std);
  EXPECT_NEAR(mean, 1.5, 0.05);
  EXPECT_LT(std, 0.02);
  // groundtruth.csv is EuRoC ground truth: the same poses, plus velocity and biases.
  const auto csv = readGroundTruthCsv((out / "groundtruth.csv").string());
  ASSERT_EQ(csv.size(), gt.size());
  for (size_t i = 0; i < csv.size(); i += 97) {
    EXPECT_EQ(csv[i].t_ns, gt[i].t_ns);
    EXPECT_TRUE(csv[i].T_W_B.isApprox(gt[i].T_W_B, 1e-9));
    ASSERT_TRUE(csv[i].v_W_m_s.has_value());
  }
  const auto stats = nlohmann::json::parse(readFile(out / "stats.json"));
  EXPECT_FALSE(stats["crashed"].get<bool>());
  EXPECT_GT(stats["realtime_factor"].get<double>(), 0.0);
  EXPECT_EQ(stats["camera_frames"].get<int>(), 521);  // 13 Hz for 40 s, t = 0 included
}

// Images mode tracks each stereo frame from the gyro's rotation since the previous one (the
// tracker's prior, as quadvio run gives it): every frame but the first gets it (and the last
// may still wait for a later IMU sample when the flight ends).
TEST(SimCli, ImagesModeGivesTheTrackerTheGyroRotation) {
  const fs::path d = scratchDir("gyro_prior");
  ASSERT_EQ(runQuadvio("sim --scenario square --duration 2 --mode images --estimator kalman -q "
                       "--out " +
                       (d / "out").string()),
            0);
  const auto stats = nlohmann::json::parse(readFile(d / "out/stats.json"));
  const int frames = stats["camera_frames"].get<int>();
  EXPECT_GT(frames, 20);
  EXPECT_GE(stats["frontend_gyro_prior_frames"].get<int>(), frames - 2);
  EXPECT_LT(stats["frontend_gyro_prior_frames"].get<int>(), frames);
  // Features mode has no images to track.
  ASSERT_EQ(runQuadvio("sim --scenario square --duration 2 --estimator kalman -q --out " +
                       (d / "feat").string()),
            0);
  EXPECT_EQ(nlohmann::json::parse(readFile(d / "feat/stats.json"))["frontend_gyro_prior_frames"]
                .get<int>(),
            0);
}

// --threads 2 runs the frontend and the estimator on their own thread, waited for only when an
// estimate is due (StackRunner): the flight is the one-thread run's, bit for bit, in features and
// images mode, with the downward camera's estimators and through a compare cell.
TEST(SimCli, ThreadsGiveTheSameFlight) {
  const fs::path d = scratchDir("threads");
  const auto flown = [&](const std::string& name, const std::string& args) {
    for (const char* t : {"1", "2"}) {
      ASSERT_EQ(
          runQuadvio("sim " + args + " -q --threads " + t + " --out " + (d / (name + t)).string()),
          0)
          << args;
    }
    for (const char* f : {"estimate.tum", "frames.csv", "groundtruth.tum"}) {
      EXPECT_EQ(readFile(d / (name + "1") / f), readFile(d / (name + "2") / f)) << name << " " << f;
    }
    if (fs::exists(d / (name + "1") / "road.csv")) {
      EXPECT_EQ(readFile(d / (name + "1") / "road.csv"), readFile(d / (name + "2") / "road.csv"));
    }
    auto a = nlohmann::json::parse(readFile(d / (name + "1") / "stats.json"));
    auto b = nlohmann::json::parse(readFile(d / (name + "2") / "stats.json"));
    for (const char* timing : {"wall_s", "realtime_factor", "update_ms", "backend_stage_ms"}) {
      a.erase(timing);
      b.erase(timing);
    }
    EXPECT_EQ(a, b) << name;
    EXPECT_GT(a["camera_frames"].get<int>(), 20) << name;
  };
  flown("features", "--scenario hover --duration 6 --estimator sliding_window");
  flown("images", "--scenario square --duration 4 --mode images --estimator sliding_window");
  flown("pad", "--scenario pad_hover --duration 4 --estimator pad");
  // The road's statistics count the road log to the end of the flight (after engage_s + settle_s
  // = 13 s): the estimates finished after the last due one are in it too.
  flown("road", "--scenario road_hover --duration 15 --estimator road");
  // A compare cell: the same figures and time series.
  for (const char* t : {"1", "2"}) {
    ASSERT_EQ(runQuadvio(std::string("compare --cell replay_v1_02:1:kalman --open-loop --settle 0 "
                                     "--threads ") +
                         t + " --json " + (d / (std::string("cell") + t + ".json")).string()),
              0);
  }
  const auto c1 = nlohmann::json::parse(readFile(d / "cell1.json"));
  const auto c2 = nlohmann::json::parse(readFile(d / "cell2.json"));
  EXPECT_EQ(c1["figures"], c2["figures"]);
  EXPECT_EQ(c1["series"], c2["series"]);
}

TEST(SimCli, SameSeedGivesByteIdenticalDatasetsAndGroundTruth) {
  const fs::path a = scratchDir("a"), b = scratchDir("b"), c = scratchDir("c");
  for (const fs::path& d : {a, b}) {
    ASSERT_EQ(runQuadvio("sim --scenario square --duration 3 --mode images -q --seed 5 --out " +
                         (d / "out").string() + " --save-dataset " + (d / "ds").string()),
              0);
  }
  ASSERT_EQ(
      runQuadvio("sim --scenario square --duration 3 -q --seed 6 --out " + (c / "out").string()),
      0);
  EXPECT_EQ(readFile(a / "out/groundtruth.tum"), readFile(b / "out/groundtruth.tum"));
  EXPECT_EQ(readFile(a / "out/groundtruth.csv"), readFile(b / "out/groundtruth.csv"));
  // Every file of the saved dataset is identical.
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(a / "ds")) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), a / "ds");
    ASSERT_TRUE(fs::exists(b / "ds" / rel)) << rel;
    EXPECT_EQ(readFile(e.path()), readFile(b / "ds" / rel)) << rel;
    ++files;
  }
  EXPECT_GT(files, 80);  // 40 stereo pairs + csv + yaml
  // Another seed: other noise, so another flight.
  EXPECT_NE(readFile(a / "out/groundtruth.tum"), readFile(c / "out/groundtruth.tum"));
  // The saved dataset is clean ASL.
  AslReadOptions ro;
  ro.strict = true;
  ro.decode_images = true;
  const AslDataset ds = AslDataset::open((a / "ds").string(), ro);
  EXPECT_TRUE(ds.report().problems.empty());
  EXPECT_EQ(ds.stereoPairs().size(), 40u);
  EXPECT_EQ(ds.imu().size(), 600u);
  EXPECT_EQ(ds.groundTruth().size(), 300u);
  // And `quadvio dataset-info --strict` lists no problem.
  std::string info;
  ASSERT_EQ(runQuadvio("dataset-info --strict " + (a / "ds").string() + " --json " +
                           (a / "info.json").string(),
                       &info),
            0)
      << info;
  EXPECT_NE(info.find("Problems: none"), std::string::npos) << info;
  const auto j = nlohmann::json::parse(readFile(a / "info.json"));
  EXPECT_TRUE(j["problems"].empty()) << j["problems"].dump();
}

TEST(SimCli, ReplaysTheV1_02Flight) {
  QUADVIO_REQUIRE_DATA(imuGtDataset());
  const fs::path out = scratchDir("replay");
  std::string log;
  ASSERT_EQ(runQuadvio("sim --scenario replay_v1_02 --duration 5 -q --out " +
                           (out / "out").string() + " --save-dataset " + (out / "ds").string(),
                       &log),
            0)
      << log;
  const auto gt = readTum((out / "out/groundtruth.tum").string());
  ASSERT_EQ(gt.size(), 500u);  // 100 Hz for 5 s
  // start_at_origin: the replayed flight starts above (0, 0) and then moves.
  EXPECT_LT(gt.front().T_W_B.translation().head<2>().norm(), 0.01);  // spline: least squares
  double moved = 0;
  for (const auto& p : gt) {
    moved = std::max(moved, (p.T_W_B.translation() - gt.front().T_W_B.translation()).norm());
  }
  EXPECT_GT(moved, 0.2);
  const auto stats = nlohmann::json::parse(readFile(out / "out/stats.json"));
  EXPECT_FALSE(stats["crashed"].get<bool>());
  EXPECT_EQ(stats["camera_frames"].get<int>(), 66);  // 13 Hz for 5 s, t = 0 included
  AslReadOptions ro;
  ro.strict = true;
  const AslDataset ds = AslDataset::open((out / "ds").string(), ro);
  EXPECT_TRUE(ds.report().problems.empty());
  EXPECT_EQ(ds.imu().size(), 1001u);  // point samples at 0, 5, ..., 5000 ms
}

TEST(SimCli, StatsHoldTheEstimatorsTiming) {
  // stats.json: the update's wall time per frame, and for the sliding window its own parts.
  const fs::path out = scratchDir("timing");
  std::string log;
  ASSERT_EQ(runQuadvio("sim --scenario hover --duration 4 --estimator sliding_window -q --out " +
                           out.string(),
                       &log),
            0)
      << log;
  EXPECT_NE(log.find("sliding window medians (CPU): build"), std::string::npos) << log;
  const auto stats = nlohmann::json::parse(readFile(out / "stats.json"));
  ASSERT_TRUE(stats.contains("update_ms")) << stats.dump();
  EXPECT_GT(stats["update_ms"]["median"].get<double>(), 0.0);
  EXPECT_GE(stats["update_ms"]["p99"].get<double>(), stats["update_ms"]["median"].get<double>());
  ASSERT_TRUE(stats.contains("backend_stage_ms")) << stats.dump();
  for (const char* k : {"build", "solve", "covariance", "marginalisation", "update"}) {
    ASSERT_TRUE(stats["backend_stage_ms"].contains(k)) << k;
    EXPECT_GE(stats["backend_stage_ms"][k]["median"].get<double>(), 0.0) << k;
  }
  EXPECT_GT(stats["backend_stage_ms"]["solve"]["median"].get<double>(), 0.0);
  // The parts are inside the update (both CPU time of the estimator's thread).
  EXPECT_LE(stats["backend_stage_ms"]["solve"]["median"].get<double>(),
            stats["backend_stage_ms"]["update"]["median"].get<double>());
  // The book filters have no parts: only the update's wall time.
  const fs::path out2 = scratchDir("timing_kalman");
  ASSERT_EQ(
      runQuadvio("sim --scenario hover --duration 2 --estimator kalman -q --out " + out2.string()),
      0);
  const auto stats2 = nlohmann::json::parse(readFile(out2 / "stats.json"));
  EXPECT_TRUE(stats2.contains("update_ms"));
  EXPECT_FALSE(stats2.contains("backend_stage_ms"));
}

TEST(SimCli, ReplayEstimatesStartFromTheReplaysFirstPose) {
  // The replay's heading is the recording's: an estimator given the scenario's default take-off
  // pose (yaw 0) instead of the replay's first pose flies in a frame turned by that heading (the
  // positions were metres apart after 10 s).
  QUADVIO_REQUIRE_DATA(imuGtDataset());
  const fs::path out = scratchDir("replay_est");
  std::string log;
  const FramesCsv fr =
      simFrames("--scenario replay_v1_02 --estimator vo --duration 12", out / "out", &log);
  ASSERT_EQ(fr.header.rfind("t_s,status,p_x_m,p_y_m,p_z_m,v_x_m_s,v_y_m_s,v_z_m_s,true_p_x_m", 0),
            0u)
      << fr.header << log;
  double worst = 0.0, moved = 0.0;
  int rows = 0;
  for (const auto& c : fr.rows) {
    ASSERT_GE(c.size(), 11u);
    if (c[1] != "tracking") continue;
    const Vec3 p(std::stod(c[2]), std::stod(c[3]), std::stod(c[4]));
    const Vec3 t(std::stod(c[8]), std::stod(c[9]), std::stod(c[10]));
    worst = std::max(worst, (p - t).head<2>().norm());
    moved = std::max(moved, t.head<2>().norm());
    ++rows;
  }
  EXPECT_GT(rows, 100);
  EXPECT_GT(moved, 1.0);   // the flight leaves the start
  EXPECT_LT(worst, 0.25);  // the book VO alone, in the truth's frame
  std::printf(
      "replay, book VO over 12 s: %d frames, largest horizontal error %.3f m, flown %.2f m "
      "from the start\n",
      rows, worst, moved);
  // estimate.tum is a trajectory `quadvio eval` reads (initialised estimates, each once).
  ASSERT_EQ(runQuadvio("eval --gt " + (out / "out/groundtruth.tum").string() + " --est " +
                           (out / "out/estimate.tum").string() + " --align none --json " +
                           (out / "eval.json").string(),
                       &log),
            0)
      << log;
  const auto ej = nlohmann::json::parse(readFile(out / "eval.json"));
  EXPECT_GT(ej["pairs"].get<int>(), 100);
  EXPECT_LT(ej["ate_max_m"].get<double>(), 0.3);
}

TEST(SimCli, DownCameraIsSavedAsCam2) {
  // --down-camera: the downward camera (640x480, K of (5.19), 15 Hz) is rendered into the saved
  // dataset as cam2 with its sensor.yaml; the stereo dataset still reads back cleanly.
  const fs::path out = scratchDir("down");
  std::string log;
  ASSERT_EQ(runQuadvio("sim --scenario hover --mode images --duration 1 -q --down-camera "
                       "--save-dataset " +
                           (out / "ds").string(),
                       &log),
            0)
      << log;
  const fs::path cam2 = out / "ds/mav0/cam2";
  const std::string csv = readFile(cam2 / "data.csv");
  const auto rows = std::count(csv.begin(), csv.end(), '\n') - 1;  // minus the header
  EXPECT_EQ(rows, 16);                                             // 15 Hz for 1 s, t = 0 included
  const size_t row1 = csv.find('\n') + 1;                          // first data row: "t,t.png"
  const std::string first = csv.substr(row1, csv.find(',', row1) - row1);
  const GrayImage img = readPngGray((cam2 / "data" / (first + ".png")).string());
  EXPECT_EQ(img.width, 640);
  EXPECT_EQ(img.height, 480);
  const std::string yaml = readFile(cam2 / "sensor.yaml");
  EXPECT_NE(yaml.find("resolution: [640, 480]"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("615.33303"), std::string::npos) << yaml;  // f_x of (5.19)
  AslReadOptions ro;
  ro.strict = true;
  EXPECT_TRUE(AslDataset::open((out / "ds").string(), ro).report().problems.empty());
}

TEST(SimCli, BadArgumentsFailClearly) {
  std::string log;
  EXPECT_NE(runQuadvio("sim --scenario no_such_scenario", &log), 0);
  EXPECT_NE(log.find("no_such_scenario"), std::string::npos) << log;
  EXPECT_NE(runQuadvio("sim --scenario hover --controller nope", &log), 0);
  EXPECT_NE(log.find("nope"), std::string::npos) << log;
  EXPECT_NE(runQuadvio("sim --scenario hover --mode video", &log), 0);
  EXPECT_NE(runQuadvio("sim --scenario hover --estimator oracle --duration 1", &log), 0);
  EXPECT_NE(log.find("oracle"), std::string::npos) << log;
  EXPECT_NE(log.find("kalman"), std::string::npos) << log;  // the list of available ones
}

TEST(SimCli, FramesCsvLogsTheVoEulerAnglesBesideTheImuAndTheTruth) {
  // Fig. 7.9 (§7.1.6) compares the VO's Euler angles with the IMU's: frames.csv carries the
  // estimate's (for the book filters the attitude sensor's), the true and the VO's roll, pitch
  // and yaw per camera frame (scripts/book-figures plots them).
  const fs::path out = scratchDir("frames_euler");
  std::string log;
  const FramesCsv fr =
      simFrames("--scenario square --estimator kalman_book --duration 12", out, &log);
  const std::string tail =
      "roll_deg,pitch_deg,yaw_deg,true_roll_deg,true_pitch_deg,true_yaw_deg,vo_roll_deg,"
      "vo_pitch_deg,vo_yaw_deg,ultrasonic_z_m,pad_status";
  ASSERT_GE(fr.header.size(), tail.size()) << log;
  EXPECT_EQ(fr.header.substr(fr.header.size() - tail.size()), tail) << fr.header;
  int rows = 0;
  double worst_vo = 0.0, worst_imu = 0.0, largest_tilt = 0.0, worst_us = 0.0;
  int us_rows = 0;
  for (const auto& c : fr.rows) {
    // 29 columns; the 28th (the ultrasonic's height, Fig. 7.11) is empty without a valid range,
    // the 29th (the pad tracker's status) for every estimator but pad and pad_kf.
    ASSERT_TRUE(c.size() == 27u || c.size() == 28u) << c.size();
    if (c.size() == 28u && !c[27].empty()) {
      worst_us = std::max(worst_us, std::abs(std::stod(c[27]) - std::stod(c[10])));
      ++us_rows;
    }
    if (c[14] == "none") continue;
    for (int a = 0; a < 2; ++a) {  // roll, pitch
      const double truth = std::stod(c[21 + a]);
      worst_vo = std::max(worst_vo, std::abs(std::stod(c[24 + a]) - truth));
      worst_imu = std::max(worst_imu, std::abs(std::stod(c[18 + a]) - truth));
      largest_tilt = std::max(largest_tilt, std::abs(truth));
    }
    ++rows;
  }
  std::cout << rows << " frames with VO: largest tilt " << largest_tilt
            << " deg, worst |VO - truth| " << worst_vo << " deg, worst |IMU - truth| " << worst_imu
            << " deg\n";
  EXPECT_GT(rows, 100);
  EXPECT_GT(largest_tilt, 1.0);  // the square's first leg tilts the vehicle (at 8 s)
  EXPECT_LT(worst_vo, 1.0);
  EXPECT_LT(worst_imu, 2.0);
  // The ultrasonic's height against the true one: its 1 cm noise and up to 50 ms of age at the
  // climb rate (2.8 cm worst on this seed, no multipath outlier among these frames); a wrong
  // mounting or beam geometry would be off by its 5 cm offset or more.
  std::cout << us_rows << " frames with an ultrasonic height, worst |z_us - z| " << worst_us
            << " m\n";
  EXPECT_GT(us_rows, 100);
  EXPECT_LT(worst_us, 0.045);
}

// Issue 19: `--estimator road` on road_hover: the take-off on the truth, the road laws engaged at
// 8 s on the road estimator's image-based state; stats.json carries the road figures, road.csv
// every downward frame, nothing NaN. 18 s: 5 s of vision hover after the 5 s settle.
TEST(SimCli, RoadHoverEngagesTheRoadLaws) {
  const fs::path out = scratchDir("road_hover");
  std::string log;
  ASSERT_EQ(runQuadvio(
                "sim --scenario road_hover --estimator road --duration 18 -q --out " + out.string(),
                &log),
            0)
      << log;
  std::ifstream f(out / "stats.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_FALSE(j["crashed"].get<bool>());
  EXPECT_DOUBLE_EQ(j["road_engaged_at_s"].get<double>(), 8.0);
  EXPECT_LT(j["lateral_std_m"].get<double>(), 0.10);
  EXPECT_LT(j["altitude_std_m"].get<double>(), 0.05);
  EXPECT_LT(std::abs(j["along_drift_m"].get<double>()), 0.2);
  EXPECT_EQ(j["forward_speed_error_pct"].get<double>(), 0.0);  // set-point 0: not defined
  EXPECT_EQ(j["road_frames"]["lost"].get<int>(), 0);
  const std::string csv = readFile(out / "road.csv");
  EXPECT_GT(std::count(csv.begin(), csv.end(), '\n'), 250);  // 15 Hz for 18 s
  EXPECT_EQ(csv.find("nan"), std::string::npos);
  // Without a road, or with another estimator, it says why.
  EXPECT_NE(runQuadvio("sim --scenario road_hover --duration 1 -q", &log), 0);
  EXPECT_NE(log.find("--estimator road"), std::string::npos) << log;
  EXPECT_NE(runQuadvio("sim --scenario hover --estimator road --duration 1 -q", &log), 0);
  EXPECT_NE(log.find("road"), std::string::npos) << log;
}
