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

#include "cli.hpp"
#include "closed_loop.hpp"
#include "commands.hpp"
#include "compare_cells.hpp"
#include "compare_report.hpp"
#include "config_paths.hpp"
#include "estimator_stack.hpp"
#include "evaluation.hpp"
#include "fault_figures.hpp"
#include "plot.hpp"
#include "quadvio/core/constants.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/version.hpp"

namespace quadvio::apps {

namespace {

using namespace compare_cells;

struct Options {
  std::string scenario;
  int seeds = 3;
  std::vector<std::string> estimators;
  FlightCliOptions flight;
  int jobs = 1;
  double settle_s = 10.0;
  bool open_loop = false;
  std::string cell;         // SCENARIO:SEED:ESTIMATOR[:MODE]
  bool list_cells = false;  // print the cells of the campaign, one --cell argument a line
  std::string json_path;
  std::string report_dir;
};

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
                          const std::string& frontend_file, const std::string& faults_file) {
  Provenance p;
  p.build_id = hex64(fnv1a64(readBytes("/proc/self/exe")));
  p.files = {{"scenario", sc.file},
             {"vehicle", sc.vehicle_file},
             {"sensors", sc.sensors_file},
             {"rig", sc.sensors.camera.rig_file}};
  if (sc.kind == "replay") p.files.push_back({"trajectory", sc.trajectory_file});
  p.files.push_back({"controller", controller_file});
  p.files.push_back({"frontend", frontend_file});
  if (!faults_file.empty()) p.files.push_back({"faults", faults_file});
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
  bool latency_given = false;  // --latency-ms; else one period of each estimator's camera
  double settle_s = 10.0;
  bool open_loop = false;
  CameraMode camera_mode = CameraMode::kFeatures;
  std::string frontend_config;
  int render_threads = 1;  // not part of the set-up's identity: the images do not depend on it
  int threads = 1;         // nor is this: the flight does not depend on it
  Provenance provenance;
};

Setup makeSetup(const std::string& scenario, const std::string& mode, const Options& o) {
  Setup s;
  s.scenario = sim::loadScenario(resolveConfig("scenarios", scenario));
  if (!o.flight.faults_file.empty()) {
    for (const sim::Fault& f : sim::loadFaultFile(o.flight.faults_file))
      s.scenario.faults.push_back(f);
  }
  if (o.open_loop && s.scenario.kind != "replay") {
    throw Error("--open-loop needs a replay scenario (kind: replay), e.g. replay_v1_02; '" +
                s.scenario.name + "' is " + s.scenario.kind);
  }
  if (!o.open_loop && s.scenario.kind == "replay") {
    throw Error("scenario '" + s.scenario.name + "' is a replay: pass --open-loop");
  }
  const std::string controller_file = resolveConfig("controllers", o.flight.controller);
  s.controller = control::loadFlightControllerConfig(controller_file);
  s.latency_s = o.flight.latency_ms >= 0 ? o.flight.latency_ms * 1e-3
                                         : 1.0 / s.scenario.sensors.camera.rate_hz;
  s.latency_given = o.flight.latency_ms >= 0;
  s.settle_s = o.settle_s;
  s.open_loop = o.open_loop;
  s.camera_mode = parseCameraMode(mode);
  s.frontend_config = o.flight.frontend_config;
  s.render_threads = o.flight.render_threads;
  s.threads = o.flight.threads;
  s.provenance =
      makeProvenance(s.scenario, controller_file,
                     frontendConfigPath(configDir(), o.flight.frontend_config, s.camera_mode),
                     o.flight.faults_file);
  return s;
}

Json setupJson(const Setup& s) {
  Json j;
  j["scenario"] = s.scenario.name;
  j["controller"] = s.controller.lawName();
  j["latency_s"] = s.latency_s;
  j["settle_s"] = s.settle_s;
  j["open_loop"] = s.open_loop;
  j["camera_mode"] = cameraModeName(s.camera_mode);
  j["frontend_config"] = s.frontend_config;
  if (!s.scenario.faults.empty()) {
    Json f = Json::array();
    for (const sim::Fault& x : s.scenario.faults) f.push_back(x.describe());
    j["faults"] = f;
  }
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
  lo.threads = s.threads;
  lo.frontend_config = s.frontend_config;
  // Default latency: one period of the estimator's own camera (pad: the downward camera's).
  lo.estimate_latency_ns =
      fromSeconds(s.latency_given ? s.latency_s : defaultLatencyS(s.scenario, estimator));
  const ClosedLoopResult r = runClosedLoop(lo);

  const Timestamp from = fromSeconds(s.settle_s);
  const control::RunMetrics m =
      control::computeRunMetrics(r.samples, s.scenario.vehicle.mass_kg, kGravity_m_s2, from);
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
  // The time series: every frame once the estimator reports a state, the take-off included.
  std::vector<std::vector<double>> series(seriesColumns().size());
  for (const EstimatePair& p : r.estimate_vs_truth) {
    if (p.estimate.status == StateEstimate::Status::kNotInitialised) continue;
    const Vec3 pe = p.estimate.T_W_B.translation(), pt = p.truth.T_W_B.translation();
    const Vec3 rpy = rollPitchYawFromRotation(p.truth.T_W_B.rotationMatrix()) * 180.0 / M_PI;
    const double t_s = toSeconds(p.truth.t_ns);
    // In seriesColumns() order: t, estimate p and v, true p and v, true Euler angles, set-point z.
    std::vector<double> row = {t_s};
    for (const Vec3& x : {pe, p.estimate.v_W_m_s, pt, p.truth.v_W_m_s, rpy})
      row.insert(row.end(), x.data(), x.data() + 3);
    row.push_back(s.scenario.setpointAt(t_s).p_W_m.z());
    for (size_t c = 0; c < series.size(); ++c) series[c].push_back(row[c]);
  }
  // Estimate against truth at the frames after the settling time.
  const EstimateErrors err = estimateErrors(r.estimate_vs_truth, from);
  v["pos_rmse_m"] = err.pos_rmse_m;
  v["vel_rmse_mps"] = err.vel_rmse_mps;
  v["nees_pos"] = err.nees_pos;
  v["ate_m"] = err.ate_m;
  const bool failed = runFailed(err, r.crashed);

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
  j["max_position_error_m"] = err.max_position_error_m;
  if (!r.fault_intervals.empty()) j["faults"] = faultFiguresJson(computeFaultFigures(r));
  Json f;
  for (const auto& k : runKeys()) f[k] = jsonNumber(v[k]);
  j["figures"] = f;
  j["update_ms"] = r.update_ms;
  // The image frontend's time per frame (tracking, without the book VO, which update_ms charges
  // to the estimators that use it); empty in features mode and for truth.
  j["frontend_ms"] = r.frontend_ms;
  Json sj;
  for (size_t c = 0; c < series.size(); ++c) {
    Json col = Json::array();
    for (double x : series[c]) col.push_back(jsonNumber(x));
    sj[seriesColumns()[c]] = std::move(col);
  }
  j["series"] = std::move(sj);
  return j;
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
                      cameraModeName(s.camera_mode));
  return cells;
}

