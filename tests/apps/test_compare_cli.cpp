// `quadvio compare` and `compare-controllers` end to end: they run, their JSON has the issue's
// keys, and the result does not depend on --jobs.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using namespace quadvio::test;

namespace {

// A short hover: the shipped one with a shorter duration.
fs::path shortHover(const fs::path& dir, double duration_s) {
  std::string t = readFile(std::string(QUADVIO_SOURCE_DIR) + "/config/scenarios/hover.yaml");
  t.replace(t.find("duration_s: 105"), 15, "duration_s: " + std::to_string(duration_s));
  for (const char* key : {"../vehicles/", "../sensors/"}) {
    t.replace(t.find(key), 3, std::string(QUADVIO_SOURCE_DIR) + "/config/");
  }
  writeFile(dir / "hover_short.yaml", t);
  return dir / "hover_short.yaml";
}

}  // namespace

TEST(CompareCli, JobsDoNotChangeTheResultAndKeysAreComplete) {
  const fs::path dir = scratchDir("cmp");
  const fs::path scn = shortHover(dir, 16.0);
  std::string log;
  for (int jobs : {1, 2}) {
    ASSERT_EQ(
        runQuadvio("compare --scenario " + scn.string() + " --seeds 2 --settle 5 --jobs " +
                       std::to_string(jobs) + " --estimators truth,kalman,complementary --json " +
                       (dir / ("j" + std::to_string(jobs) + ".json")).string(),
                   &log),
        0)
        << log;
  }
  auto a = nlohmann::json::parse(readFile(dir / "j1.json"));
  auto b = nlohmann::json::parse(readFile(dir / "j2.json"));
  EXPECT_EQ(a["camera_mode"], "features");
  for (auto* j : {&a, &b}) {
    for (auto& [name, e] : (*j)["estimators"].items()) {
      EXPECT_TRUE(e["frontend_ms_median"].is_null()) << name;  // no frontend in features mode
      e.erase("update_ms_median");  // wall time: the one thing that may differ
      e.erase("update_ms_p99");
    }
  }
  EXPECT_EQ(a, b);
  EXPECT_EQ(a["scenario"], "hover");
  EXPECT_EQ(a["seeds"], 2);
  for (const char* name : {"truth", "kalman", "complementary"}) {
    const auto& e = a["estimators"][name];
    for (const char* key : {"vel_rmse_mps", "pos_rmse_m", "ate_m", "x_mean_m", "x_std_m",
                            "y_mean_m", "y_std_m", "ez_mean_m", "ez_std_m", "roll_std_deg",
                            "pitch_std_deg", "yaw_std_deg", "nees_pos", "failures"}) {
      EXPECT_TRUE(e.contains(key)) << name << " lacks " << key;
    }
  }
  // The truth estimator is exact; the book filters are not.
  EXPECT_NEAR(a["estimators"]["truth"]["pos_rmse_m"].get<double>(), 0.0, 1e-12);
  EXPECT_GT(a["estimators"]["kalman"]["pos_rmse_m"].get<double>(), 0.0);
  // The Kalman filter reports a covariance, so its NEES exists.
  EXPECT_TRUE(a["estimators"]["kalman"]["nees_pos"].is_number());
}

