// quadvio compare: the book's estimator comparison (§7.2.4, Tables 7.1-7.2) with one more
// contestant, in the simulated closed loop on identical sensor noise, against ground truth.
// --mode features projects landmarks with pixel noise; --mode images renders the stereo pair and
// runs the real frontend (tracker and the book VO, §7.1.4) on it.
// quadvio compare --cell runs one cell (scenario x seed x estimator x mode) and writes it as JSON;
// quadvio compare-merge turns cell files into the same table, JSON and report as one compare run
// (docs/campaigns.md). Both paths go through the same cell JSON, so they agree by construction.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "closed_loop.hpp"
#include "commands.hpp"
#include "compare_report.hpp"
#include "config_paths.hpp"
#include "estimator_stack.hpp"
#include "plot.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/core/trajectory_eval.hpp"
#include "quadvio/version.hpp"

namespace quadvio::apps {

namespace {

using Json = nlohmann::ordered_json;

// Format tag of a cell file; bump when the layout changes.
// 2: the set-up carries the camera mode, the cell the frontend's per-frame times.
// 3: the cell carries the build (version and id) and the hash of its configuration files.
constexpr int kCellFormat = 3;

struct Options {
  std::string scenario;
  int seeds = 3;
  std::vector<std::string> estimators;
  std::string controller = "nested_saturation";
  int jobs = 1;
  double settle_s = 10.0;
  double latency_ms = -1.0;
  bool open_loop = false;
  std::string mode = "features";  // camera simulation: features | images
  int render_threads = 1;         // images mode: same images with 1 or 2
  std::string frontend_config;    // empty: the camera mode's file in config/frontend/
  std::string cell;               // SCENARIO:SEED:ESTIMATOR[:MODE]
  bool list_cells = false;        // print the cells of the campaign, one --cell argument a line
  bool mode_given = false;        // --mode on the command line (a cell's own mode must agree)
  std::string json_path;
  std::string report_dir;
};

struct MergeOptions {
  std::vector<std::string> cells;
  std::string json_path;
  std::string report_dir;
};

// Per-run figures: the keys, in table order.
const std::vector<std::string>& runKeys() {
  static const std::vector<std::string> k = {
      "vel_rmse_mps", "pos_rmse_m", "ate_m", "x_mean_m", "x_std_m", "y_mean_m", "y_std_m",
      "ez_mean_m", "ez_std_m", "roll_std_deg", "pitch_std_deg", "yaw_std_deg", "nees_pos",
      "roll_mean_deg", "pitch_mean_deg", "yaw_mean_deg",
      // Statistics of the estimate, as the book computed Tables 7.1-7.2 (it had no ground truth).
      "est_x_mean_m", "est_x_std_m", "est_y_mean_m", "est_y_std_m", "est_ez_mean_m", "est_ez_std_m",
      "est_roll_mean_deg", "est_roll_std_deg", "est_pitch_mean_deg", "est_pitch_std_deg",
      "est_yaw_mean_deg", "est_yaw_std_deg"};
  return k;
}

// Columns of a cell's time series (one row per camera frame once the estimator reports a state).
const std::vector<std::string>& seriesColumns() {
  static const std::vector<std::string> c = {
      "t_s",          "p_x_m",        "p_y_m",        "p_z_m",         "v_x_m_s",
      "v_y_m_s",      "v_z_m_s",      "true_p_x_m",   "true_p_y_m",    "true_p_z_m",
      "true_v_x_m_s", "true_v_y_m_s", "true_v_z_m_s", "true_roll_deg", "true_pitch_deg",
      "true_yaw_deg", "setpoint_z_m"};
  return c;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t i = static_cast<size_t>(std::min<double>(v.size() - 1, std::floor(q * v.size())));
  return v[i];
}

// A double as JSON: NaN (a figure that does not exist) is null.
Json number(double v) {
  return std::isfinite(v) ? Json(v) : Json(nullptr);
}
double fromJson(const Json& j) {
  return j.is_number() ? j.get<double>() : NAN;
}

// 64-bit FNV-1a: a fingerprint of files (not a cryptographic hash: it tells builds and
// configurations apart, it does not guard against forgery).
std::uint64_t fnv1a64(const std::string& bytes, std::uint64_t h = 1469598103934665603ull) {
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}
std::string hex64(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(v));
  return buf;
}
std::string readBytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot read (to fingerprint it)");
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

// What produced a cell: the build (its version string and a fingerprint of the running binary,
// so two builds of one commit with different compilers or flags differ too) and every
// configuration file the run reads (scenario, vehicle, sensors, rig, replay track, controller,
// frontend, the estimators' files), each fingerprinted; the configuration's hash covers them all.
struct Provenance {
  std::string version = QUADVIO_BUILD_VERSION;
  std::string build_id;
  std::vector<std::pair<std::string, std::string>> files;  // role, path
  std::vector<std::string> file_hashes;
  std::string config_hash;
};

Provenance makeProvenance(const sim::Scenario& sc, const std::string& controller_file,
                          const std::string& frontend_file) {
  Provenance p;
  p.build_id = hex64(fnv1a64(readBytes("/proc/self/exe")));
  p.files = {{"scenario", sc.file},
             {"vehicle", sc.vehicle_file},
             {"sensors", sc.sensors_file},
             {"rig", sc.sensors.camera.rig_file}};
  if (sc.kind == "replay") p.files.push_back({"trajectory", sc.trajectory_file});
  p.files.push_back({"controller", controller_file});
  p.files.push_back({"frontend", frontend_file});
  // Every estimator's file, whichever the cell runs: one hash for all cells of a campaign.
  for (const auto& n : estimatorNames()) {
    const std::string f = configDir() + "/estimators/" + n + ".yaml";
    if (std::filesystem::is_regular_file(f)) p.files.push_back({"estimator " + n, f});
  }
  std::uint64_t all = fnv1a64("quadvio config");
  for (const auto& [role, path] : p.files) {
    const std::string h = hex64(fnv1a64(readBytes(path)));
    p.file_hashes.push_back(h);
    all = fnv1a64(role + "=" + h + ";", all);
  }
  p.config_hash = hex64(all);
  return p;
}

Json provenanceFilesJson(const Provenance& p) {
  Json files = Json::array();
  for (size_t i = 0; i < p.files.size(); ++i) {
    files.push_back(
        {{"role", p.files[i].first}, {"path", p.files[i].second}, {"fnv1a64", p.file_hashes[i]}});
  }
  return files;
}

// Everything a cell's figures depend on besides its seed and estimator: cells merge only when
// these agree.
struct Setup {
  sim::Scenario scenario;
  control::FlightControllerConfig controller;
  double latency_s = 0.0;
  double settle_s = 10.0;
  bool open_loop = false;
  std::string camera_mode = "features";
  std::string frontend_config;
  int render_threads = 1;  // not part of the set-up's identity: the images do not depend on it
  Provenance provenance;
};

Setup makeSetup(const std::string& scenario, const std::string& mode, const Options& o) {
  Setup s;
  s.scenario = sim::loadScenario(resolveConfig("scenarios", scenario));
  if (o.open_loop && s.scenario.kind != "replay") {
    throw Error("--open-loop needs a replay scenario (kind: replay), e.g. replay_v1_02; '" +
                s.scenario.name + "' is " + s.scenario.kind);
  }
  if (!o.open_loop && s.scenario.kind == "replay") {
    throw Error("scenario '" + s.scenario.name + "' is a replay: pass --open-loop");
  }
  const std::string controller_file = resolveConfig("controllers", o.controller);
  s.controller = control::loadFlightControllerConfig(controller_file);
  s.latency_s = o.latency_ms >= 0 ? o.latency_ms * 1e-3 : 1.0 / s.scenario.sensors.camera.rate_hz;
  s.settle_s = o.settle_s;
  s.open_loop = o.open_loop;
  s.camera_mode = mode;
  s.frontend_config = o.frontend_config;
  s.render_threads = o.render_threads;
  s.provenance = makeProvenance(s.scenario, controller_file,
                                frontendConfigPath(configDir(), o.frontend_config, mode));
  return s;
}

Json setupJson(const Setup& s) {
  Json j;
  j["scenario"] = s.scenario.name;
  j["controller"] = s.controller.lawName();
  j["latency_s"] = s.latency_s;
  j["settle_s"] = s.settle_s;
  j["open_loop"] = s.open_loop;
  j["camera_mode"] = s.camera_mode;
  j["frontend_config"] = s.frontend_config;
  return j;
}

void checkEstimatorName(const std::string& n) {
  const auto available = estimatorNames();
  if (std::find(available.begin(), available.end(), n) == available.end()) {
    std::string list;
    for (const auto& a : available) list += (list.empty() ? "" : ", ") + a;
    throw Error("unknown estimator '" + n + "' (available: " + list + ")");
  }
}

// One closed-loop (or replayed) run and its figures, as the cell JSON that compare-merge reads.
Json runCell(const Setup& s, const std::string& estimator, std::uint64_t seed) {
  ClosedLoopOptions lo;
  lo.scenario = s.scenario;
  lo.seed = seed;
  lo.controller = s.controller;
  lo.estimator = estimator;
  lo.config_dir = configDir();
  lo.camera_mode = s.camera_mode;
  lo.render_threads = s.render_threads;
  lo.frontend_config = s.frontend_config;
  lo.estimate_latency_ns = fromSeconds(s.latency_s);
  const ClosedLoopResult r = runClosedLoop(lo);

  const Timestamp from = fromSeconds(s.settle_s);
  const control::RunMetrics m =
      control::computeRunMetrics(r.samples, s.scenario.vehicle.mass_kg, 9.81, from);
  std::map<std::string, double> v = {
      {"x_mean_m", m.x_mean_m},         {"x_std_m", m.x_std_m},
      {"y_mean_m", m.y_mean_m},         {"y_std_m", m.y_std_m},
      {"ez_mean_m", m.ez_mean_m},       {"ez_std_m", m.ez_std_m},
      {"roll_std_deg", m.roll_std_deg}, {"pitch_std_deg", m.pitch_std_deg},
      {"yaw_std_deg", m.yaw_std_deg}};
  // Euler-angle means of the true flight (Table 7.1), over the same samples as m.
  const BookTableStats truth_stats = bookTableStats(r.samples, from);
  v["roll_mean_deg"] = truth_stats.roll_mean_deg;
  v["pitch_mean_deg"] = truth_stats.pitch_mean_deg;
  v["yaw_mean_deg"] = truth_stats.yaw_mean_deg;
  // The same statistics of the estimate at the camera frames (position and attitude as the
  // estimator reports them, against the set-point of the time), as the book computed its tables.
  const std::vector<control::FlightSample> est_samples =
      estimateFlightSamples(r.estimate_vs_truth, s.scenario);
  for (const auto& [k, x] : bookTableFields(bookTableStats(est_samples, from), "est_")) v[k] = x;
  // Estimate against truth at the frames, once the estimator reports a state.
  double sq_p = 0, sq_v = 0, nees = 0, worst = 0;
  int n = 0, n_nees = 0;
  bool non_finite = false;
  std::vector<StampedPose> gt, est;
  std::vector<std::vector<double>> series(seriesColumns().size());
  for (const EstimatePair& p : r.estimate_vs_truth) {
    if (p.estimate.status == StateEstimate::Status::kNotInitialised) continue;
    const Vec3 pe = p.estimate.T_W_B.translation(), pt = p.truth.T_W_B.translation();
    const Vec3 rpy = rollPitchYawFromRotation(p.truth.T_W_B.rotationMatrix()) * 180.0 / M_PI;
    const double t_s = toSeconds(p.truth.t_ns);
    const double row[] = {t_s,
                          pe.x(),
                          pe.y(),
                          pe.z(),
                          p.estimate.v_W_m_s.x(),
                          p.estimate.v_W_m_s.y(),
                          p.estimate.v_W_m_s.z(),
                          pt.x(),
                          pt.y(),
                          pt.z(),
                          p.truth.v_W_m_s.x(),
                          p.truth.v_W_m_s.y(),
                          p.truth.v_W_m_s.z(),
                          rpy.x(),
                          rpy.y(),
                          rpy.z(),
                          s.scenario.setpointAt(t_s).p_W_m.z()};
    for (size_t c = 0; c < series.size(); ++c) series[c].push_back(row[c]);
    if (p.truth.t_ns < from) continue;
    const Vec3 dp = pe - pt;
    if (!dp.allFinite()) {
      non_finite = true;
      continue;
    }
    sq_p += dp.squaredNorm();
    sq_v += (p.estimate.v_W_m_s - p.truth.v_W_m_s).squaredNorm();
    worst = std::max(worst, dp.norm());
    ++n;
    if (p.estimate.covariance) {
      const Mat3 P = p.estimate.covariance->topLeftCorner<3, 3>();
      nees += dp.dot(P.ldlt().solve(dp));
      ++n_nees;
    }
    gt.push_back({p.truth.t_ns, p.truth.T_W_B});
    est.push_back({p.estimate.t_ns, p.estimate.T_W_B});
  }
  v["pos_rmse_m"] = n ? std::sqrt(sq_p / n) : NAN;
  v["vel_rmse_mps"] = n ? std::sqrt(sq_v / n) : NAN;
  v["nees_pos"] = n_nees ? nees / n_nees : NAN;
  v["ate_m"] = NAN;
  if (gt.size() >= 3) {
    EvalOptions eo;
    eo.align = AlignMode::kPosYaw;
    eo.max_dt_ns = fromMilliseconds(1);
    eo.rpe_lengths_m = {};
    try {
      v["ate_m"] = evaluateTrajectories(gt, est, eo).ate_rmse_m;
    } catch (const Error&) {
      // Degenerate trajectory (e.g. no spread): ATE stays NaN, reported as null.
    }
  }
  // A failure: the vehicle crashed, or the estimate diverged (2 m off the truth).
  const bool failed = non_finite || r.crashed || n == 0 || worst > 2.0;

  Json j;
  j["quadvio_compare_cell"] = kCellFormat;
  j["build"] = {{"version", s.provenance.version}, {"id", s.provenance.build_id}};
  j["config_hash"] = s.provenance.config_hash;
  j["config_files"] = provenanceFilesJson(s.provenance);
  j["setup"] = setupJson(s);
  j["seed"] = seed;
  j["estimator"] = estimator;
  j["failed"] = failed;
  j["crashed"] = r.crashed;
  j["max_position_error_m"] = worst;
  Json f;
  for (const auto& k : runKeys()) f[k] = number(v[k]);
  j["figures"] = f;
  j["update_ms"] = r.update_ms;
  // The image frontend's time per frame (tracking, without the book VO, which update_ms charges
  // to the estimators that use it); empty in features mode and for truth.
  j["frontend_ms"] = r.frontend_ms;
  Json sj;
  for (size_t c = 0; c < series.size(); ++c) {
    Json col = Json::array();
    for (double x : series[c]) col.push_back(number(x));
    sj[seriesColumns()[c]] = std::move(col);
  }
  j["series"] = std::move(sj);
  return j;
}

// The figures and report of a set of cells: what `compare` prints after its runs and what
// `compare-merge` prints from cell files. Estimators in estimatorNames() order, seeds ascending.
int summarise(std::vector<Json> cells, const std::string& json_path,
              const std::string& report_dir) {
  if (cells.empty()) throw Error("no cells to summarise");
  const Json setup = cells.front()["setup"];
  std::vector<std::string> names;
  std::set<std::uint64_t> seeds;
  for (const Json& c : cells) {
    const std::string n = c["estimator"].get<std::string>();
    if (std::find(names.begin(), names.end(), n) == names.end()) names.push_back(n);
    seeds.insert(c["seed"].get<std::uint64_t>());
  }
  const auto order = estimatorNames();
  const auto rank = [&](const std::string& n) {
    return std::find(order.begin(), order.end(), n) - order.begin();
  };
  std::sort(names.begin(), names.end(),
            [&](const std::string& a, const std::string& b) { return rank(a) < rank(b); });
  std::sort(cells.begin(), cells.end(), [&](const Json& a, const Json& b) {
    const auto sa = a["seed"].get<std::uint64_t>(), sb = b["seed"].get<std::uint64_t>();
    if (sa != sb) return sa < sb;
    return rank(a["estimator"].get<std::string>()) < rank(b["estimator"].get<std::string>());
  });
  const double latency_s = setup["latency_s"].get<double>();
  const double settle_s = setup["settle_s"].get<double>();
  const std::string scenario = setup["scenario"].get<std::string>();
  const std::string controller = setup["controller"].get<std::string>();
  const std::string mode = setup["camera_mode"].get<std::string>();
  const bool images = mode == "images";

  // Means over seeds of each run's figures (failed runs excluded); failures counted; update
  // times pooled.
  Json j;
  j["scenario"] = scenario;
  j["seeds"] = seeds.size();
  j["seed_values"] = std::vector<std::uint64_t>(seeds.begin(), seeds.end());
  j["controller"] = controller;
  j["latency_s"] = latency_s;
  j["settle_s"] = settle_s;
  j["open_loop"] = setup["open_loop"];
  j["camera_mode"] = mode;
  j["build"] = cells.front()["build"];
  j["config_hash"] = cells.front()["config_hash"];
  j["cells"] = cells.size();
  std::map<std::string, std::map<std::string, double>> table;
  for (const auto& n : names) {
    std::map<std::string, double> sum;
    std::map<std::string, int> cnt;
    int failures = 0;
    std::vector<double> ms, fe_ms;
    for (const Json& c : cells) {
      if (c["estimator"] != n) continue;
      const bool failed = c["failed"].get<bool>();
      if (failed) ++failures;
      for (const Json& x : c["update_ms"]) ms.push_back(x.get<double>());
      for (const Json& x : c["frontend_ms"]) fe_ms.push_back(x.get<double>());
      if (failed) continue;
      for (const auto& k : runKeys()) {
        // Cells written before a key existed lack it: that figure is not counted.
        const double x = c["figures"].contains(k) ? fromJson(c["figures"][k]) : NAN;
        if (std::isfinite(x)) {
          sum[k] += x;
          ++cnt[k];
        }
      }
    }
    Json e;
    for (const auto& k : runKeys()) {
      table[n][k] = cnt[k] ? sum[k] / cnt[k] : NAN;
      e[k] = number(table[n][k]);
    }
    table[n]["update_ms_median"] = percentile(ms, 0.5);
    table[n]["update_ms_p99"] = percentile(ms, 0.99);
    table[n]["failures"] = failures;
    e["update_ms_median"] = table[n]["update_ms_median"];
    e["update_ms_p99"] = table[n]["update_ms_p99"];
    // Images mode: the frontend's tracking time per frame (wall, ms); null where no frontend ran
    // (features mode, truth).
    table[n]["frontend_ms_median"] = fe_ms.empty() ? NAN : percentile(fe_ms, 0.5);
    table[n]["frontend_ms_p99"] = fe_ms.empty() ? NAN : percentile(fe_ms, 0.99);
    e["frontend_ms_median"] = number(table[n]["frontend_ms_median"]);
    e["frontend_ms_p99"] = number(table[n]["frontend_ms_p99"]);
    e["failures"] = failures;
    j["estimators"][n] = e;
  }
  // Which runs failed, and how far off they were: a failure count alone does not say why.
  Json failed_runs = Json::array();
  for (const Json& c : cells) {
    if (!c["failed"].get<bool>()) continue;
    Json fr;
    fr["estimator"] = c["estimator"];
    fr["seed"] = c["seed"];
    fr["crashed"] = c["crashed"];
    fr["max_position_error_m"] = c["max_position_error_m"];
    failed_runs.push_back(fr);
  }
  j["failed_runs"] = failed_runs;

  std::ostringstream t;
  t << "scenario " << scenario << ", " << mode << " mode, " << seeds.size()
    << " seed(s), controller " << controller << ", latency " << latency_s * 1e3
    << " ms, figures after " << settle_s << " s\n";
  std::vector<std::pair<std::string, std::string>> cols = {
      {"roll_std_deg", "roll_sd"}, {"pitch_std_deg", "pitch_sd"},
      {"yaw_std_deg", "yaw_sd"},   {"x_mean_m", "x_mean"},
      {"x_std_m", "x_sd"},         {"y_mean_m", "y_mean"},
      {"y_std_m", "y_sd"},         {"ez_mean_m", "ez_mean"},
      {"ez_std_m", "ez_sd"},       {"vel_rmse_mps", "vel_rmse"},
      {"pos_rmse_m", "pos_rmse"},  {"ate_m", "ate"},
      {"nees_pos", "nees_pos"},    {"update_ms_median", "ms_med"},
      {"update_ms_p99", "ms_p99"}, {"failures", "fail"}};
  if (images) {
    cols.insert(cols.end() - 1,
                {{"frontend_ms_median", "fe_ms_med"}, {"frontend_ms_p99", "fe_ms_p99"}});
  }
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%-18s", "estimator");
  t << buf;
  for (const auto& c : cols) {
    std::snprintf(buf, sizeof(buf), " %9s", c.second.c_str());
    t << buf;
  }
  t << "\n";
  for (const auto& n : names) {
    std::snprintf(buf, sizeof(buf), "%-18s", n.c_str());
    t << buf;
    for (const auto& c : cols) {
      const double v = table[n][c.first];
      if (std::isfinite(v)) {
        std::snprintf(buf, sizeof(buf), " %9.4f", v);
      } else {
        std::snprintf(buf, sizeof(buf), " %9s", "-");
      }
      t << buf;
    }
    t << "\n";
  }
  // Tables 7.1-7.2 side by side: the true flight (truth) and the estimate (est, as the book
  // computed them), Euler-angle means included.
  const std::vector<std::pair<std::string, std::string>> book_cols = {
      {"roll_mean_deg", "roll_mean"}, {"pitch_mean_deg", "pitch_mean"},
      {"yaw_mean_deg", "yaw_mean"},   {"roll_std_deg", "roll_sd"},
      {"pitch_std_deg", "pitch_sd"},  {"yaw_std_deg", "yaw_sd"},
      {"x_mean_m", "x_mean"},         {"x_std_m", "x_sd"},
      {"y_mean_m", "y_mean"},         {"y_std_m", "y_sd"},
      {"ez_mean_m", "ez_mean"},       {"ez_std_m", "ez_sd"}};
  t << "Tables 7.1-7.2: statistics of the true flight (truth) and of the estimate (est)\n";
  std::snprintf(buf, sizeof(buf), "%-24s", "estimator");
  t << buf;
  for (const auto& c : book_cols) {
    std::snprintf(buf, sizeof(buf), " %10s", c.second.c_str());
    t << buf;
  }
  t << "\n";
  for (const auto& n : names) {
    for (const char* prefix : {"", "est_"}) {
      std::snprintf(buf, sizeof(buf), "%-24s", (n + (*prefix ? " est" : " truth")).c_str());
      t << buf;
      for (const auto& c : book_cols) {
        const double v = table[n][prefix + c.first];
        if (std::isfinite(v)) {
          std::snprintf(buf, sizeof(buf), " %10.4f", v);
        } else {
          std::snprintf(buf, sizeof(buf), " %10s", "-");
        }
        t << buf;
      }
      t << "\n";
    }
  }
  for (const Json& fr : failed_runs) {
    t << "failed: " << fr["estimator"].get<std::string>() << " seed " << fr["seed"]
      << (fr["crashed"].get<bool>() ? " (vehicle crashed)" : "") << ", largest position error "
      << fr["max_position_error_m"].get<double>() << " m\n";
  }
  std::fputs(t.str().c_str(), stdout);

  if (!json_path.empty()) {
    std::ofstream f(json_path);
    f << j.dump(2) << "\n";
    if (!f) throw Error(json_path + ": cannot write");
  }
  if (report_dir.empty()) return 0;

  writeCompareReport(report_dir, {cells, names, seeds, table, failed_runs, scenario, controller,
                                  mode, latency_s, settle_s});
  return 0;
}

bool isMode(const std::string& m) {
  return m == "features" || m == "images";
}

// SCENARIO:SEED:ESTIMATOR[:MODE] (the scenario may itself contain ':', e.g. a path; no estimator
// is called like a mode). Without MODE, *mode is left as it is (the --mode option).
void parseCell(const std::string& spec_in, std::string* scenario, std::uint64_t* seed,
               std::string* estimator, std::string* mode) {
  std::string spec = spec_in;
  const size_t m = spec.rfind(':');
  if (m != std::string::npos && isMode(spec.substr(m + 1))) {
    *mode = spec.substr(m + 1);
    spec.resize(m);
  }
  const size_t b = spec.rfind(':');
  const size_t a = b == std::string::npos || b == 0 ? std::string::npos : spec.rfind(':', b - 1);
  if (a == std::string::npos || a == 0 || b == a + 1 || b + 1 == spec.size()) {
    throw Error("--cell '" + spec_in +
                "': expected SCENARIO:SEED:ESTIMATOR[:MODE], e.g. hover:2:kalman:images");
  }
  *scenario = spec.substr(0, a);
  const std::string s = spec.substr(a + 1, b - a - 1);
  if (s.find_first_not_of("0123456789") != std::string::npos || s.size() > 18) {
    throw Error("--cell '" + spec_in + "': seed '" + s + "' is not a non-negative integer");
  }
  *seed = std::stoull(s);
  *estimator = spec.substr(b + 1);
}

// The cells of a campaign, as `compare` runs them (seed-major, estimators in the given order),
// one `--cell` argument a line with its mode.
std::vector<std::string> campaignCells(const Options& o, const Setup& s,
                                       const std::vector<std::string>& names) {
  std::vector<std::string> cells;
  for (int k = 0; k < o.seeds; ++k)
    for (const auto& n : names)
      cells.push_back(o.scenario + ":" + std::to_string(s.scenario.seed + k) + ":" + n + ":" +
                      s.camera_mode);
  return cells;
}

int run(const Options& o) {
  if (o.list_cells && !o.cell.empty()) throw Error("--list-cells and --cell: choose one");
  if (!o.cell.empty()) {
    std::string scenario, estimator, mode = o.mode;
    std::uint64_t seed = 0;
    parseCell(o.cell, &scenario, &seed, &estimator, &mode);
    if (mode != o.mode && o.mode_given) {
      throw Error("--cell '" + o.cell + "' is a " + mode + "-mode cell but --mode is " + o.mode);
    }
    checkEstimatorName(estimator);
    if (o.json_path.empty()) throw Error("--cell needs --json FILE (the cell's result)");
    const Setup s = makeSetup(scenario, mode, o);
    std::fprintf(stderr, "compare: cell %s seed %llu %s, %s mode\n", s.scenario.name.c_str(),
                 static_cast<unsigned long long>(seed), estimator.c_str(), mode.c_str());
    const Json cell = runCell(s, estimator, seed);
    std::ofstream f(o.json_path);
    f << cell.dump() << "\n";
    if (!f) throw Error(o.json_path + ": cannot write");
    std::printf("cell %s seed %llu %s %s: %s, written to %s\n", s.scenario.name.c_str(),
                static_cast<unsigned long long>(seed), estimator.c_str(), mode.c_str(),
                cell["failed"].get<bool>() ? "failed" : "ok", o.json_path.c_str());
    return 0;
  }
  if (o.scenario.empty()) throw Error("compare needs --scenario (or --cell)");
  const Setup s = makeSetup(o.scenario, o.mode, o);
  std::vector<std::string> names = o.estimators;
  if (names.empty()) {
    for (const auto& n : estimatorNames())
      if (n != "vo" && n != "full_batch") names.push_back(n);  // full_batch: on request (slow)
  }
  for (const auto& n : names) checkEstimatorName(n);
  if (o.list_cells) {
    for (const std::string& c : campaignCells(o, s, names)) std::printf("%s\n", c.c_str());
    return 0;
  }

  // Cells: seed x estimator, each an independent deterministic run.
  struct Cell {
    std::string estimator;
    std::uint64_t seed;
    Json result;
  };
  std::vector<Cell> cells;
  for (int k = 0; k < o.seeds; ++k)
    for (const auto& n : names)
      cells.push_back({n, s.scenario.seed + static_cast<std::uint64_t>(k), {}});
  std::atomic<size_t> next{0};
  std::atomic<int> done{0};
  std::mutex io;
  std::string error;
  auto worker = [&] {
    for (size_t i = next++; i < cells.size(); i = next++) {
      Cell& c = cells[i];
      try {
        // Through text, as compare-merge reads it: one run and a merge of cells agree exactly.
        c.result = Json::parse(runCell(s, c.estimator, c.seed).dump());
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(io);
        if (error.empty())
          error = c.estimator + " seed " + std::to_string(c.seed) + ": " + e.what();
      }
      std::lock_guard<std::mutex> lock(io);
      std::fprintf(stderr, "\rcompare: %d/%zu runs done   ", ++done, cells.size());
    }
  };
  std::vector<std::thread> pool;
  for (int j = 0; j < std::max(1, o.jobs); ++j) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  std::fprintf(stderr, "\n");
  if (!error.empty()) throw Error(error);
  std::vector<Json> results;
  for (Cell& c : cells) results.push_back(std::move(c.result));
  return summarise(std::move(results), o.json_path, o.report_dir);
}

int merge(const MergeOptions& o) {
  std::vector<Json> cells;
  std::set<std::pair<std::uint64_t, std::string>> seen;
  Json setup, build, config_hash, config_files;
  std::string first_file;
  for (const std::string& path : o.cells) {
    std::ifstream f(path);
    if (!f) throw Error(path + ": cannot read");
    Json c;
    try {
      c = Json::parse(f);
    } catch (const nlohmann::json::exception& e) {
      throw Error(path + ": not JSON (" + e.what() + ")");
    }
    if (!c.is_object() || !c.contains("quadvio_compare_cell")) {
      throw Error(path + ": not a cell file of `quadvio compare --cell` (no quadvio_compare_cell)");
    }
    if (c["quadvio_compare_cell"] != kCellFormat) {
      throw Error(path + ": cell format " + c["quadvio_compare_cell"].dump() +
                  ", this quadvio "
                  "reads " +
                  std::to_string(kCellFormat));
    }
    for (const char* key :
         {"build", "config_hash", "config_files", "setup", "seed", "estimator", "failed", "crashed",
          "max_position_error_m", "figures", "update_ms", "frontend_ms", "series"}) {
      if (!c.contains(key)) throw Error(path + ": key '" + key + "' missing");
    }
    if (first_file.empty()) {
      setup = c["setup"];
      build = c["build"];
      config_hash = c["config_hash"];
      config_files = c["config_files"];
      first_file = path;
    } else if (c["build"] != build) {
      throw Error(path + ": made by quadvio " + c["build"]["version"].get<std::string>() +
                  " (build " + c["build"]["id"].get<std::string>() + "), " + first_file +
                  " by quadvio " + build["version"].get<std::string>() + " (build " +
                  build["id"].get<std::string>() + "): cells of different builds do not merge");
    } else if (c["setup"]["camera_mode"] != setup["camera_mode"]) {
      // The most likely mix-up, named as such: features- and images-mode cells of one scenario.
      throw Error(path + ": a " + c["setup"]["camera_mode"].get<std::string>() + "-mode cell, " +
                  first_file + " is a " + setup["camera_mode"].get<std::string>() +
                  "-mode cell: cells of different camera modes do not merge");
    } else if (c["config_hash"] != config_hash) {
      // Name the files that differ (by role), with both paths.
      std::string diff;
      for (const Json& f : c["config_files"]) {
        const Json* other = nullptr;
        for (const Json& g : config_files)
          if (g["role"] == f["role"]) other = &g;
        if (other == nullptr || (*other)["fnv1a64"] != f["fnv1a64"]) {
          diff += (diff.empty() ? "" : "; ") + f["role"].get<std::string>() + " " +
                  f["path"].get<std::string>() +
                  (other ? " vs " + (*other)["path"].get<std::string>() : " (not in the other)");
        }
      }
      for (const Json& g : config_files) {
        bool found = false;
        for (const Json& f : c["config_files"]) found = found || f["role"] == g["role"];
        if (!found)
          diff += (diff.empty() ? "" : "; ") + g["role"].get<std::string>() + " " +
                  g["path"].get<std::string>() + " (only in " + first_file + ")";
      }
      throw Error(path + ": configuration " + c["config_hash"].get<std::string>() + ", " +
                  first_file + "'s " + config_hash.get<std::string>() +
                  ": cells of different configurations do not merge (differing files: " + diff +
                  ")");
    } else if (c["setup"] != setup) {
      throw Error(path + ": set-up " + c["setup"].dump() + " differs from " + first_file + "'s " +
                  setup.dump() + " (cells of different campaigns)");
    }
    const auto key =
        std::make_pair(c["seed"].get<std::uint64_t>(), c["estimator"].get<std::string>());
    if (!seen.insert(key).second) {
      throw Error(path + ": a second cell for seed " + std::to_string(key.first) + " " +
                  key.second);
    }
    cells.push_back(std::move(c));
  }
  if (cells.empty()) throw Error("compare-merge: no cell files given");
  // Every estimator for every seed, as one compare run has.
  std::set<std::uint64_t> seeds;
  std::set<std::string> names;
  for (const auto& [seed, name] : seen) {
    seeds.insert(seed);
    names.insert(name);
  }
  std::string missing;
  for (std::uint64_t seed : seeds)
    for (const std::string& n : names)
      if (!seen.count({seed, n})) missing += " " + n + ":" + std::to_string(seed);
  if (!missing.empty()) throw Error("compare-merge: cells missing (estimator:seed):" + missing);
  return summarise(std::move(cells), o.json_path, o.report_dir);
}

}  // namespace

