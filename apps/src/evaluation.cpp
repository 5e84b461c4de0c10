#include "evaluation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "closed_loop.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/core/trajectory_eval.hpp"

namespace quadvio::apps {

EstimateErrors estimateErrors(const std::vector<EstimatePair>& pairs, Timestamp from) {
  EstimateErrors e;
  double sq_p = 0, sq_v = 0, nees = 0;
  int n_nees = 0;
  std::vector<StampedPose> gt, est;
  for (const EstimatePair& p : pairs) {
    if (p.estimate.status == StateEstimate::Status::kNotInitialised || p.truth.t_ns < from)
      continue;
    const Vec3 dp = p.estimate.T_W_B.translation() - p.truth.T_W_B.translation();
    if (!dp.allFinite()) {
      e.non_finite = true;
      continue;
    }
    sq_p += dp.squaredNorm();
    sq_v += (p.estimate.v_W_m_s - p.truth.v_W_m_s).squaredNorm();
    e.max_position_error_m = std::max(e.max_position_error_m, dp.norm());
    ++e.frames;
    if (p.estimate.covariance) {
      const Mat3 P = p.estimate.covariance->topLeftCorner<3, 3>();
      nees += dp.dot(P.ldlt().solve(dp));
      ++n_nees;
    }
    gt.push_back({p.truth.t_ns, p.truth.T_W_B});
    est.push_back({p.estimate.t_ns, p.estimate.T_W_B});
  }
  if (e.frames) {
    e.pos_rmse_m = std::sqrt(sq_p / e.frames);
    e.vel_rmse_mps = std::sqrt(sq_v / e.frames);
  }
  if (n_nees) e.nees_pos = nees / n_nees;
  if (gt.size() >= 3) {
    EvalOptions eo;
    eo.align = AlignMode::kPosYaw;
    eo.max_dt_ns = fromMilliseconds(1);
    eo.rpe_lengths_m = {};
    try {
      e.ate_m = evaluateTrajectories(gt, est, eo).ate_rmse_m;
    } catch (const Error&) {
      // Degenerate trajectory (e.g. no spread): the ATE stays NaN, reported as null.
    }
  }
  return e;
}

bool runFailed(const EstimateErrors& e, bool crashed) {
  return e.non_finite || crashed || e.frames == 0 || e.max_position_error_m > 2.0;
}

bool estimatesFinite(const std::vector<EstimatePair>& pairs) {
  return std::all_of(pairs.begin(), pairs.end(), [](const EstimatePair& p) {
    return p.estimate.T_W_B.translation().allFinite() && p.estimate.v_W_m_s.allFinite();
  });
}

std::string statusName(VisionStatus status) {
  switch (status) {
    case VisionStatus::kOk:
      return "ok";
    case VisionStatus::kDegraded:
      return "degraded";
    case VisionStatus::kPredicted:
      return "predicted";
    case VisionStatus::kLost:
      return "lost";
  }
  return "lost";
}

nlohmann::ordered_json jsonNumber(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

double numberFromJson(const nlohmann::ordered_json& j) {
  return j.is_number() ? j.get<double>() : NAN;
}

std::pair<double, double> medianAndP99(std::vector<double> v) {
  if (v.empty()) return {0.0, 0.0};
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  const double med = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  const size_t rank = static_cast<size_t>(std::ceil(0.99 * static_cast<double>(n)));
  return {med, v[std::max<size_t>(rank, 1) - 1]};
}

nlohmann::ordered_json medianP99Json(const std::vector<double>& ms) {
  const auto [med, p99] = medianAndP99(ms);
  nlohmann::ordered_json j;
  j["median"] = med;
  j["p99"] = p99;
  // The mean is what a realtime factor divides: a few slow frames (re-detection) move it.
  double sum = 0.0;
  for (const double v : ms) sum += v;
  j["mean"] = ms.empty() ? 0.0 : sum / static_cast<double>(ms.size());
  return j;
}

void writeJsonFile(const std::string& path, const nlohmann::ordered_json& j, int indent) {
  std::ofstream f(path);
  if (!f) throw Error(path + ": cannot open for writing");
  f << j.dump(indent) << "\n";
  if (!f) throw Error(path + ": write failed");
}

namespace {

std::string padded(const char* format, int width, const char* text) {
  char buf[256];
  std::snprintf(buf, sizeof(buf), format, width, text);
  return buf;
}

}  // namespace

std::string tableRow(const std::string& label, int label_width,
                     const std::vector<std::string>& headings, int width) {
  std::string row = padded("%-*s", label_width, label.c_str());
  for (const std::string& h : headings) row += padded(" %*s", width, h.c_str());
  return row + "\n";
}

std::string tableRow(const std::string& label, int label_width, const std::vector<double>& values,
                     int width) {
  std::string row = padded("%-*s", label_width, label.c_str());
  for (const double v : values) {
    char buf[64];
    if (std::isfinite(v)) {
      std::snprintf(buf, sizeof(buf), " %*.4f", width, v);
    } else {
      std::snprintf(buf, sizeof(buf), " %*s", width, "-");
    }
    row += buf;
  }
  return row + "\n";
}

}  // namespace quadvio::apps
