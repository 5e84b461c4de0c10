#include "fault_figures.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>

#include "evaluation.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::apps {

using Json = nlohmann::ordered_json;

FaultFigures computeFaultFigures(const ClosedLoopResult& r, const FaultFigureOptions& o) {
  if (r.fault_intervals.empty()) throw Error("computeFaultFigures: the run had no fault");
  FaultFigures f;
  Timestamp start = r.fault_intervals.front().first, end = r.fault_intervals.front().second;
  for (const auto& [a, b] : r.fault_intervals) {
    start = std::min(start, a);
    end = std::max(end, b);
  }
  f.fault_start_s = toSeconds(start);
  f.fault_end_s = toSeconds(end);
  const Timestamp post = end + fromSeconds(o.post_fault_s);
  const Timestamp horizon = end + fromSeconds(o.recovery_horizon_s);
  f.fault_max_pos_err_m = NAN;
  f.post_fault_pos_err_m = NAN;
  // Frames in [end, horizon): the newest one and the newest at or above the threshold.
  std::optional<Timestamp> last_in_window, last_bad;
  for (const EstimatePair& p : r.estimate_vs_truth) {
    if (p.estimate.status == StateEstimate::Status::kNotInitialised) continue;
    if (p.truth.t_ns >= start) break;
    const double e = (p.estimate.T_W_B.translation() - p.truth.T_W_B.translation()).norm();
    if (std::isfinite(e)) f.pre_fault_max_pos_err_m = std::max(f.pre_fault_max_pos_err_m, e);
  }
  // Back under the threshold, or under the error the estimator had before the fault.
  const double threshold = std::max(o.recovery_threshold_m, f.pre_fault_max_pos_err_m);
  for (const EstimatePair& p : r.estimate_vs_truth) {
    if (p.estimate.status == StateEstimate::Status::kNotInitialised) continue;
    const Timestamp t = p.truth.t_ns;
    const double e = (p.estimate.T_W_B.translation() - p.truth.T_W_B.translation()).norm();
    const bool finite = std::isfinite(e) && allFinite(p.estimate);
    if (!finite) ++f.non_finite_frames;
    if (t >= start && t < horizon) {
      f.degraded_frames += p.estimate.status == StateEstimate::Status::kDegraded;
      f.lost_frames += p.estimate.status == StateEstimate::Status::kLost;
      f.reinitialising_frames += p.estimate.status == StateEstimate::Status::kReinitialising;
    }
    if (t >= start && t < end) {
      if (!finite) {
        f.fault_max_pos_err_m = INFINITY;
      } else if (std::isnan(f.fault_max_pos_err_m) || e > f.fault_max_pos_err_m) {
        f.fault_max_pos_err_m = e;
      }
    }
    if (t >= post && std::isnan(f.post_fault_pos_err_m)) {
      f.post_fault_pos_err_m = finite ? e : INFINITY;
    }
    if (t >= end && t < horizon) {
      last_in_window = t;
      if (!finite || e >= threshold) last_bad = t;
    }
  }
  // Recovered: after the newest bad frame the error stayed low through the horizon (or the run's
  // end); still bad at the last frame of the span, or no frame after the fault: not recovered.
  if (last_in_window && (!last_bad || *last_bad < *last_in_window)) {
    f.recovery_s = last_bad ? toSeconds(*last_bad - end) : 0.0;
  }
  return f;
}

Json faultFiguresJson(const FaultFigures& f) {
  Json j;
  j["fault_start_s"] = f.fault_start_s;
  j["fault_end_s"] = f.fault_end_s;
  j["fault_max_pos_err_m"] = jsonNumber(f.fault_max_pos_err_m);
  j["post_fault_pos_err_m"] = jsonNumber(f.post_fault_pos_err_m);
  j["recovery_s"] = f.recovery_s;
  j["pre_fault_max_pos_err_m"] = f.pre_fault_max_pos_err_m;
  j["non_finite_frames"] = f.non_finite_frames;
  j["degraded_frames"] = f.degraded_frames;
  j["lost_frames"] = f.lost_frames;
  j["reinitialising_frames"] = f.reinitialising_frames;
  return j;
}

std::string describeFaultFigures(const FaultFigures& f) {
  char buf[512];
  std::snprintf(
      buf, sizeof(buf),
      "faults %.1f-%.1f s: max position error %.4f m during (%.4f m before), %.4f m "
      "5 s after, recovery %s, frames degraded %d, lost %d, reinitialising %d, "
      "non-finite %d",
      f.fault_start_s, f.fault_end_s, f.fault_max_pos_err_m, f.pre_fault_max_pos_err_m,
      f.post_fault_pos_err_m,
      f.recovery_s < 0 ? "not within the horizon" : (std::to_string(f.recovery_s) + " s").c_str(),
      f.degraded_frames, f.lost_frames, f.reinitialising_frames, f.non_finite_frames);
  return buf;
}

