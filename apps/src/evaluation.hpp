#pragma once
// The commands' evaluation and output layer (issue 16): the estimate against the truth at the
// camera frames (RMSE, NEES, ATE and the failure rule) and the formats the commands share (JSON
// files, figures as JSON numbers, median/p99 timings, text-table rows). `compare`, `sim`, `run`,
// `eval`, `compare-controllers` and the compare summary use it instead of their own copies.
#include <array>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "quadvio/core/downward.hpp"
#include "quadvio/core/state.hpp"
#include "quadvio/core/time.hpp"

namespace quadvio::apps {

struct EstimatePair;  // closed_loop.hpp

/// The estimate against the truth at the camera frames at or after `from` where the estimator
/// reports a state (docs/campaigns.md, "Figures").
struct EstimateErrors {
  int frames = 0;             ///< frames with a finite position error
  bool non_finite = false;    ///< some frame's position error was NaN or Inf
  double pos_rmse_m = NAN;    ///< RMSE of |p_est - p_true| (NaN: no frame)
  double vel_rmse_mps = NAN;  ///< RMSE of |v_est - v_true|
  /// Mean position NEES dp' P_pp^-1 dp over the frames with a covariance (NaN: none); 3 for a
  /// consistent estimator.
  double nees_pos = NAN;
  /// ATE RMSE after a position-yaw alignment (core trajectory_eval; NaN: under 3 frames or a
  /// degenerate trajectory).
  double ate_m = NAN;
  double max_position_error_m = 0.0;  ///< largest finite |p_est - p_true|
};

EstimateErrors estimateErrors(const std::vector<EstimatePair>& pairs, Timestamp from);

/// A failed run (compare): the vehicle crashed, or the estimate went non-finite, never came, or
/// diverged (more than 2 m off the truth).
bool runFailed(const EstimateErrors& e, bool crashed);

/// Every estimate at the frames has a finite position and velocity (compare-controllers counts a
/// run without as a failure; the loop never passes such an estimate on).
bool estimatesFinite(const std::vector<EstimatePair>& pairs);

/// "ok", "degraded", "predicted", "lost" (frames.csv's pad_status, road.csv). The estimator's
/// status names are core's toString(StateEstimate::Status), the VO's frontend::toString.
std::string statusName(VisionStatus status);

/// Every estimator status in the enum's order (to list each one's count, zeros included).
inline constexpr std::array<StateEstimate::Status, 5> kAllStatuses = {
    StateEstimate::Status::kNotInitialised, StateEstimate::Status::kTracking,
    StateEstimate::Status::kDegraded, StateEstimate::Status::kLost,
    StateEstimate::Status::kReinitialising};

/// A double as JSON: NaN or Inf (a figure that does not exist) is null.
nlohmann::ordered_json jsonNumber(double v);
/// A JSON number as a double; null (or anything else) is NaN.
double numberFromJson(const nlohmann::ordered_json& j);

/// Median and 99th percentile (nearest rank) of `v`; zeros when empty.
std::pair<double, double> medianAndP99(std::vector<double> v);
/// {"median": ..., "p99": ..., "mean": ...} of per-call times (medianAndP99; mean 0 when empty).
nlohmann::ordered_json medianP99Json(const std::vector<double>& ms);

/// `j.dump(indent)` and a newline into `path` (indent -1: one line). Throws quadvio::Error naming
/// the file when it cannot be written.
void writeJsonFile(const std::string& path, const nlohmann::ordered_json& j, int indent = 2);

/// A row of a text table: `label` left-aligned in `label_width` characters, then each heading
/// right-aligned in `width` after a space, and a newline.
std::string tableRow(const std::string& label, int label_width,
                     const std::vector<std::string>& headings, int width);
/// The same with numbers: 4 decimals, "-" for NaN or Inf.
std::string tableRow(const std::string& label, int label_width, const std::vector<double>& values,
                     int width);

}  // namespace quadvio::apps
