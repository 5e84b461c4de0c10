// `quadvio compare` and `compare-controllers` end to end: they run, their JSON has the issue's
// keys, and the result does not depend on --jobs.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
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
  // Euler-angle means, and the Tables 7.1-7.2 statistics of the estimate (docs/estimators.md).
  for (const char* name : {"truth", "kalman", "complementary"}) {
    const auto& e = a["estimators"][name];
    for (const char* key :
         {"roll_mean_deg", "pitch_mean_deg", "yaw_mean_deg", "est_x_mean_m", "est_x_std_m",
          "est_y_mean_m", "est_y_std_m", "est_ez_mean_m", "est_ez_std_m", "est_roll_mean_deg",
          "est_roll_std_deg", "est_pitch_mean_deg", "est_pitch_std_deg", "est_yaw_mean_deg",
          "est_yaw_std_deg"}) {
      EXPECT_TRUE(e.contains(key) && e[key].is_number()) << name << " lacks " << key;
    }
  }
  // The truth estimator's estimate is the true flight, sampled at the camera frames instead of
  // every control step: its statistics agree with the truth-based ones to sampling noise.
  const auto& tr = a["estimators"]["truth"];
  for (const char* key : {"x_mean_m", "x_std_m", "y_std_m", "ez_std_m", "roll_std_deg",
                          "pitch_std_deg", "roll_mean_deg", "pitch_mean_deg"}) {
    const double truth_based = tr[key].get<double>();
    const double est_based = tr[std::string("est_") + key].get<double>();
    EXPECT_NEAR(est_based, truth_based, 0.1 * std::abs(truth_based) + 1e-3) << key;
  }
  // A filter's estimate is not the flight: its position statistics differ from the truth's.
  const auto& kf = a["estimators"]["kalman"];
  EXPECT_NE(kf["est_x_std_m"].get<double>(), kf["x_std_m"].get<double>());
  // The truth estimator is exact; the book filters are not.
  EXPECT_NEAR(a["estimators"]["truth"]["pos_rmse_m"].get<double>(), 0.0, 1e-12);
  EXPECT_GT(a["estimators"]["kalman"]["pos_rmse_m"].get<double>(), 0.0);
  // The Kalman filter reports a covariance, so its NEES exists.
  EXPECT_TRUE(a["estimators"]["kalman"]["nees_pos"].is_number());
}

