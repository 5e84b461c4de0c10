// quadvio eval: absolute and relative trajectory errors of an estimate against ground truth
// (docs/evaluation.md). The maths is core's trajectory_eval; this file reads, prints and plots.
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "commands.hpp"
#include "evaluation.hpp"
#include "plot.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/core/trajectory_eval.hpp"

namespace quadvio::apps {

namespace {

struct EvalCliOptions {
  std::string gt_path;
  std::string est_path;
  std::string align = "se3";
  double max_dt_s = 0.02;
  std::vector<double> rpe_lengths_m;
  std::string json_path;
  std::string plot_dir;
};

void writePlots(const std::string& dir, const EvalResult& r, const std::string& align) {
  std::filesystem::create_directories(dir);
  Series gt{"ground truth", {}, {}}, est{"estimate (" + align + "-aligned)", {}, {}};
  Series e_t{"translation error [m]", {}, {}}, e_r{"rotation error [deg]", {}, {}};
  const Timestamp t0 = r.t_ns.front();
  for (size_t i = 0; i < r.t_ns.size(); ++i) {
    gt.x.push_back(r.p_gt_W[i].x());
    gt.y.push_back(r.p_gt_W[i].y());
    est.x.push_back(r.p_est_W[i].x());
    est.y.push_back(r.p_est_W[i].y());
    const double t = toSeconds(r.t_ns[i] - t0);
    e_t.x.push_back(t);
    e_t.y.push_back(r.trans_err_m[i]);
    e_r.x.push_back(t);
    e_r.y.push_back(r.rot_err_deg[i]);
  }
  plotPanels(dir + "/top_view.png", "Top view (x-y of W)",
             {Panel{"trajectories", "x [m]", "y [m]", {gt, est}}}, 900, 800);
  plotPanels(dir + "/error_over_time.png", "Absolute error over time",
             {Panel{"translation", "t [s]", "m", {e_t}}, Panel{"rotation", "t [s]", "deg", {e_r}}});
}

int run(const EvalCliOptions& o) {
  EvalOptions eo;
  eo.align = parseAlignMode(o.align);
  eo.max_dt_ns = fromSeconds(o.max_dt_s);
  eo.rpe_lengths_m = o.rpe_lengths_m;
  const std::vector<StampedPose> gt = loadTrajectoryAnyFormat(o.gt_path);
  const std::vector<StampedPose> est = loadTrajectoryAnyFormat(o.est_path);
  const EvalResult r = evaluateTrajectories(gt, est, eo);

  std::printf("pairs: %zu of %zu estimated poses (max dt %.3f s), ground-truth length %.3f m\n",
              r.pairs, est.size(), o.max_dt_s, r.gt_length_m);
  const Vec3 rpy = rollPitchYawFromRotation(r.alignment.R_W_V) * (180.0 / M_PI);
  std::printf("alignment %s: scale %.6f, roll/pitch/yaw %.3f %.3f %.3f deg, t %.4f %.4f %.4f m\n",
              o.align.c_str(), r.alignment.scale, rpy.x(), rpy.y(), rpy.z(), r.alignment.t_W_V.x(),
              r.alignment.t_W_V.y(), r.alignment.t_W_V.z());
  std::printf("ATE [m]: rmse %.6f, mean %.6f, median %.6f, max %.6f\n", r.ate_rmse_m, r.ate_mean_m,
              r.ate_median_m, r.ate_max_m);
  std::printf("rotation [deg]: rmse %.4f\n", r.rot_rmse_deg);
  for (const RpeResult& e : r.rpe) {
    std::printf("RPE over %.2f m (%d sub-trajectories): %.3f %%, %.5f deg/m\n", e.length_m, e.count,
                e.trans_pct, e.rot_deg_per_m);
  }
  if (r.rpe.empty()) std::printf("RPE: none (ground truth shorter than 0.1 m)\n");

  if (!o.json_path.empty()) {
    nlohmann::ordered_json j;
    j["pairs"] = r.pairs;
    j["ate_rmse_m"] = r.ate_rmse_m;
    j["ate_mean_m"] = r.ate_mean_m;
    j["ate_median_m"] = r.ate_median_m;
    j["ate_max_m"] = r.ate_max_m;
    j["rot_rmse_deg"] = r.rot_rmse_deg;
    j["rpe"] = nlohmann::ordered_json::array();
    for (const RpeResult& e : r.rpe) {
      nlohmann::ordered_json x;
      x["length_m"] = e.length_m;
      x["trans_pct"] = e.trans_pct;
      x["rot_deg_per_m"] = e.rot_deg_per_m;
      x["count"] = e.count;
      j["rpe"].push_back(x);
    }
    j["align"] = o.align;
    j["scale"] = r.alignment.scale;
    j["gt_length_m"] = r.gt_length_m;
    writeJsonFile(o.json_path, j);
  }
  if (!o.plot_dir.empty()) {
    writePlots(o.plot_dir, r, o.align);
    std::printf("plots: %s/top_view.png, %s/error_over_time.png\n", o.plot_dir.c_str(),
                o.plot_dir.c_str());
  }
  return 0;
}

void declareOptions(CLI::App& sub, EvalCliOptions& o) {
  sub.add_option("--gt", o.gt_path,
                 "Ground truth: TUM file, EuRoC ground-truth CSV, or an ASL folder holding one")
      ->required();
  sub.add_option("--est", o.est_path, "Estimate: TUM file (or EuRoC CSV)")->required();
  sub.add_option("--align", o.align,
                 "se3 (rotation + translation), sim3 (+ scale), posyaw (yaw + translation, for "
                 "VIO), none")
      ->check(CLI::IsMember({"se3", "sim3", "posyaw", "none"}))
      ->capture_default_str();
  sub.add_option("--max-dt", o.max_dt_s, "Max time difference of an associated pair [s]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub.add_option("--rpe-lengths", o.rpe_lengths_m,
                 "Sub-trajectory lengths [m] for relative errors (default: 10,20,30,40,50 % of "
                 "the ground truth's length)")
      ->delimiter(',')
      ->check(CLI::PositiveNumber);
  sub.add_option("--json", o.json_path, "Write the figures as JSON to this file");
  sub.add_option("--plot", o.plot_dir,
                 "Write top_view.png and error_over_time.png into this folder");
}

}  // namespace

Command bindEval(CLI::App& sub) {
  return bindCommand<EvalCliOptions>(sub, declareOptions, run);
}

}  // namespace quadvio::apps
