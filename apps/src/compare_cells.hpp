#pragma once
// The cell files of `quadvio compare` (docs/campaigns.md): the per-run keys, the time-series
// columns, and the table, JSON and report made from a set of cells, shared by `compare` (after
// its runs) and `compare-merge` (from cell files), so the two agree by construction.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace quadvio::apps::compare_cells {

using Json = nlohmann::ordered_json;

// Format tag of a cell file; bump when the layout changes.
// 2: the set-up carries the camera mode, the cell the frontend's per-frame times.
// 3: the cell carries the build (version and id) and the hash of its configuration files.
constexpr int kCellFormat = 3;

/// Per-run figures: the keys, in table order.
const std::vector<std::string>& runKeys();
/// Columns of a cell's time series (one row per camera frame once the estimator reports a state).
const std::vector<std::string>& seriesColumns();
double percentile(std::vector<double> v, double q);

/// The figures and report of a set of cells: what `compare` prints after its runs and what
/// `compare-merge` prints from cell files. Estimators in estimatorNames() order, seeds ascending.
int summarise(std::vector<Json> cells, const std::string& json_path, const std::string& report_dir);

}  // namespace quadvio::apps::compare_cells