TEST(CompareCli, FullBatchIsANamedEstimatorBesideTheWindow) {
  // `--estimators sliding_window,full_batch` (issue 23): the batch from its shipped file, the
  // same flight and noise as the window; not in the default list (its update grows with the run).
  const fs::path dir = scratchDir("cmp_batch");
  const fs::path scn = shortHover(dir, 14.0);
  std::string log;
  ASSERT_EQ(runQuadvio("compare --scenario " + scn.string() +
                           " --seeds 1 --settle 5 --estimators sliding_window,full_batch --json " +
                           (dir / "b.json").string(),
                       &log),
            0)
      << log;
  const auto j = nlohmann::json::parse(readFile(dir / "b.json"));
  for (const char* name : {"sliding_window", "full_batch"}) {
    const auto& e = j["estimators"][name];
    EXPECT_EQ(e["failures"].get<int>(), 0) << name;
    EXPECT_GT(e["pos_rmse_m"].get<double>(), 0.0) << name;
    EXPECT_LT(e["pos_rmse_m"].get<double>(), 0.05) << name;
    EXPECT_TRUE(e["nees_pos"].is_number()) << name;
  }
  // Different estimators on the same data: the batch keeps everything the window marginalises.
  EXPECT_NE(j["estimators"]["sliding_window"]["pos_rmse_m"],
            j["estimators"]["full_batch"]["pos_rmse_m"]);
  ASSERT_EQ(runQuadvio("compare --scenario " + scn.string() + " --list-cells --seeds 1", &log), 0)
      << log;
  EXPECT_EQ(log.find("full_batch"), std::string::npos) << log;
  EXPECT_NE(log.find("sliding_window"), std::string::npos) << log;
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

TEST(CompareCli, ListCellsPrintsTheExactCellArguments) {
  std::string log;
  ASSERT_EQ(runQuadvio("compare --list-cells --scenario hover --seeds 2 --estimators "
                       "kalman,sliding_window --mode images",
                       &log),
            0)
      << log;
  EXPECT_EQ(log,
            "hover:1:kalman:images\nhover:1:sliding_window:images\nhover:2:kalman:images\n"
            "hover:2:sliding_window:images\n");
  ASSERT_EQ(runQuadvio("compare --list-cells --scenario hover --seeds 1 --estimators truth", &log),
            0);
  EXPECT_EQ(log, "hover:1:truth:features\n");
  EXPECT_NE(runQuadvio("compare --list-cells --scenario hover --estimators nope", &log), 0);
  EXPECT_NE(log.find("nope"), std::string::npos) << log;
}

TEST(CompareCli, CellsOfDifferentBuildsOrConfigurationsDoNotMerge) {
  const fs::path dir = scratchDir("cmp_prov");
  const fs::path scn = shortHover(dir, 4.0);
  std::string log;
  const auto cell = [&](const std::string& spec, const std::string& extra, const fs::path& out) {
    return runQuadvio("compare --cell " + scn.string() + ":" + spec + " --settle 1 " + extra +
                          " --json " + out.string(),
                      &log);
  };
  const fs::path a = dir / "a.json", b = dir / "b.json";
  ASSERT_EQ(cell("1:truth", "", a), 0) << log;
  ASSERT_EQ(cell("1:kalman", "", b), 0) << log;
  const auto ca = nlohmann::json::parse(readFile(a));
  EXPECT_EQ(ca["build"]["id"].get<std::string>().size(), 16u);
  EXPECT_FALSE(ca["build"]["version"].get<std::string>().empty());
  EXPECT_EQ(ca["config_hash"], nlohmann::json::parse(readFile(b))["config_hash"]);
  ASSERT_EQ(runQuadvio("compare-merge " + a.string() + " " + b.string() + " --json " +
                           (dir / "m.json").string(),
                       &log),
            0)
      << log;
  const auto m = nlohmann::json::parse(readFile(dir / "m.json"));
  EXPECT_EQ(m["build"], ca["build"]);
  EXPECT_EQ(m["config_hash"], ca["config_hash"]);

  // Another build: the same cell as written by a different binary.
  auto other_build = nlohmann::json::parse(readFile(b));
  other_build["build"]["id"] = "0123456789abcdef";
  other_build["build"]["version"] = "0.1.0-other";
  writeFile(dir / "other_build.json", other_build.dump());
  EXPECT_NE(
      runQuadvio("compare-merge " + a.string() + " " + (dir / "other_build.json").string(), &log),
      0);
  EXPECT_NE(log.find("different builds"), std::string::npos) << log;
  EXPECT_NE(log.find("0.1.0-other"), std::string::npos) << log;
  EXPECT_NE(log.find("other_build.json"), std::string::npos) << log;
  EXPECT_NE(log.find("a.json"), std::string::npos) << log;

  // Another configuration: a different controller file changes the hash, named by its role.
  const fs::path c = dir / "c.json";
  ASSERT_EQ(cell("1:kalman", "--controller pd", c), 0) << log;
  EXPECT_NE(nlohmann::json::parse(readFile(c))["config_hash"], ca["config_hash"]);
  EXPECT_NE(runQuadvio("compare-merge " + a.string() + " " + c.string(), &log), 0);
  EXPECT_NE(log.find("different configurations"), std::string::npos) << log;
  EXPECT_NE(log.find("controller"), std::string::npos) << log;
  EXPECT_NE(log.find("pd.yaml"), std::string::npos) << log;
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
  EXPECT_NE(html.find("means of the estimate"), std::string::npos);
  EXPECT_NE(html.find("standard deviations of the estimate"), std::string::npos);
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
    for (const char* key : {"x_mean_m",
                            "x_std_m",
                            "y_mean_m",
                            "y_std_m",
                            "ez_mean_m",
                            "ez_std_m",
                            "roll_std_deg",
                            "pitch_std_deg",
                            "yaw_std_deg",
                            "roll_mse_deg2",
                            "pitch_mse_deg2",
                            "yaw_mse_deg2",
                            "effort",
                            "roll_mean_deg",
                            "pitch_mean_deg",
                            "yaw_mean_deg",
                            "est_x_mean_m",
                            "est_x_std_m",
                            "est_y_mean_m",
                            "est_y_std_m",
                            "est_ez_mean_m",
                            "est_ez_std_m",
                            "est_roll_mean_deg",
                            "est_roll_std_deg",
                            "est_pitch_mean_deg",
                            "est_pitch_std_deg",
                            "est_yaw_mean_deg",
                            "est_yaw_std_deg",
                            "roll_max_abs_deg",
                            "pitch_max_abs_deg",
                            "roll_max_abs_deg_worst_seed",
                            "pitch_max_abs_deg_worst_seed",
                            "est_lost_s",
                            "crashes"}) {
      EXPECT_TRUE(c.contains(key)) << name << " lacks " << key;
    }
    // The largest |angle| bounds the standard deviation; the worst seed bounds the mean.
    for (const char* a : {"roll", "pitch"}) {
      const double max = c[std::string(a) + "_max_abs_deg"].get<double>();
      EXPECT_GT(max, c[std::string(a) + "_std_deg"].get<double>()) << name;
      EXPECT_GE(c[std::string(a) + "_max_abs_deg_worst_seed"].get<double>(), max) << name;
    }
    EXPECT_EQ(c["est_lost_s"], 0.0) << name;  // truth is never lost
    // With truth feedback the estimate is the flight at the camera frames.
    EXPECT_NEAR(c["est_x_std_m"].get<double>(), c["x_std_m"].get<double>(),
                0.1 * c["x_std_m"].get<double>() + 1e-3)
        << name;
    EXPECT_EQ(c["failures"], 0) << name;
    EXPECT_LT(c["ez_std_m"].get<double>(), 0.05) << name;  // holds its height
  }
  EXPECT_GT(fs::file_size(dir / "rep/positions.png"), 10000u);
  EXPECT_GT(fs::file_size(dir / "rep/angles.png"), 10000u);
  EXPECT_GT(fs::file_size(dir / "rep/velocities.png"), 10000u);
}

