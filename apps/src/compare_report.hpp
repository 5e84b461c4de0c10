#pragma once
// The `quadvio compare` report: PNG figures like Figs. 7.13-7.21 for the first seed and an
// index.html with the Table 7.1-7.2 analogues and the errors against ground truth. Written from
// the cell JSON that `compare` and `compare-merge` share (cmd_compare.cpp).
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

namespace quadvio::apps {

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
};

/// Writes the figures and index.html into dir (created). Throws quadvio::Error when a file cannot
/// be written.
void writeCompareReport(const std::string& dir, const CompareSummary& s);

}  // namespace quadvio::apps
