#pragma once
// Figures of a flight with injected faults (issue 18; docs/reliability.md): the position error
// of the estimate against the truth at the camera frames during the fault, 5 s after it, the time
// to recover, and health. Used by `quadvio sim` and `quadvio compare` when a scenario carries
// faults (its `faults:` list or --faults FILE).
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "closed_loop.hpp"

namespace quadvio::apps {

struct FaultFigureOptions {
  double post_fault_s = 5.0;           ///< post_fault_pos_err_m is taken this long after the end
  double recovery_threshold_m = 0.05;  ///< recovered: the error stays below this ...
  double recovery_horizon_s = 10.0;    ///< ... until this long after the fault's end
};

struct FaultFigures {
  double fault_start_s = 0.0;  ///< first fault's start
  double fault_end_s = 0.0;    ///< last fault's end
  /// Largest |p_est - p_true| at the frames in [start, end) (NaN: no frame then).
  double fault_max_pos_err_m = 0.0;
  /// |p_est - p_true| at the first frame at or after end + post_fault_s (NaN: the run ended).
  double post_fault_pos_err_m = 0.0;
  /// From the end until the error stays below max(threshold, pre_fault_max_pos_err_m) through
  /// the horizon; -1: not within it.
  double recovery_s = -1.0;
  /// Largest error before the fault (after the estimator started): the reference.
  double pre_fault_max_pos_err_m = 0.0;
  int non_finite_frames = 0;  ///< estimates with a NaN/Inf (the loop boundary withheld them)
  /// Frames per status during [start, end + horizon).
  int degraded_frames = 0, lost_frames = 0, reinitialising_frames = 0;
};

/// Throws quadvio::Error when the run had no fault.
FaultFigures computeFaultFigures(const ClosedLoopResult& r, const FaultFigureOptions& o = {});
nlohmann::ordered_json faultFiguresJson(const FaultFigures& f);
/// One line for `quadvio sim`.
std::string describeFaultFigures(const FaultFigures& f);

/// The fault part of a compare summary from its cells (those with a "faults" object), per
/// estimator in `names` order: means over the non-failed seeds and worst values; empty when no
/// cell carries faults.
nlohmann::ordered_json summariseFaultCells(const std::vector<nlohmann::ordered_json>& cells,
                                           const std::vector<std::string>& names);
/// The text table of that summary (empty for an empty summary).
std::string faultTable(const nlohmann::ordered_json& summary,
                       const std::vector<std::string>& names);
/// The same as an HTML table (for the compare report).
std::string faultTableHtml(const nlohmann::ordered_json& summary,
                           const std::vector<std::string>& names);

}  // namespace quadvio::apps