namespace {
// A shell command's exit status and output (stdout and stderr).
int runShell(const std::string& cmd, std::string* out) {
  out->clear();
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return -1;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out->append(buf.data(), n);
  const int status = pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}
}  // namespace

TEST(CampaignScript, SixCellsThroughGnuParallelEqualOneCompare) {
  // scripts/campaign: the cells of --list-cells through GNU parallel (scripts/setup installs it),
  // then compare-merge; the merged JSON must be that of one `quadvio compare` over the same cells.
  std::string log;
  ASSERT_EQ(runShell("command -v parallel", &log), 0)
      << "GNU parallel is not installed (Debian package parallel; scripts/setup installs it)";
  const fs::path dir = scratchDir("campaign");
  const fs::path scn = shortHover(dir, 6.0);
  const std::string spec =
      "--scenario " + scn.string() + " --seeds 2 --estimators truth,kalman,complementary";
  const std::string script = std::string(QUADVIO_SOURCE_DIR) + "/scripts/campaign --quadvio " +
                             QUADVIO_BINARY + " --jobs 2 --out " + (dir / "camp").string();
  ASSERT_EQ(runShell(script + " -- " + spec + " --settle 2", &log), 0) << log;
  ASSERT_EQ(
      runQuadvio("compare " + spec + " --settle 2 --json " + (dir / "one.json").string(), &log), 0)
      << log;
  EXPECT_EQ(readFile(dir / "camp/cells.txt").size() > 0, true);
  auto one = nlohmann::json::parse(readFile(dir / "one.json"));
  auto merged = nlohmann::json::parse(readFile(dir / "camp/merged.json"));
  EXPECT_EQ(merged["cells"], 6);
  eraseTimes(&one);
  eraseTimes(&merged);
  EXPECT_EQ(one, merged);

  // A cell that fails is reported by name and nothing is merged; once its line is right,
  // --resume reruns only that cell.
  std::string cells = readFile(dir / "camp/cells.txt");
  const std::string good = scn.string() + ":2:kalman:features";
  const size_t at = cells.find(good);
  ASSERT_NE(at, std::string::npos) << cells;
  std::string bad_cells = cells;
  bad_cells.replace(at, good.size(), scn.string() + ":x:kalman:features");
  writeFile(dir / "bad_cells.txt", bad_cells);
  writeFile(dir / "good_cells.txt", cells);
  const std::string script2 = std::string(QUADVIO_SOURCE_DIR) + "/scripts/campaign --quadvio " +
                              QUADVIO_BINARY + " --jobs 2 --out " + (dir / "camp2").string();
  EXPECT_NE(
      runShell(script2 + " --cells " + (dir / "bad_cells.txt").string() + " -- --settle 2", &log),
      0);
  EXPECT_NE(log.find("FAILED cell " + scn.string() + ":x:kalman:features"), std::string::npos)
      << log;
  EXPECT_NE(log.find("nothing merged"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(dir / "camp2/merged.json"));
  ASSERT_EQ(runShell(script2 + " --resume --cells " + (dir / "good_cells.txt").string() +
                         " -- --settle 2",
                     &log),
            0)
      << log;
  // The joblog: 6 cells the first time, and the one rerun.
  const std::string joblog = readFile(dir / "camp2/joblog");
  EXPECT_EQ(std::count(joblog.begin(), joblog.end(), '\n'), 1 + 6 + 1) << joblog;
  auto merged2 = nlohmann::json::parse(readFile(dir / "camp2/merged.json"));
  eraseTimes(&merged2);
  EXPECT_EQ(one, merged2);
}
