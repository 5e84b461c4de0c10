#include "quadvio/core/state.hpp"

namespace quadvio {

std::string toString(StateEstimate::Status status) {
  switch (status) {
    case StateEstimate::Status::kNotInitialised:
      return "not_initialised";
    case StateEstimate::Status::kTracking:
      return "tracking";
    case StateEstimate::Status::kDegraded:
      return "degraded";
    case StateEstimate::Status::kLost:
      return "lost";
    case StateEstimate::Status::kReinitialising:
      return "reinitialising";
  }
  return "unknown";
}

bool allFinite(const StateEstimate& e) {
  return e.T_W_B.translation().allFinite() && e.T_W_B.quaternion().coeffs().allFinite() &&
         e.v_W_m_s.allFinite() && e.omega_B_rad_s.allFinite() && e.bias_gyro_rad_s.allFinite() &&
         e.bias_accel_m_s2.allFinite() && (!e.covariance || e.covariance->allFinite());
}

}  // namespace quadvio
