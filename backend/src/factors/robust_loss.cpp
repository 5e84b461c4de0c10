#include "quadvio/backend/factors/robust_loss.hpp"

#include <cmath>
#include <string>

#include "quadvio/core/error.hpp"

namespace quadvio::backend {

ceres::LossFunction* makeRobustLoss(RobustLoss loss, double scale) {
  if (loss != RobustLoss::kNone && !(std::isfinite(scale) && scale > 0.0)) {
    throw Error("makeRobustLoss: scale must be positive and finite (got " + std::to_string(scale) +
                ")");
  }
  switch (loss) {
    case RobustLoss::kNone:
      return nullptr;
    case RobustLoss::kHuber:
      return new ceres::HuberLoss(scale);
    case RobustLoss::kCauchy:
      return new ceres::CauchyLoss(scale);
  }
  return nullptr;
}

}  // namespace quadvio::backend