int run(const Options& o) {
  if (o.list_cells && !o.cell.empty()) throw Error("--list-cells and --cell: choose one");
  if (!o.cell.empty()) {
    std::string scenario, estimator, mode = o.flight.mode;
    std::uint64_t seed = 0;
    parseCell(o.cell, &scenario, &seed, &estimator, &mode);
    if (mode != o.flight.mode && o.flight.mode_option->count() > 0) {
      throw Error("--cell '" + o.cell + "' is a " + mode + "-mode cell but --mode is " +
                  o.flight.mode);
    }
    checkEstimatorName(estimator);
    if (o.json_path.empty()) throw Error("--cell needs --json FILE (the cell's result)");
    const Setup s = makeSetup(scenario, mode, o);
    std::fprintf(stderr, "compare: cell %s seed %llu %s, %s mode\n", s.scenario.name.c_str(),
                 static_cast<unsigned long long>(seed), estimator.c_str(), mode.c_str());
    const Json cell = runCell(s, estimator, seed);
    writeJsonFile(o.json_path, cell, -1);
    std::printf("cell %s seed %llu %s %s: %s, written to %s\n", s.scenario.name.c_str(),
                static_cast<unsigned long long>(seed), estimator.c_str(), mode.c_str(),
                cell["failed"].get<bool>() ? "failed" : "ok", o.json_path.c_str());
    return 0;
  }
  if (o.scenario.empty()) throw Error("compare needs --scenario (or --cell)");
  const Setup s = makeSetup(o.scenario, o.flight.mode, o);
  std::vector<std::string> names = o.estimators;
  if (names.empty()) {
    // full_batch: on request (slow); the downward estimators only where there is a pad.
    for (const auto& n : estimatorNames())
      if (n != "vo" && n != "full_batch" &&
          (!estimatorUsesDownward(n) || s.scenario.scene.landing_pad))
        names.push_back(n);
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

void declareOptions(CLI::App& sub, Options& o) {
  CLI::Option* scenario = sub.add_option("--scenario", o.scenario,
                                         "Scenario file or shipped name (hover, square, ...)");
  CLI::Option* seeds =
      sub.add_option("--seeds", o.seeds,
                     "Noise seeds (runs per estimator): the scenario's seed and the next ones")
          ->check(CLI::Range(1, 1000))
          ->capture_default_str();
  CLI::Option* estimators =
      sub.add_option(
             "--estimators", o.estimators,
             "Comma-separated list (default: every available one but vo and full_batch, and "
             "pad, pad_kf only where the scene has a landing pad; see docs/estimators.md)")
          ->delimiter(',');
  CLI::Option* jobs =
      sub.add_option("--jobs", o.jobs, "Runs in parallel threads (results do not depend on it)")
          ->check(CLI::Range(1, 64))
          ->capture_default_str();
  addFlightOptions(sub, o.flight);
  sub.add_option("--settle", o.settle_s, "Seconds of take-off left out of the figures")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub.add_flag("--open-loop", o.open_loop,
               "Replay a recorded trajectory (scenario kind replay): every estimator sees the "
               "very same data");
  CLI::Option* report =
      sub.add_option("--report", o.report_dir, "Write PNG figures and index.html here");
  sub.add_option(
         "--cell", o.cell,
         "Run one cell SCENARIO:SEED:ESTIMATOR[:MODE] (SEED = the noise seed, MODE features or "
         "images, default --mode; e.g. hover:2:kalman:images) and write it to --json for "
         "`quadvio compare-merge`")
      ->excludes(scenario)
      ->excludes(seeds)
      ->excludes(estimators)
      ->excludes(jobs)
      ->excludes(report);
  sub.add_option("--json", o.json_path, "Write the figures as JSON (with --cell: the cell)");
  sub.add_flag("--list-cells", o.list_cells,
               "Print the campaign's cells (from --scenario, --seeds, --estimators, --mode), one "
               "exact --cell argument a line, and run nothing (scripts/campaign)");
}

}  // namespace

Command bindCompare(CLI::App& sub) {
  return bindCommand<Options>(sub, declareOptions, run);
}

}  // namespace quadvio::apps
