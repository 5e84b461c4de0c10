#pragma once
// The `quadvio compare` report: PNG figures like Figs. 7.13-7.21 for the first seed and an
// index.html with the Table 7.1-7.2 analogues and the errors against ground truth. Written from
// the cell JSON that `compare` and `compare-merge` share (cmd_compare.cpp).
#include <cmath>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "quadvio/control/metrics.hpp"

namespace quadvio::apps {

/// The statistics of the book's Tables 6.1-6.2 and 7.1-7.2 over one run's samples at or after
/// from_ns: means and population standard deviations of X, Y (errors from the set-point), e_z =
/// z - z_d, roll, pitch (from 0) and yaw (from the set-point yaw, wrapped), angles in degrees.
/// NaN everywhere when no sample is left.
struct BookTableStats {
  double x_mean_m = NAN, x_std_m = NAN, y_mean_m = NAN, y_std_m = NAN, ez_mean_m = NAN,
         ez_std_m = NAN;
  double roll_mean_deg = NAN, roll_std_deg = NAN, pitch_mean_deg = NAN, pitch_std_deg = NAN,
         yaw_mean_deg = NAN, yaw_std_deg = NAN;
  std::size_t samples = 0;
};
BookTableStats bookTableStats(const std::vector<control::FlightSample>& samples, Timestamp from_ns);
/// (key, value) of the statistics, keys `<prefix>x_mean_m`, ..., `<prefix>yaw_std_deg` in the
/// order of the struct.
std::vector<std::pair<std::string, double>> bookTableFields(const BookTableStats& s,
                                                            const std::string& prefix);

struct CompareSummary {
  const std::vector<nlohmann::ordered_json>& cells;  ///< seeds ascending, estimators in order
  const std::vector<std::string>& names;             ///< estimators, in estimatorNames() order
  const std::set<std::uint64_t>& seeds;
  /// Per estimator, the JSON figures by key (NaN where not defined).
  const std::map<std::string, std::map<std::string, double>>& table;
  const nlohmann::ordered_json& failed_runs;
  const std::string& scenario;
  const std::string& controller;
  const std::string& camera_mode;  ///< features | images
  double latency_s;
  double settle_s;
  std::string fault_table_html;  ///< the fault figures' table (issue 18); empty without faults
};

/// Writes the figures and index.html into dir (created). Throws quadvio::Error when a file cannot
/// be written.
void writeCompareReport(const std::string& dir, const CompareSummary& s);

}  // namespace quadvio::apps