TEST(CompareCli, MergedCellsEqualOneRun) {
  // A campaign spread over processes (docs/campaigns.md): one `compare --cell` per seed and
  // estimator, then `compare-merge`, must give the JSON of one `compare` run.
  const fs::path dir = scratchDir("cmp_cells");
  const fs::path scn = shortHover(dir, 12.0);
  std::string log;
  ASSERT_EQ(runQuadvio("compare --scenario " + scn.string() +
                           " --seeds 2 --settle 4 --estimators kalman,truth --json " +
                           (dir / "one.json").string(),
                       &log),
            0)
      << log;
  std::string cells;
  for (int seed : {1, 2}) {  // the scenario's seed is 1: --seeds 2 runs seeds 1 and 2
    for (const char* est : {"truth", "kalman"}) {
      const fs::path cell = dir / ("cell_" + std::to_string(seed) + "_" + est + ".json");
      ASSERT_EQ(runQuadvio("compare --cell " + scn.string() + ":" + std::to_string(seed) + ":" +
                               est + " --settle 4 --json " + cell.string(),
                           &log),
                0)
          << log;
      cells += " " + cell.string();
    }
  }
  ASSERT_EQ(runQuadvio("compare-merge" + cells + " --json " + (dir / "merged.json").string() +
                           " --report " + (dir / "rep").string(),
                       &log),
            0)
      << log;
  auto one = nlohmann::json::parse(readFile(dir / "one.json"));
  auto merged = nlohmann::json::parse(readFile(dir / "merged.json"));
  for (auto* j : {&one, &merged}) {
    for (auto& [name, e] : (*j)["estimators"].items()) {
      EXPECT_GT(e["update_ms_p99"].get<double>(), 0.0) << name;
      e.erase("update_ms_median");  // wall time: measured in other processes
      e.erase("update_ms_p99");
    }
  }
  EXPECT_EQ(one, merged);
  EXPECT_EQ(merged["seeds"], 2);
  EXPECT_EQ(merged["seed_values"], nlohmann::json::array({1, 2}));
  EXPECT_GT(fs::file_size(dir / "rep/kalman_velocities.png"), 10000u);
  EXPECT_NE(readFile(dir / "rep/index.html").find("Table 7.2"), std::string::npos);

  // A missing cell, a duplicate and a cell of another set-up are refused, naming the problem.
  const std::string c11 = (dir / "cell_1_truth.json").string();
  const std::string c12 = (dir / "cell_1_kalman.json").string();
  const std::string c22 = (dir / "cell_2_kalman.json").string();
  EXPECT_NE(runQuadvio("compare-merge " + c11 + " " + c12 + " " + c22, &log), 0);
  EXPECT_NE(log.find("truth:2"), std::string::npos) << log;
  EXPECT_NE(runQuadvio("compare-merge " + c11 + " " + c11, &log), 0);
  EXPECT_NE(log.find("second cell"), std::string::npos) << log;
  const fs::path other = dir / "other.json";
  ASSERT_EQ(
      runQuadvio("compare --cell " + scn.string() + ":2:truth --settle 5 --json " + other.string(),
                 &log),
      0)
      << log;
  EXPECT_NE(runQuadvio("compare-merge " + c11 + " " + other.string(), &log), 0);
  EXPECT_NE(log.find("differs"), std::string::npos) << log;
  EXPECT_NE(runQuadvio("compare --cell hover:x:kalman --json " + other.string(), &log), 0);
  EXPECT_NE(log.find("not a non-negative integer"), std::string::npos) << log;
}

namespace {
// Wall-clock figures: the only ones that may differ between runs of the same cells.
void eraseTimes(nlohmann::json* j) {
  for (auto& [name, e] : (*j)["estimators"].items()) {
    for (const char* k :
         {"update_ms_median", "update_ms_p99", "frontend_ms_median", "frontend_ms_p99"}) {
      e.erase(k);
    }
  }
}
}  // namespace

TEST(CompareCli, ImagesModeRunsTheFrontendAndItsCellsMergeOnlyWithTheirMode) {
  // Rendered stereo pairs through the real frontend: a short flight keeps this fast.
  const fs::path dir = scratchDir("cmp_images");
  const fs::path scn = shortHover(dir, 5.0);
  std::string log;
  // --render-threads 2 in the one run, 1 in the cells: the images, hence the figures, agree.
  ASSERT_EQ(runQuadvio("compare --scenario " + scn.string() +
                           " --mode images --render-threads 2 --seeds 1 --settle 2 --estimators "
                           "truth,kalman --json " +
                           (dir / "one.json").string() + " --report " + (dir / "rep").string(),
                       &log),
            0)
      << log;
  EXPECT_NE(log.find("images mode"), std::string::npos) << log;
  EXPECT_NE(log.find("fe_ms_med"), std::string::npos) << log;
  auto one = nlohmann::json::parse(readFile(dir / "one.json"));
  EXPECT_EQ(one["camera_mode"], "images");
  // The frontend ran for kalman (tracker time per frame), not for truth (nothing to track).
  EXPECT_GT(one["estimators"]["kalman"]["frontend_ms_median"].get<double>(), 0.0);
  EXPECT_GE(one["estimators"]["kalman"]["frontend_ms_p99"].get<double>(),
            one["estimators"]["kalman"]["frontend_ms_median"].get<double>());
  EXPECT_TRUE(one["estimators"]["truth"]["frontend_ms_median"].is_null());
  EXPECT_NEAR(one["estimators"]["truth"]["pos_rmse_m"].get<double>(), 0.0, 1e-12);
  EXPECT_GT(one["estimators"]["kalman"]["pos_rmse_m"].get<double>(), 0.0);
  EXPECT_NE(readFile(dir / "rep/index.html").find("frontend median"), std::string::npos);

  std::string cells;
  for (const char* est : {"truth", "kalman"}) {
    const fs::path cell = dir / (std::string("cell_") + est + ".json");
    ASSERT_EQ(runQuadvio("compare --cell " + scn.string() + ":1:" + est +
                             ":images --settle 2 --json " + cell.string(),
                         &log),
              0)
        << log;
    cells += " " + cell.string();
    EXPECT_EQ(nlohmann::json::parse(readFile(cell))["setup"]["camera_mode"], "images");
  }
  ASSERT_EQ(runQuadvio("compare-merge" + cells + " --json " + (dir / "merged.json").string(), &log),
            0)
      << log;
  auto merged = nlohmann::json::parse(readFile(dir / "merged.json"));
  EXPECT_TRUE(merged["estimators"]["kalman"]["frontend_ms_median"].is_number());
  eraseTimes(&one);
  eraseTimes(&merged);
  EXPECT_EQ(one, merged);

  // A features-mode cell of the same scenario and seed does not merge with an images-mode one.
  const fs::path feat = dir / "cell_features.json";
  ASSERT_EQ(
      runQuadvio("compare --cell " + scn.string() + ":1:kalman --settle 2 --json " + feat.string(),
                 &log),
      0)
      << log;
  EXPECT_EQ(nlohmann::json::parse(readFile(feat))["setup"]["camera_mode"], "features");
  EXPECT_NE(
      runQuadvio("compare-merge " + (dir / "cell_truth.json").string() + " " + feat.string(), &log),
      0);
  EXPECT_NE(log.find("camera modes"), std::string::npos) << log;
  // A cell's own mode and a contradicting --mode.
  EXPECT_NE(runQuadvio("compare --cell hover:1:kalman:images --mode features --json " +
                           (dir / "x.json").string(),
                       &log),
            0);
  EXPECT_NE(log.find("--mode is features"), std::string::npos) << log;
}

