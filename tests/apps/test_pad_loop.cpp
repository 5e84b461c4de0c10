// The landing pad in the closed loop (issue 17, book §6.1): `quadvio sim --estimator pad` and
// `pad_kf` on rendered downward frames, the frontend's pad tracker and flow, the pad estimator and
// the PD law. pad_offset takes the pad out of the view and back: the prediction (6.9)-(6.10) must
// keep the position within 5 cm while it runs, and the loop must find the pad again.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_runner.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using namespace quadvio::test;

namespace {

struct Frame {
  double t_s = 0;
  std::string status, pad_status;
  double p[3] = {0, 0, 0}, true_p[3] = {0, 0, 0};
};

std::vector<Frame> readFrames(const fs::path& csv) {
  std::ifstream f(csv);
  std::string line;
  std::getline(f, line);
  std::map<std::string, size_t> col;
  {
    std::stringstream ss(line);
    size_t i = 0;
    for (std::string x; std::getline(ss, x, ',');) col[x] = i++;
  }
  std::vector<Frame> out;
  while (std::getline(f, line)) {
    std::vector<std::string> c;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) c.push_back(x);
    if (c.size() <= col.at("pad_status")) continue;  // no pad status: not a pad estimator's row
    Frame fr;
    fr.t_s = std::stod(c[col.at("t_s")]);
    fr.status = c[col.at("status")];
    fr.pad_status = c[col.at("pad_status")];
    const char* axes[3] = {"x", "y", "z"};
    for (int a = 0; a < 3; ++a) {
      fr.p[a] = std::stod(c[col.at(std::string("p_") + axes[a] + "_m")]);
      fr.true_p[a] = std::stod(c[col.at(std::string("true_p_") + axes[a] + "_m")]);
    }
    out.push_back(fr);
  }
  return out;
}

double horizontalError(const Frame& f) {
  return std::hypot(f.p[0] - f.true_p[0], f.p[1] - f.true_p[1]);
}

}  // namespace

TEST(PadLoop, PadOffsetPredictsWhileThePadIsOutOfViewAndRecovers) {
  for (const char* estimator : {"pad", "pad_kf"}) {
    const fs::path out = scratchDir(std::string("pad_offset_") + estimator);
    std::string log;
    ASSERT_EQ(runQuadvio(std::string("sim --scenario pad_offset --controller pd --estimator ") +
                             estimator + " -q --out " + out.string(),
                         &log),
              0)
        << log;
    const std::vector<Frame> fr = readFrames(out / "frames.csv");
    ASSERT_GT(fr.size(), 500u) << estimator;  // 40 s at 15 Hz
    // The longest stretch without a detection after take-off, and the error while predicted.
    double out_from = -1, longest = 0, longest_end = 0, worst_predicted = 0;
    int predicted = 0;
    for (const Frame& f : fr) {
      for (double v : {f.p[0], f.p[1], f.p[2]}) ASSERT_TRUE(std::isfinite(v)) << estimator;
      if (f.t_s < 5.0) continue;
      if (f.pad_status == "predicted") {
        ++predicted;
        worst_predicted = std::max(worst_predicted, horizontalError(f));
      }
      if (f.pad_status != "ok") {
        if (out_from < 0) out_from = f.t_s;
      } else if (out_from >= 0) {
        if (f.t_s - out_from > longest) longest = f.t_s - out_from, longest_end = f.t_s;
        out_from = -1;
      }
    }
    std::cout << estimator << ": pad out of view for " << longest << " s (back at " << longest_end
              << " s), " << predicted << " predicted frames, worst error while predicted "
              << worst_predicted << " m\n";
    EXPECT_GE(longest, 1.0) << estimator;   // the pad left the view for a while
    EXPECT_GT(predicted, 10) << estimator;  // and the prediction ran
    EXPECT_LE(worst_predicted, 0.05) << estimator;
    EXPECT_LT(out_from, 0.0) << estimator << ": the pad never came back";
    // Recovered: detected, tracking and back over the pad for the last 10 s.
    for (const Frame& f : fr) {
      if (f.t_s < 30.0) continue;
      EXPECT_EQ(f.pad_status, "ok") << estimator << " t " << f.t_s;
      EXPECT_EQ(f.status, "tracking") << estimator << " t " << f.t_s;
      EXPECT_LT(horizontalError(f), 0.02) << estimator << " t " << f.t_s;
      EXPECT_LT(std::hypot(f.true_p[0], f.true_p[1]), 0.25) << estimator << " t " << f.t_s;
    }
  }
}

TEST(PadLoop, PadEstimatorsNeedAPadAndAreListed) {
  std::string log;
  // hover's room has no pad: a clear error, not a flight on nothing.
  EXPECT_NE(runQuadvio("sim --scenario hover --estimator pad --duration 1 -q", &log), 0);
  EXPECT_NE(log.find("landing pad"), std::string::npos) << log;
  EXPECT_NE(runQuadvio("sim --scenario hover --estimator nope --duration 1 -q", &log), 0);
  EXPECT_NE(log.find("pad_kf"), std::string::npos) << log;  // in the list of available ones
}

TEST(PadLoop, CompareRunsThePadEstimatorsBesideTheOthers) {
  const fs::path dir = scratchDir("pad_cmp");
  std::string t = readFile(std::string(QUADVIO_SOURCE_DIR) + "/config/scenarios/pad_hover.yaml");
  t.replace(t.find("duration_s: 70"), 14, "duration_s: 14");
  for (const char* key : {"../vehicles/", "../sensors/"}) {
    t.replace(t.find(key), 3, std::string(QUADVIO_SOURCE_DIR) + "/config/");
  }
  writeFile(dir / "pad_short.yaml", t);
  std::string log;
  ASSERT_EQ(runQuadvio("compare --scenario " + (dir / "pad_short.yaml").string() +
                           " --seeds 1 --settle 5 --controller pd --estimators pad,pad_kf,kalman "
                           "--json " +
                           (dir / "c.json").string(),
                       &log),
            0)
      << log;
  const auto j = nlohmann::json::parse(readFile(dir / "c.json"));
  for (const char* name : {"pad", "pad_kf", "kalman"}) {
    const auto& e = j["estimators"][name];
    ASSERT_TRUE(e.is_object()) << name << "\n" << j.dump(1);
    EXPECT_EQ(e["failures"], 0) << name;
    EXPECT_LT(e["pos_rmse_m"].get<double>(), 0.1) << name;
  }
  // The pad estimators see the pad's position to about a centimetre (the frontend's accuracy).
  EXPECT_LT(j["estimators"]["pad"]["pos_rmse_m"].get<double>(), 0.03);
}