Json summariseFaultCells(const std::vector<Json>& cells, const std::vector<std::string>& names) {
  Json out;
  for (const std::string& n : names) {
    double sum_during = 0, sum_post = 0, worst_during = 0, worst_post = 0, worst_recovery = 0;
    int runs = 0, ok = 0, not_recovered = 0, failures = 0, degraded = 0, lost = 0, reinit = 0;
    for (const Json& c : cells) {
      if (c["estimator"] != n || !c.contains("faults")) continue;
      ++runs;
      const Json& f = c["faults"];
      if (c["failed"].get<bool>()) ++failures;
      const double during = numberFromJson(f["fault_max_pos_err_m"]),
                   post = numberFromJson(f["post_fault_pos_err_m"]);
      const double rec = numberFromJson(f["recovery_s"]);
      degraded += f["degraded_frames"].get<int>();
      lost += f["lost_frames"].get<int>();
      reinit += f["reinitialising_frames"].get<int>();
      if (rec < 0) ++not_recovered;
      worst_recovery = std::max(worst_recovery, rec);
      if (c["failed"].get<bool>()) continue;
      ++ok;
      sum_during += during;
      sum_post += post;
      worst_during = std::max(worst_during, during);
      worst_post = std::max(worst_post, post);
    }
    if (runs == 0) continue;
    Json e;
    e["runs"] = runs;
    e["fault_max_pos_err_m"] = jsonNumber(ok ? sum_during / ok : NAN);
    e["fault_max_pos_err_m_worst"] = jsonNumber(ok ? worst_during : NAN);
    e["post_fault_pos_err_m"] = jsonNumber(ok ? sum_post / ok : NAN);
    e["post_fault_pos_err_m_worst"] = jsonNumber(ok ? worst_post : NAN);
    e["recovery_s_worst"] = not_recovered ? Json(nullptr) : Json(worst_recovery);
    e["not_recovered"] = not_recovered;
    e["failures"] = failures;
    e["degraded_frames"] = degraded;
    e["lost_frames"] = lost;
    e["reinitialising_frames"] = reinit;
    out[n] = e;
  }
  return out;
}

namespace {

const std::vector<std::pair<std::string, std::string>>& faultColumns() {
  static const std::vector<std::pair<std::string, std::string>> c = {
      {"fault_max_pos_err_m", "during"},   {"fault_max_pos_err_m_worst", "during_max"},
      {"post_fault_pos_err_m", "post5s"},  {"post_fault_pos_err_m_worst", "post5s_max"},
      {"recovery_s_worst", "recov_max"},   {"not_recovered", "not_rec"},
      {"degraded_frames", "degraded"},     {"lost_frames", "lost"},
      {"reinitialising_frames", "reinit"}, {"failures", "fail"}};
  return c;
}

}  // namespace

std::string faultTable(const Json& summary, const std::vector<std::string>& names) {
  if (summary.empty()) return "";
  std::ostringstream t;
  t << "faults: position error against the truth at the frames (m) during the fault and 5 s "
       "after (mean / worst over seeds), recovery below 5 cm (s, worst)\n";
  std::vector<std::string> headings;
  for (const auto& c : faultColumns()) headings.push_back(c.second);
  t << tableRow("estimator", 18, headings, 10);
  for (const std::string& n : names) {
    if (!summary.contains(n)) continue;
    std::vector<double> row;
    for (const auto& c : faultColumns()) row.push_back(numberFromJson(summary[n][c.first]));
    t << tableRow(n, 18, row, 10);
  }
  return t.str();
}

std::string faultTableHtml(const Json& summary, const std::vector<std::string>& names) {
  if (summary.empty()) return "";
  std::ostringstream h;
  h << "<h2>Faults</h2><p>Position error against the truth at the camera frames during the "
       "fault and 5 s after its end (m, mean and worst over seeds), recovery below 5 cm (s, "
       "worst; - : not recovered in 10 s).</p><table><tr><th class='name'>estimator</th>";
  for (const auto& c : faultColumns()) h << "<th>" << c.second << "</th>";
  h << "</tr>";
  for (const std::string& n : names) {
    if (!summary.contains(n)) continue;
    h << "<tr><td class='name'>" << n << "</td>";
    for (const auto& c : faultColumns()) {
      const double v = numberFromJson(summary[n][c.first]);
      char buf[32];
      std::snprintf(buf, sizeof(buf), "%.4f", v);
      h << "<td>" << (std::isfinite(v) ? buf : "-") << "</td>";
    }
    h << "</tr>";
  }
  h << "</table>";
  return h.str();
}

}  // namespace quadvio::apps
