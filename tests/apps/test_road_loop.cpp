// The road laws in the closed loop over a bad stretch (issue 19, §6.3): road_follow_dark puts a
// dark patch across the road, so the road state goes lost for seconds. While it is lost the laws
// must hold level attitude and, on the ultrasonic altimeter, the altitude; nothing non-finite may
// appear; the road must be found again after the patch.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "cli_runner.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using namespace quadvio::test;

namespace {

using Row = std::map<std::string, std::string>;

std::vector<Row> readCsv(const fs::path& csv) {
  std::ifstream f(csv);
  std::string line;
  std::getline(f, line);
  std::vector<std::string> names;
  {
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) names.push_back(x);
  }
  std::vector<Row> out;
  while (std::getline(f, line)) {
    std::stringstream ss(line);
    Row r;
    size_t i = 0;
    for (std::string x; std::getline(ss, x, ',') && i < names.size(); ++i) r[names[i]] = x;
    out.push_back(r);
  }
  return out;
}

// The tilt (rad) of the truth's quaternion: the angle of z_B from z_W.
double tilt(double x, double y) {
  const double r22 = 1 - 2 * (x * x + y * y);  // cos(roll) cos(pitch)
  return std::acos(std::min(1.0, std::abs(r22)));
}

double longest(const std::vector<std::pair<double, double>>& spans) {
  double l = 0;
  for (const auto& [a, b] : spans) l = std::max(l, b - a);
  return l;
}

}  // namespace

TEST(RoadLoop, DarkPatchLostRoadHoldsLevelAndAltitudeThenRecovers) {
  const fs::path out = scratchDir("road_dark");
  std::string log;
  ASSERT_EQ(
      runQuadvio("sim --scenario road_follow_dark --estimator road -q --out " + out.string(), &log),
      0)
      << log;
  const std::vector<Row> road = readCsv(out / "road.csv");
  ASSERT_GT(road.size(), 400u);  // 42 s at 15 Hz
  double lost_from = -1, z_at_loss = 0, worst_dz = 0;
  bool in_lost = false;
  std::vector<std::pair<double, double>> spans;  // [from, to] of each lost stretch
  int lost = 0;
  bool ok_after = false;
  for (const Row& r : road) {
    for (const char* k : {"inv_omega_1_px", "inv_omega_rate_1_px_s", "varsigma_rate_px_s",
                          "forward_flow_px_s", "est_camera_z_m", "true_camera_z_m"}) {
      ASSERT_TRUE(std::isfinite(std::stod(r.at(k)))) << k << " at " << r.at("t_s");
    }
    const double t = std::stod(r.at("t_s"));
    const double z = std::stod(r.at("true_camera_z_m"));
    if (r.at("engaged") != "1") continue;
    if (r.at("state_status") == "lost") {
      if (lost_from < 0) lost_from = t;
      if (!in_lost) spans.push_back({t, t}), z_at_loss = z;
      in_lost = true;
      spans.back().second = t;
      ++lost;
      worst_dz = std::max(worst_dz, std::abs(z - z_at_loss));
    } else if (lost_from >= 0) {
      in_lost = false;
      if (r.at("state_status") == "ok") ok_after = true;
    }
  }
  // The truth's tilt while the road is lost, from 1 s into each stretch (to level out).
  double worst_tilt_deg = 0;
  for (const Row& g : readCsv(out / "groundtruth.csv")) {
    const double t = std::stod(g.at("#timestamp [ns]")) * 1e-9;
    bool inside = false;
    for (const auto& [a, b] : spans) inside = inside || (t >= a + 1.0 && t <= b);
    if (!inside) continue;
    worst_tilt_deg = std::max(worst_tilt_deg,
                              tilt(std::stod(g.at("q_x")), std::stod(g.at("q_y"))) * 180.0 / M_PI);
  }
  std::cout << "road lost from " << lost_from << " s in " << spans.size() << " stretches (" << lost
            << " frames, the longest " << longest(spans) << " s): camera height within " << worst_dz
            << " m of its value at each loss, "
            << "tilt at most " << worst_tilt_deg << " deg from 1 s after it\n";
  EXPECT_GT(lost, 30);        // the patch takes the road away for seconds
  EXPECT_LT(worst_dz, 0.15);  // before the altimeter hold: 1.2 m of climb
  EXPECT_LT(worst_tilt_deg, 3.0);
  EXPECT_TRUE(ok_after) << "the road was not found again after the patch";
}
