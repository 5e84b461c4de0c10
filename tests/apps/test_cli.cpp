// The quadvio binary as a user runs it: help, version, dataset-info on the real recordings, and
// broken inputs that must end in a message and an exit status, never a signal.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "asl_fixtures.hpp"
#include "cli_runner.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using namespace quadvio::test;

namespace {

nlohmann::json readJson(const fs::path& p) {
  return nlohmann::json::parse(readFile(p));
}

/// `quadvio dataset-info DIR --json FILE`: the JSON it wrote; its printed output in `*output`.
nlohmann::json datasetInfo(const std::string& dir, std::string* output) {
  const fs::path json = scratchDir("json") / "info.json";
  const CliResult r = runCli("dataset-info " + dir + " --json " + json.string());
  *output = r.output;
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return r.exit_code == 0 ? readJson(json) : nlohmann::json::object();
}

}  // namespace

TEST(Cli, HelpAndVersion) {
  const CliResult h = runCli("--help");
  EXPECT_EQ(h.exit_code, 0);
  EXPECT_NE(h.output.find("dataset-info"), std::string::npos) << h.output;
  const CliResult v = runCli("--version");
  EXPECT_EQ(v.exit_code, 0);
  EXPECT_NE(v.output.find("quadvio 0."), std::string::npos) << v.output;
  const CliResult sub = runCli("dataset-info --help");
  EXPECT_EQ(sub.exit_code, 0);
  EXPECT_NE(sub.output.find("--json"), std::string::npos);
  const CliResult none = runCli("");
  EXPECT_NE(none.exit_code, 0);
  const CliResult bad = runCli("no-such-command");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_EQ(bad.signal, 0);
}

TEST(Cli, DatasetInfoOnTheMicroRecording) {
  QUADVIO_REQUIRE_DATA(microDataset());
  std::string output;
  const auto j = datasetInfo(microDataset(), &output);
  ASSERT_FALSE(j.empty());
  EXPECT_EQ(j["stereo_pairs"], 95);
  EXPECT_EQ(j["imu_samples"], 29120);
  EXPECT_EQ(j["groundtruth_poses"], 0);
  EXPECT_NEAR(j["camera_rate_hz"].get<double>(), 20.0, 0.01);
  EXPECT_NEAR(j["imu_rate_hz"].get<double>(), 200.0, 0.1);
  bool listed = false;
  for (const auto& p : j["problems"]) {
    const std::string s = p.get<std::string>();
    listed = listed || (s.find("4 listed image(s) missing") != std::string::npos &&
                        s.find("1403715278162142976.png") != std::string::npos);
  }
  EXPECT_TRUE(listed) << j.dump(2);
  EXPECT_NE(output.find("Stereo pairs: 95 at 20.00 Hz"), std::string::npos) << output;
}

TEST(Cli, DatasetInfoOnTheImuGroundTruthRecording) {
  QUADVIO_REQUIRE_DATA(imuGtDataset());
  std::string output;
  const auto j = datasetInfo(imuGtDataset(), &output);
  ASSERT_FALSE(j.empty());
  EXPECT_EQ(j["stereo_pairs"], 0);
  EXPECT_EQ(j["imu_samples"], 7999);
  EXPECT_EQ(j["groundtruth_poses"], 3340);
  EXPECT_NEAR(j["imu_rate_hz"].get<double>(), 200.0, 0.1);
  EXPECT_NE(output.find("(17 columns)"), std::string::npos) << output;
}

TEST(Cli, BrokenInputsExitWithAMessageNeverASignal) {
  QUADVIO_REQUIRE_DATA(microDataset());
  struct Case {
    std::string name;
    std::function<void(const fs::path& mav0)> breakIt;
    bool expect_error;   ///< non-zero exit; otherwise exit 0 with the problem listed
    std::string needle;  ///< in the output
  };
  const std::vector<Case> cases = {
      {"truncated_row",
       [](const fs::path& m) {
         std::string t = readFile(m / "imu0/data.csv");
         t.resize(t.size() - 40);
         writeFile(m / "imu0/data.csv", t);
       },
       false, "truncated final row"},
      {"truncated_mid_row",
       [](const fs::path& m) { replaceLine(m / "imu0/data.csv", 8, "1403715273297142976,0.1"); },
       true, "imu0/data.csv:8: expected 7 columns"},
      {"nan_value",
       [](const fs::path& m) {
         replaceLine(m / "imu0/data.csv", 6, "1403715273287142912,nan,0,0,0,0,9.8");
       },
       false, "NaN/Inf skipped"},
      {"backwards",
       [](const fs::path& m) {
         replaceLine(m / "imu0/data.csv", 6, "1403715273000000000,0,0,0,0,0,9.8");
       },
       false, "does not increase"},  // skipped and counted (strict: an error)
      {"missing_image",
       [](const fs::path& m) { fs::remove(m / "cam1/data/1403715273362142976.png"); }, false,
       "1403715273362142976.png"},
      {"empty_file", [](const fs::path& m) { writeFile(m / "cam0/data.csv", ""); }, true,
       "empty file"},
      {"garbage_bytes",
       [](const fs::path& m) {
         writeFile(m / "imu0/data.csv", std::string("\x89\x01\xff\xfe\x00garbage", 12));
       },
       true, "binary data"},
      {"undecodable_png",
       [](const fs::path& m) {
         const fs::path img = m / "cam0/data/1403715273312143104.png";
         std::string png = readFile(img);
         png.resize(png.size() / 3);
         writeFile(img, png);
       },
       false, "do not decode"},
      {"bad_yaml", [](const fs::path& m) { writeFile(m / "imu0/sensor.yaml", "rate_hz: [oops\n"); },
       true, "sensor.yaml"},
  };
  for (const Case& c : cases) {
    const fs::path dir = smallCopy(c.name);
    c.breakIt(dir / "mav0");
    const CliResult r = runCli("dataset-info " + dir.string());
    EXPECT_EQ(r.signal, 0) << c.name << ": killed by signal " << r.signal;
    if (c.expect_error) {
      EXPECT_GT(r.exit_code, 0) << c.name << ": " << r.output;
      EXPECT_NE(r.output.find("quadvio: error:"), std::string::npos) << c.name << ": " << r.output;
    } else {
      EXPECT_EQ(r.exit_code, 0) << c.name << ": " << r.output;
    }
    EXPECT_NE(r.output.find(c.needle), std::string::npos) << c.name << ": " << r.output;
    // --strict turns every skip into an error.
    if (!c.expect_error) {
      EXPECT_GT(runCli("dataset-info --strict " + dir.string()).exit_code, 0) << c.name;
    }
  }
}
