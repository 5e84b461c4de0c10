// quadvio run: a recorded EuRoC/ASL dataset (real, or saved by quadvio sim) through the frontend
// and one estimator; writes the body trajectory as TUM and a stats JSON (docs/evaluation.md).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "commands.hpp"
#include "config_paths.hpp"
#include "dataset_runner.hpp"
#include "evaluation.hpp"
#include "quadvio/calib/rig_io.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::apps {

namespace {

struct RunCliOptions {
  std::string dataset;
  std::string rig;
  std::string config;
  std::string frontend_config;
  std::string estimator;
  std::string out;
  std::string stats;
  std::string covariance;
  bool realtime = false;
  double realtime_speed = 1.0;
  int threads = 1;
  bool quiet = false;
};

// One row per trajectory pose: the time and the upper triangle (row by row) of the covariance's
// position / rotation (right perturbation, rad) / velocity block, the order of StateEstimate.
void writeCovariances(const std::string& path, const DatasetRunResult& r) {
  std::ofstream f(path);
  if (!f) throw Error(path + ": cannot open for writing");
  const char* names[9] = {"p_x", "p_y", "p_z", "th_x", "th_y", "th_z", "v_x", "v_y", "v_z"};
  f << "# covariance of each pose in the trajectory: upper triangle of the 9x9 block (position m, "
       "rotation rad as a right perturbation, velocity m/s); poses without one are left out\n";
  f << "timestamp_s";
  for (int i = 0; i < 9; ++i) {
    for (int j = i; j < 9; ++j) f << ",P_" << names[i] << "_" << names[j];
  }
  f << "\n";
  char buf[64];
  for (size_t k = 0; k < r.trajectory.size() && k < r.covariances.size(); ++k) {
    if (!r.covariances[k]) continue;
    f << formatSeconds(r.trajectory[k].t_ns);
    for (int i = 0; i < 9; ++i) {
      for (int j = i; j < 9; ++j) {
        std::snprintf(buf, sizeof(buf), ",%.9g", (*r.covariances[k])(i, j));
        f << buf;
      }
    }
    f << "\n";
  }
  if (!f) throw Error(path + ": write failed");
}

int run(const RunCliOptions& o) {
  DatasetRunOptions ro;
  // Estimator: --estimator, else the --config file's `estimator:` key, else the default.
  ro.estimator = o.estimator;
  if (ro.estimator.empty() && !o.config.empty()) {
    const ConfigNode root = ConfigNode::loadFile(o.config);
    if (root.has("estimator")) ro.estimator = root.getString("estimator");
  }
  if (ro.estimator.empty()) ro.estimator = defaultRunEstimator();
  const auto names = runEstimatorNames();
  if (std::find(names.begin(), names.end(), ro.estimator) == names.end()) {
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    throw Error("estimator '" + ro.estimator + "': expected one of " + list);
  }
  if (ro.estimator != "vo") {
    ro.estimator_config = o.config.empty() ? resolveConfig("estimators", ro.estimator) : o.config;
  } else if (!o.config.empty()) {
    throw Error("--config " + o.config + ": the vo estimator takes no configuration");
  }
  if (!o.frontend_config.empty())
    ro.frontend = frontend::FrontendOptions::loadFile(o.frontend_config);
  ro.realtime = o.realtime;
  ro.realtime_speed = o.realtime_speed;
  ro.threads = o.threads;
  ro.covariance = !o.covariance.empty();
  if (!o.quiet) {
    ro.progress = [](size_t done, size_t total, double t_s) {
      if (done % 20 == 0 || done == total) {
        std::fprintf(stderr, "\rrun: frame %zu / %zu, t %.2f s", done, total, t_s);
        if (done == total) std::fprintf(stderr, "\n");
      }
    };
  }

  const AslDataset ds = AslDataset::open(o.dataset);
  if (!ds.hasCam0() || !ds.hasCam1()) {
    throw Error(o.dataset + ": no " + std::string(ds.hasCam0() ? "cam1" : "cam0") +
                " folder: quadvio run needs a stereo pair (cam0 and cam1)");
  }
  for (const auto& p : ds.report().problems) std::cerr << "dataset: " << p << "\n";
  calib::StereoRig rig;
  if (!o.rig.empty()) {
    rig = calib::loadStereoRig(o.rig);
  } else {
    rig = calib::importEurocRig(ds.root() + "/cam0/sensor.yaml", ds.root() + "/cam1/sensor.yaml");
  }
  std::cerr << "run: " << ds.stereoPairs().size() << " stereo pairs, " << ds.imu().size()
            << " IMU samples, " << ds.ranges().size() << " range samples; estimator "
            << ro.estimator << (ro.estimator_config.empty() ? "" : " (" + ro.estimator_config + ")")
            << (o.realtime ? ", paced to the recording's clock" : "")
            << (o.covariance.empty() ? "" : "; covariances to " + o.covariance) << "\n";

  const DatasetRunResult r = runDataset(ds, rig, ro);
  writeTum(o.out, r.trajectory);
  if (!o.covariance.empty()) writeCovariances(o.covariance, r);

  const double rtf = r.wall_s > 0 ? r.recording_s / r.wall_s : 0.0;
  const auto [fe_med, fe_p99] = medianAndP99(r.frontend_ms);
  const auto [be_med, be_p99] = medianAndP99(r.backend_ms);
  std::printf("frames: %d of %d processed, %d dropped, %d waiting for IMU, %d unreadable\n",
              r.frames, r.frames_total, r.frames_dropped, r.frames_waiting_for_imu,
              r.frames_unreadable);
  if (r.init_t_s) {
    std::printf("initialised %.3f s after the first image; %zu poses written to %s\n", *r.init_t_s,
                r.trajectory.size(), o.out.c_str());
  } else {
    std::printf("never initialised; an empty trajectory written to %s\n", o.out.c_str());
    for (const auto& why : r.init_failures) std::printf("  not initialised at %s\n", why.c_str());
  }
  std::printf("wall %.3f s for %.3f s of recording: %.2fx real time\n", r.wall_s, r.recording_s,
              rtf);
  std::printf("frontend %.2f ms median, %.2f ms p99; backend %.3f ms median, %.3f ms p99\n", fe_med,
              fe_p99, be_med, be_p99);
  std::printf("status:");
  for (const auto& [k, v] : r.status_counts) std::printf(" %s %d", k.c_str(), v);
  std::printf("\n");

  if (!o.stats.empty()) {
    nlohmann::ordered_json j;
    j["frames"] = r.frames;
    j["frames_dropped"] = r.frames_dropped;
    j["threads"] = o.threads;
    j["wall_s"] = r.wall_s;
    j["realtime_factor"] = rtf;
    j["frontend_ms"] = medianP99Json(r.frontend_ms);
    j["backend_ms"] = medianP99Json(r.backend_ms);
    j["decode_ms"] = medianP99Json(r.decode_ms);
    nlohmann::ordered_json stages = nlohmann::ordered_json::object();
    for (const auto& [name, v] : r.backend_stage_ms) stages[name] = medianP99Json(v);
    j["backend_stage_ms"] = stages;
    j["init_t_s"] = r.init_t_s ? nlohmann::ordered_json(*r.init_t_s) : nlohmann::ordered_json();
    j["status_counts"] = r.status_counts;
    j["estimator"] = r.estimator;
    j["covariance"] = !o.covariance.empty();
    j["frames_total"] = r.frames_total;
    j["frames_waiting_for_imu"] = r.frames_waiting_for_imu;
    j["frames_unreadable"] = r.frames_unreadable;
    j["poses"] = r.trajectory.size();
    j["recording_s"] = r.recording_s;
    j["vo_status_counts"] = r.vo_status_counts;
    j["init_failures"] = r.init_failures;
    j["gravity_accel_B_m_s2"] = {r.gravity_accel_B_m_s2.x(), r.gravity_accel_B_m_s2.y(),
                                 r.gravity_accel_B_m_s2.z()};
    const AslReadReport& rep = ds.report();
    j["dataset"] = {{"images_missing", rep.images_missing},
                    {"images_undecodable", rep.images_undecodable},
                    {"frames_unmatched", rep.frames_unmatched},
                    {"rows_truncated", rep.rows_truncated},
                    {"rows_nonfinite", rep.rows_nonfinite},
                    {"rows_duplicate", rep.rows_duplicate},
                    {"rows_out_of_order", rep.rows_out_of_order},
                    {"imu_gaps", rep.imu_gaps.size()},
                    {"problems", rep.problems}};
    writeJsonFile(o.stats, j);
  }
  return 0;
}

void declareOptions(CLI::App& sub, RunCliOptions& o) {
  sub.add_option("--dataset", o.dataset, "ASL folder (holding mav0/, or mav0/ itself)")->required();
  sub.add_option("--rig", o.rig,
                 "Stereo rig file (default: imported from the dataset's cam0/cam1 sensor.yaml)");
  std::string names;
  for (const auto& n : runEstimatorNames()) names += (names.empty() ? "" : ", ") + n;
  sub.add_option("--estimator", o.estimator,
                 "One of " + names + " (default: " + defaultRunEstimator() + ")");
  sub.add_option("--config", o.config,
                 "Estimator configuration file (default: the shipped estimators/<name>.yaml; its "
                 "`estimator:` key picks the estimator when --estimator is absent)");
  sub.add_option("--frontend-config", o.frontend_config,
                 "YAML file with a `frontend:` mapping (docs/frontend.md); default options if "
                 "absent");
  sub.add_option("--out", o.out, "Trajectory output, TUM (t x y z qx qy qz qw, T_W_B)")->required();
  sub.add_option("--stats", o.stats, "Write run statistics as JSON to this file");
  sub.add_option("--covariance", o.covariance,
                 "Write each pose's 9x9 position/rotation/velocity covariance (upper triangle) "
                 "as CSV to this file; without it the sliding window skips computing it");
  CLI::Option* rt =
      sub.add_flag("--realtime", o.realtime,
                   "Pace the input to the recording's clock and drop (and count) frames that "
                   "cannot be processed in time");
  sub.add_option("--realtime-speed", o.realtime_speed,
                 "With --realtime: play the recording this many times faster than it was recorded")
      ->needs(rt)
      ->check(CLI::Range(0.01, 10000.0))
      ->capture_default_str();
  sub.add_option("--threads", o.threads,
                 "Pipeline threads: 1 runs everything in one thread; 2 runs the frontend in a "
                 "thread of its own beside decoding and the estimator; 3 decodes, tracks and "
                 "estimates each in its own thread. The output is the same for every count; "
                 "--realtime needs 1")
      ->check(CLI::Range(1, 3))
      ->capture_default_str();
  sub.add_flag("-q,--quiet", o.quiet, "No progress line");
}

}  // namespace

Command bindRun(CLI::App& sub) {
  return bindCommand<RunCliOptions>(sub, declareOptions, run);
}

}  // namespace quadvio::apps
