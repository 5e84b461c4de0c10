#pragma once
#include <optional>
#include <string>

#include "quadvio/core/geometry.hpp"
#include "quadvio/core/time.hpp"

namespace quadvio {

/// What every estimator outputs and every controller consumes.
struct StateEstimate {
  /// The estimator's health (issue 18; docs/estimators.md, "Health"): kTracking is "ok";
  /// kDegraded: usable but a sensor is faulty or missing (the reason says which); kLost: the
  /// estimate is not to be trusted; kReinitialising: lost, restarting from the last estimate.
  enum class Status { kNotInitialised, kTracking, kDegraded, kLost, kReinitialising };
  using Covariance = Eigen::Matrix<double, 15, 15>;

  Timestamp t_ns = 0;
  SE3 T_W_B;
  Vec3 v_W_m_s = Vec3::Zero();
  Vec3 omega_B_rad_s = Vec3::Zero();  ///< body rate (bias-corrected gyro), for damping terms
  Vec3 bias_gyro_rad_s = Vec3::Zero();
  Vec3 bias_accel_m_s2 = Vec3::Zero();
  /// Order: position (3), rotation as a right perturbation (3), velocity (3), gyro bias (3),
  /// accelerometer bias (3). Empty when the estimator does not provide one.
  std::optional<Covariance> covariance;
  Status status = Status::kNotInitialised;
  /// Why the status is not kTracking (empty when it is): the fault seen and its figure.
  std::string status_reason;
};

/// Every number of the estimate (pose, velocity, rate, biases, covariance if any) is finite.
bool allFinite(const StateEstimate& e);

std::string toString(StateEstimate::Status status);

}  // namespace quadvio
