// `quadvio sim --faults FILE` over every shipped fault file (issue 18): the flight finishes,
// no estimate with a NaN or Inf reaches the controller (the loop boundary counts what it would
// have withheld), and the fault figures are printed.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "cli_runner.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using namespace quadvio::test;

TEST(FaultsCli, NoNonFiniteEstimateReachesTheControllerUnderAnyFault) {
  const fs::path dir = fs::path(QUADVIO_SOURCE_DIR) / "config" / "faults";
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".yaml") continue;
    ++files;
    // The window and one book filter (the other filters share its input path, BookFilterBase).
    for (const char* est : {"sliding_window", "kalman"}) {
      const std::string name = e.path().stem().string() + "_" + est;
      const fs::path out = scratchDir("faults_" + name);
      std::string log;
      // The shipped faults start at 20 s: 4 s of each.
      const int rc =
          runQuadvio("sim --scenario hover_faults --duration 24 --estimator " + std::string(est) +
                         " --faults " + e.path().string() + " -q --out " + out.string(),
                     &log);
      ASSERT_EQ(rc, 0) << name << ":\n" << log;
      EXPECT_NE(log.find("faults 20.0-"), std::string::npos) << name << ":\n" << log;
      std::ifstream f(out / "stats.json");
      const nlohmann::json j = nlohmann::json::parse(f);
      EXPECT_EQ(j["nonfinite_withheld"].get<int>(), 0) << name;
      EXPECT_FALSE(j["crashed"].get<bool>()) << name;
      // Every estimate in frames.csv is finite.
      std::ifstream fr(out / "frames.csv");
      std::string line;
      std::getline(fr, line);
      int rows = 0;
      while (std::getline(fr, line)) {
        std::stringstream ss(line);
        std::string c;
        for (int k = 0; std::getline(ss, c, ','); ++k) {
          if (k >= 2 && k <= 7) {  // p_x .. v_z of the estimate
            EXPECT_TRUE(std::isfinite(std::stod(c))) << name << ": " << line;
          }
        }
        ++rows;
      }
      EXPECT_GT(rows, 250) << name;
    }
  }
  EXPECT_EQ(files, 15);
}