Command addCompare(CLI::App& app) {
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "compare",
      "Fly a scenario once per estimator and seed on identical sensor noise (closed loop), or "
      "replay a recorded motion (--open-loop), and print the analogues of Tables 7.1-7.2 plus "
      "errors against ground truth, update times and failures. --cell runs one cell for "
      "compare-merge (docs/campaigns.md)");
  CLI::Option* scenario = sub->add_option("--scenario", o->scenario,
                                          "Scenario file or shipped name (hover, square, ...)");
  CLI::Option* seeds =
      sub->add_option("--seeds", o->seeds,
                      "Noise seeds (runs per estimator): the scenario's seed and the next ones")
          ->check(CLI::Range(1, 1000))
          ->capture_default_str();
  CLI::Option* estimators =
      sub->add_option(
             "--estimators", o->estimators,
             "Comma-separated list (default: every available one but vo and full_batch; see "
             "docs/estimators.md)")
          ->delimiter(',');
  sub->add_option("--controller", o->controller,
                  "Position controller (book §7.2.4: nested_saturation)")
      ->capture_default_str();
  CLI::Option* jobs =
      sub->add_option("--jobs", o->jobs, "Runs in parallel threads (results do not depend on it)")
          ->check(CLI::Range(1, 64))
          ->capture_default_str();
  sub->add_option("--settle", o->settle_s, "Seconds of take-off left out of the figures")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--frontend-config", o->frontend_config,
                  "Frontend options file: the book VO's, and in images mode the tracker's "
                  "(default: config/frontend/sim_features.yaml in features mode, "
                  "book_376x240.yaml in images mode)")
      ->check(CLI::ExistingFile);
  sub->add_option("--latency-ms", o->latency_ms,
                  "Delay of each estimate before the controller sees it (default: one camera "
                  "period)");
  sub->add_flag("--open-loop", o->open_loop,
                "Replay a recorded trajectory (scenario kind replay): every estimator sees the "
                "very same data");
  CLI::Option* mode =
      sub->add_option("--mode", o->mode,
                      "Camera simulation: features (landmark projections with pixel noise) or "
                      "images (rendered stereo pairs through the real frontend and book VO)")
          ->check(CLI::IsMember({"features", "images"}))
          ->capture_default_str();
  sub->add_option("--render-threads", o->render_threads,
                  "Images mode: 2 renders the right camera on a second thread (same images and "
                  "figures; use with --jobs 1 on two free cores)")
      ->check(CLI::Range(1, 2))
      ->capture_default_str();
  CLI::Option* report =
      sub->add_option("--report", o->report_dir, "Write PNG figures and index.html here");
  sub->add_option(
         "--cell", o->cell,
         "Run one cell SCENARIO:SEED:ESTIMATOR[:MODE] (SEED = the noise seed, MODE features or "
         "images, default --mode; e.g. hover:2:kalman:images) and write it to --json for "
         "`quadvio compare-merge`")
      ->excludes(scenario)
      ->excludes(seeds)
      ->excludes(estimators)
      ->excludes(jobs)
      ->excludes(report);
  sub->add_option("--json", o->json_path, "Write the figures as JSON (with --cell: the cell)");
  sub->add_flag("--list-cells", o->list_cells,
                "Print the campaign's cells (from --scenario, --seeds, --estimators, --mode), one "
                "exact --cell argument a line, and run nothing (scripts/campaign)");
  return [o, mode] {
    o->mode_given = mode->count() > 0;
    return run(*o);
  };
}

Command addCompareMerge(CLI::App& app) {
  auto o = std::make_shared<MergeOptions>();
  CLI::App* sub = app.add_subcommand(
      "compare-merge",
      "Merge cell files of `quadvio compare --cell` into the table, JSON and report one "
      "`quadvio compare` run over the same seeds and estimators gives (docs/campaigns.md)");
  sub->add_option("cells", o->cells, "Cell JSON files (every estimator for every seed)")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--json", o->json_path, "Write the merged figures as JSON");
  sub->add_option("--report", o->report_dir, "Write PNG figures and index.html here");
  return [o] { return merge(*o); };
}

}  // namespace quadvio::apps
