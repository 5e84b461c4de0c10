#include "quadvio/backend/factors/static_gravity_factor.hpp"

#include <cmath>

#include "quadvio/core/error.hpp"

namespace quadvio::backend {

StaticGravityResidual makeStaticGravityResidual(const Vec3& f_B, const Vec3& sigma_m_s2,
                                                double gravity_m_s2) {
  if (!(sigma_m_s2.allFinite() && sigma_m_s2.minCoeff() > 0.0) || !f_B.allFinite()) {
    throw Error(
        "StaticGravityFactor: the mean specific force must be finite and every sigma "
        "positive and finite");
  }
  return StaticGravityResidual{f_B, sigma_m_s2.cwiseInverse(), gravity_m_s2};
}

Vec3 staticGravityResidual(const StaticGravityResidual& m, const double* pose, const double* bias) {
  Vec3 r;
  m(pose, bias, r.data());
  return r;
}

ceres::CostFunction* createStaticGravityFactor(const StaticGravityResidual& m) {
  return new ceres::AutoDiffCostFunction<StaticGravityResidual, 3, 7, 6>(
      new StaticGravityResidual(m));
}

}  // namespace quadvio::backend
