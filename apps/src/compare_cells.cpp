// The cell files of `quadvio compare`: keys, series columns and the summary (compare_cells.hpp).
#include "compare_cells.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "compare_report.hpp"
#include "estimator_stack.hpp"
#include "evaluation.hpp"
#include "fault_figures.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::apps::compare_cells {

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
        const double x = c["figures"].contains(k) ? numberFromJson(c["figures"][k]) : NAN;
        if (std::isfinite(x)) {
          sum[k] += x;
          ++cnt[k];
        }
      }
    }
    Json e;
    for (const auto& k : runKeys()) {
      table[n][k] = cnt[k] ? sum[k] / cnt[k] : NAN;
      e[k] = jsonNumber(table[n][k]);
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
    e["frontend_ms_median"] = jsonNumber(table[n]["frontend_ms_median"]);
    e["frontend_ms_p99"] = jsonNumber(table[n]["frontend_ms_p99"]);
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
  // Fault figures (issue 18), when the cells carry faults.
  const Json fault_summary = summariseFaultCells(cells, names);
  if (!fault_summary.empty()) {
    j["faults"] = setup["faults"];
    j["fault_figures"] = fault_summary;
  }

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
  // The figures of each column's key, per estimator (`prefix` + key).
  const auto rowOf = [&table](const std::string& n, const auto& columns,
                              const std::string& prefix) {
    std::vector<double> row;
    for (const auto& c : columns) row.push_back(table[n][prefix + c.first]);
    return row;
  };
  const auto headings = [](const auto& columns) {
    std::vector<std::string> h;
    for (const auto& c : columns) h.push_back(c.second);
    return h;
  };
  t << tableRow("estimator", 18, headings(cols), 9);
  for (const auto& n : names) t << tableRow(n, 18, rowOf(n, cols, ""), 9);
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
  t << tableRow("estimator", 24, headings(book_cols), 10);
  for (const auto& n : names) {
    for (const char* prefix : {"", "est_"}) {
      t << tableRow(n + (*prefix ? " est" : " truth"), 24, rowOf(n, book_cols, prefix), 10);
    }
  }
  t << faultTable(fault_summary, names);
  for (const Json& fr : failed_runs) {
    t << "failed: " << fr["estimator"].get<std::string>() << " seed " << fr["seed"]
      << (fr["crashed"].get<bool>() ? " (vehicle crashed)" : "") << ", largest position error "
      << fr["max_position_error_m"].get<double>() << " m\n";
  }
  std::fputs(t.str().c_str(), stdout);

  if (!json_path.empty()) writeJsonFile(json_path, j);
  if (report_dir.empty()) return 0;

  writeCompareReport(report_dir, {cells, names, seeds, table, failed_runs, scenario, controller,
                                  mode, latency_s, settle_s, faultTableHtml(fault_summary, names)});
  return 0;
}

}  // namespace quadvio::apps::compare_cells
