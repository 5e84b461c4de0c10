#include "quadvio/backend/filters/book_filter_inputs.hpp"

#include <cmath>

namespace quadvio::backend {

RangeHeightGate::Verdict RangeHeightGate::check(double height_m, std::optional<double> estimate_m,
                                                const UltrasonicOptions& us) {
  const bool consistent =
      last_height_m_ && std::abs(height_m - *last_height_m_) <= us.relock_consistency_m;
  consistent_run_ = consistent ? consistent_run_ + 1 : 1;
  last_height_m_ = height_m;
  const bool gated = estimate_m && us.max_innovation_m > 0.0 &&
                     std::abs(height_m - *estimate_m) > us.max_innovation_m;
  if (!gated) return Verdict::kUsed;
  if (us.relock_after_samples == 0 || consistent_run_ < us.relock_after_samples) {
    return Verdict::kRejected;
  }
  return Verdict::kRelocked;
}

}  // namespace quadvio::backend
