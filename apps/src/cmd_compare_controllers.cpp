// quadvio compare-controllers: the book's controller comparison (§6.2.4, Tables 6.1-6.3) in the
// simulated closed loop, over several noise seeds.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "closed_loop.hpp"
#include "commands.hpp"
#include "compare_report.hpp"
#include "config_paths.hpp"
#include "estimator_stack.hpp"
#include "evaluation.hpp"
#include "plot.hpp"
#include "quadvio/core/constants.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::apps {

namespace {

struct Options {
  std::string scenario;
  int seeds = 5;
  std::string estimator = "truth";
  std::vector<std::string> controllers = {"pd", "nested_saturation", "backstepping",
                                          "sliding_mode"};
  double settle_s = 10.0;
  std::string json_path;
  std::string report_dir;
};

// control::metricFields in the order; the issue's `effort` key is the mean |T - m g|
// (effort_thrust_N), with the torque half kept beside it. Then the Euler-angle means of the true
// flight (Table 6.1) and the Tables 6.1-6.2 statistics of the estimate the controller flew on
// (est_*, at the camera frames: the book's tables are of its own estimates).
std::vector<std::pair<std::string, double>> fields(const control::RunMetrics& m,
                                                   const ClosedLoopResult& r,
                                                   const sim::Scenario& scenario, Timestamp from) {
  auto f = control::metricFields(m);
  for (auto& [k, v] : f) {
    if (k == "effort_thrust_N") k = "effort";
  }
  const BookTableStats t = bookTableStats(r.samples, from);
  f.push_back({"roll_mean_deg", t.roll_mean_deg});
  f.push_back({"pitch_mean_deg", t.pitch_mean_deg});
  f.push_back({"yaw_mean_deg", t.yaw_mean_deg});
  // §6.1.6: "the pitch and roll angles remain in the interval (-1.5, 1.5) degrees": the largest
  // |roll| and |pitch| of the true flight after settling.
  double roll_max = 0.0, pitch_max = 0.0;
  for (const control::FlightSample& s : r.samples) {
    if (s.t_ns < from) continue;
    roll_max = std::max(roll_max, std::abs(s.rpy_rad.x()) * 180.0 / M_PI);
    pitch_max = std::max(pitch_max, std::abs(s.rpy_rad.y()) * 180.0 / M_PI);
  }
  f.push_back({"roll_max_abs_deg", roll_max});
  f.push_back({"pitch_max_abs_deg", pitch_max});
  // Seconds after settling the estimate the controller flew on said lost (e.g. the landing pad
  // out of view past its timeout: the laws then hold level attitude, docs/control.md).
  double lost_s = 0.0;
  for (size_t i = 1; i < r.estimate_vs_truth.size(); ++i) {
    const EstimatePair& p = r.estimate_vs_truth[i];
    if (p.truth.t_ns < from || p.estimate.status != StateEstimate::Status::kLost) continue;
    lost_s += toSeconds(p.truth.t_ns - r.estimate_vs_truth[i - 1].truth.t_ns);
  }
  f.push_back({"est_lost_s", lost_s});
  const std::vector<control::FlightSample> est =
      estimateFlightSamples(r.estimate_vs_truth, scenario);
  for (const auto& kv : bookTableFields(bookTableStats(est, from), "est_")) f.push_back(kv);
  return f;
}

// The first table prints the control::metricFields columns (its header below).
constexpr size_t kTruthFields = 14;

int run(const Options& o) {
  const sim::Scenario scenario = sim::loadScenario(resolveConfig("scenarios", o.scenario));
  if (o.settle_s >= scenario.duration_s) {
    throw Error("--settle " + std::to_string(o.settle_s) + " s leaves nothing of the " +
                std::to_string(scenario.duration_s) + " s scenario");
  }
  struct PerController {
    std::vector<std::pair<std::string, double>> mean;
    std::vector<std::pair<std::string, double>> worst;  // max over the seeds (max_abs keys)
    int failures = 0;
    int crashes = 0;
    ClosedLoopResult first;  // seed 0's run, for the plots
  };
  std::map<std::string, PerController> results;
  const int total = o.seeds * static_cast<int>(o.controllers.size());
  int done = 0;
  for (const std::string& name : o.controllers) {
    ClosedLoopOptions lo;
    lo.scenario = scenario;
    lo.controller = control::loadFlightControllerConfig(resolveConfig("controllers", name));
    lo.estimator = o.estimator;
    lo.config_dir = configDir();
    lo.camera_mode = estimatorKind(o.estimator) == EstimatorKind::kTruth ? CameraMode::kNone
                                                                         : CameraMode::kFeatures;
    lo.estimate_latency_ns = fromSeconds(defaultLatencyS(scenario, o.estimator));
    PerController pc;
    std::vector<double> sums;
    int used = 0;
    for (int k = 0; k < o.seeds; ++k) {
      lo.seed = scenario.seed + static_cast<std::uint64_t>(k);
      std::fprintf(stderr, "\rcompare-controllers: run %d/%d (%s, seed %llu)   ", ++done, total,
                   name.c_str(), static_cast<unsigned long long>(lo.seed));
      ClosedLoopResult r = runClosedLoop(lo);
      if (r.crashed) ++pc.crashes;
      if (r.crashed || !estimatesFinite(r.estimate_vs_truth)) {
        ++pc.failures;
      } else {
        const Timestamp from = fromSeconds(o.settle_s);
        const auto f = fields(
            control::computeRunMetrics(r.samples, scenario.vehicle.mass_kg, kGravity_m_s2, from), r,
            scenario, from);
        if (sums.empty()) sums.assign(f.size(), 0.0);
        for (size_t i = 0; i < f.size(); ++i) sums[i] += f[i].second;
        ++used;
        if (pc.mean.empty()) pc.mean = pc.worst = f;
        for (size_t i = 0; i < f.size(); ++i) {
          pc.worst[i].second = std::max(pc.worst[i].second, f[i].second);
        }
      }
      if (k == 0) pc.first = std::move(r);
    }
    for (size_t i = 0; i < pc.mean.size(); ++i) pc.mean[i].second = sums[i] / used;
    results[name] = std::move(pc);
  }
  std::fprintf(stderr, "\n");

  // Table: one row per controller (Tables 6.1 means, 6.2 standard deviations, 6.3 MSE).
  std::printf("scenario %s, %d seed(s), estimator %s, statistics after %.1f s\n",
              scenario.name.c_str(), o.seeds, o.estimator.c_str(), o.settle_s);
  std::printf("%-18s %9s %8s %9s %8s %9s %8s %8s %8s %8s %9s %9s %9s %8s %9s %4s\n", "controller",
              "x_mean_m", "x_std_m", "y_mean_m", "y_std_m", "ez_mean", "ez_std", "roll_sd",
              "pitch_sd", "yaw_sd", "roll_mse", "pitch_mse", "yaw_mse", "effort_N", "effort_Nm",
              "fail");
  for (const std::string& name : o.controllers) {
    const PerController& pc = results[name];
    std::printf("%-18s", name.c_str());
    if (pc.mean.empty()) {
      std::printf(" (every run crashed)");
    } else {
      for (size_t i = 0; i < kTruthFields && i < pc.mean.size(); ++i) {
        std::printf(" %9.5f", pc.mean[i].second);
      }
    }
    std::printf(" %4d\n", pc.failures);
  }
  // Tables 6.1-6.2 side by side: the true flight and the estimate (est, as the book computed
  // them), with the Euler-angle means.
  const char* book_keys[] = {"roll_mean_deg", "pitch_mean_deg", "yaw_mean_deg", "roll_std_deg",
                             "pitch_std_deg", "yaw_std_deg",    "x_mean_m",     "x_std_m",
                             "y_mean_m",      "y_std_m",        "ez_mean_m",    "ez_std_m"};
  std::printf("Tables 6.1-6.2: statistics of the true flight (truth) and of the estimate (est)\n");
  std::printf("%-24s", "controller");
  for (const char* k : book_keys) std::printf(" %14s", k);
  std::printf("\n");
  for (const std::string& name : o.controllers) {
    const PerController& pc = results[name];
    if (pc.mean.empty()) continue;
    for (const char* prefix_c : {"", "est_"}) {
      const std::string prefix = prefix_c;
      std::printf("%-24s", (name + (prefix.empty() ? " truth" : " est")).c_str());
      for (const char* k : book_keys) {
        double v = NAN;
        for (const auto& [key, x] : pc.mean) {
          if (key == prefix + k) v = x;
        }
        std::printf(" %14.5f", v);
      }
      std::printf("\n");
    }
  }

  std::printf("largest |roll|, |pitch| after settling (mean over the seeds / worst seed), deg\n");
  for (const std::string& name : o.controllers) {
    const PerController& pc = results[name];
    double v[4] = {NAN, NAN, NAN, NAN};
    for (size_t i = 0; i < pc.mean.size(); ++i) {
      if (pc.mean[i].first == "roll_max_abs_deg")
        v[0] = pc.mean[i].second, v[1] = pc.worst[i].second;
      if (pc.mean[i].first == "pitch_max_abs_deg")
        v[2] = pc.mean[i].second, v[3] = pc.worst[i].second;
    }
    double lost = NAN;
    for (const auto& [k, x] : pc.mean) {
      if (k == "est_lost_s") lost = x;
    }
    std::printf("%-18s roll %7.3f / %7.3f   pitch %7.3f / %7.3f   estimate lost %.1f s (mean)\n",
                name.c_str(), v[0], v[1], v[2], v[3], lost);
  }

  if (!o.json_path.empty()) {
    nlohmann::ordered_json j;
    j["scenario"] = scenario.name;
    j["seeds"] = o.seeds;
    j["estimator"] = o.estimator;
    j["settle_s"] = o.settle_s;
    for (const std::string& name : o.controllers) {
      nlohmann::ordered_json c;
      for (const auto& [k, v] : results[name].mean) c[k] = v;
      // The worst seed of the max_abs figures (the mean over seeds is above).
      for (const auto& [k, v] : results[name].worst) {
        if (k == "roll_max_abs_deg" || k == "pitch_max_abs_deg")
          c[k + std::string("_worst_seed")] = v;
      }
      c["failures"] = results[name].failures;
      c["crashes"] = results[name].crashes;
      j["controllers"][name] = c;
    }
    writeJsonFile(o.json_path, j);
  }
  if (!o.report_dir.empty()) {
    std::filesystem::create_directories(o.report_dir);
    // Figs. 6.9-6.12: positions and Euler angles of each controller (first seed).
    std::vector<Panel> pos(3), ang(3);
    const char* pos_names[3] = {"x [m]", "y [m]", "z [m]"};
    const char* ang_names[3] = {"roll [deg]", "pitch [deg]", "yaw [deg]"};
    for (int a = 0; a < 3; ++a) {
      pos[a] = {pos_names[a], "t [s]", pos_names[a], {}};
      ang[a] = {ang_names[a], "t [s]", ang_names[a], {}};
    }
    for (const std::string& name : o.controllers) {
      const auto& samples = results[name].first.samples;
      Series sp[3], sa[3];
      for (int a = 0; a < 3; ++a) sp[a].name = sa[a].name = name;
      for (const auto& s : samples) {
        const double t = toSeconds(s.t_ns);
        for (int a = 0; a < 3; ++a) {
          sp[a].x.push_back(t);
          sp[a].y.push_back(s.p_W_m[a]);
          sa[a].x.push_back(t);
          sa[a].y.push_back(s.rpy_rad[a] * 180.0 / M_PI);
        }
      }
      for (int a = 0; a < 3; ++a) {
        pos[a].series.push_back(sp[a]);
        ang[a].series.push_back(sa[a]);
      }
    }
    // Fig. 6.6: velocities (true, first seed).
    std::vector<Panel> vel(3);
    const char* vel_names[3] = {"v_x [m/s]", "v_y [m/s]", "v_z [m/s]"};
    for (int a = 0; a < 3; ++a) vel[a] = {vel_names[a], "t [s]", vel_names[a], {}};
    for (const std::string& name : o.controllers) {
      Series sv[3];
      for (int a = 0; a < 3; ++a) sv[a].name = name;
      for (const auto& g : results[name].first.ground_truth) {
        for (int a = 0; a < 3; ++a) {
          sv[a].x.push_back(toSeconds(g.t_ns));
          sv[a].y.push_back(g.v_W_m_s[a]);
        }
      }
      for (int a = 0; a < 3; ++a) vel[a].series.push_back(sv[a]);
    }
    plotPanels(o.report_dir + "/velocities.png",
               "Velocity per controller (" + scenario.name + ", true)", vel);
    plotPanels(o.report_dir + "/positions.png", "Position per controller (" + scenario.name + ")",
               pos);
    plotPanels(o.report_dir + "/angles.png", "Euler angles per controller (" + scenario.name + ")",
               ang);
    std::printf("report: %s/positions.png, %s/velocities.png, %s/angles.png\n",
                o.report_dir.c_str(), o.report_dir.c_str(), o.report_dir.c_str());
  }
  return 0;
}

void declareOptions(CLI::App& sub, Options& o) {
  sub.add_option("--scenario", o.scenario, "Scenario file or shipped name (e.g. hover)")
      ->required();
  sub.add_option("--seeds", o.seeds, "Number of noise seeds per controller")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  sub.add_option(
         "--estimator", o.estimator,
         "State source for the controllers (truth; pad or pad_kf on the pad scenarios, §6.2.4)")
      ->capture_default_str();
  sub.add_option("--controllers", o.controllers, "Subset of controllers to compare")
      ->delimiter(',');
  sub.add_option("--settle", o.settle_s, "Seconds of take-off transient left out of the figures")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub.add_option("--json", o.json_path, "Write the table as JSON");
  sub.add_option("--report", o.report_dir, "Write PNG figures (positions, Euler angles) here");
}

}  // namespace

Command bindCompareControllers(CLI::App& sub) {
  return bindCommand<Options>(sub, declareOptions, run);
}

}  // namespace quadvio::apps