TEST(CompareCli, ReportHasTablesAndFigures) {
  const fs::path dir = scratchDir("cmp_report");
  const fs::path scn = shortHover(dir, 12.0);
  std::string log;
  ASSERT_EQ(runQuadvio("compare --scenario " + scn.string() +
                           " --seeds 1 --settle 4 --estimators truth,kalman --report " +
                           (dir / "report").string(),
                       &log),
            0)
      << log;
  const std::string html = readFile(dir / "report/index.html");
  EXPECT_NE(html.find("Table 7.1"), std::string::npos);
  EXPECT_NE(html.find("Table 7.2"), std::string::npos);
  for (const char* png : {"positions.png", "velocities.png", "angles.png", "kalman_positions.png",
                          "kalman_velocities.png", "kalman_angles.png"}) {
    EXPECT_NE(html.find(png), std::string::npos);
    EXPECT_GT(fs::file_size(dir / "report" / png), 10000u) << png;
  }
}

TEST(CompareCli, OpenLoopNeedsAReplayAndBadNamesFail) {
  std::string log;
  EXPECT_NE(runQuadvio("compare --scenario hover --open-loop --seeds 1", &log), 0);
  EXPECT_NE(log.find("replay"), std::string::npos) << log;
  EXPECT_NE(runQuadvio("compare --scenario hover --estimators kalman,nope --seeds 1", &log), 0);
  EXPECT_NE(log.find("nope"), std::string::npos) << log;
}

TEST(CompareControllersCli, TableJsonAndFigures) {
  const fs::path dir = scratchDir("cc");
  const fs::path scn = shortHover(dir, 15.0);
  std::string log;
  ASSERT_EQ(runQuadvio("compare-controllers --scenario " + scn.string() +
                           " --seeds 2 --settle 5 --json " + (dir / "cc.json").string() +
                           " --report " + (dir / "rep").string(),
                       &log),
            0)
      << log;
  const auto j = nlohmann::json::parse(readFile(dir / "cc.json"));
  EXPECT_EQ(j["seeds"], 2);
  for (const char* name : {"pd", "nested_saturation", "backstepping", "sliding_mode"}) {
    const auto& c = j["controllers"][name];
    for (const char* key : {"x_mean_m", "x_std_m", "y_mean_m", "y_std_m", "ez_mean_m", "ez_std_m",
                            "roll_std_deg", "pitch_std_deg", "yaw_std_deg", "roll_mse_deg2",
                            "pitch_mse_deg2", "yaw_mse_deg2", "effort"}) {
      EXPECT_TRUE(c.contains(key)) << name << " lacks " << key;
    }
    EXPECT_EQ(c["failures"], 0) << name;
    EXPECT_LT(c["ez_std_m"].get<double>(), 0.05) << name;  // holds its height
  }
  EXPECT_GT(fs::file_size(dir / "rep/positions.png"), 10000u);
  EXPECT_GT(fs::file_size(dir / "rep/angles.png"), 10000u);
}
