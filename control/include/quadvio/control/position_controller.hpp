#pragma once
// The position-controller interface of the cascade: latched at the position (vision) rate,
// evaluated at the attitude rate (docs/control.md, "The cascade").
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "quadvio/control/position_laws.hpp"
#include "quadvio/core/constants.hpp"

namespace quadvio::control {

/// Translational state in the heading frame H = W rotated by the yaw, where (6.17)-(6.18) hold
/// for any heading.
struct HorizontalState {
  Eigen::Vector2d error_H_m = Eigen::Vector2d::Zero();  ///< (x - x_d, y - y_d)
  Eigen::Vector2d vel_H_m_s = Eigen::Vector2d::Zero();
};

/// Roll and pitch with their Euler-angle rates, at the attitude rate.
struct TiltState {
  double roll_rad = 0.0;
  double pitch_rad = 0.0;
  double roll_rate_rad_s = 0.0;
  double pitch_rate_rad_s = 0.0;
};

/// What the law wants from the tilt: Euler-angle accelerations (phi'', theta'') [rad/s^2].
struct TiltCommand {
  double roll_acc_rad_s2 = 0.0;
  double pitch_acc_rad_s2 = 0.0;
  bool saturated = false;
};

class PositionController {
 public:
  PositionController(PositionLawParams params, double gravity_m_s2);

  const std::string& name() const { return name_; }
  const PositionLawParams& params() const { return params_; }

  /// Position rate: latch the translational state; command() uses it until the next call.
  void setHorizontalState(const HorizontalState& state) { horizontal_ = state; }
  const HorizontalState& horizontalState() const { return horizontal_; }

  /// Attitude rate: the x-theta law gives theta'', the y-phi law (on -y) gives phi''.
  TiltCommand command(const TiltState& tilt) const;

  /// The (roll, pitch) [rad] at which command() is zero with zero angular rates: the attitude
  /// reference the law holds for the latched state. For pd it is (6.46), (6.33) after the tilt
  /// clip; for backstepping -(k1 e + k2 e') / (g k3); found by bisection for every law (the
  /// laws are monotone in the angle).
  Eigen::Vector2d tiltReference() const;

  /// One axis, for tests and diagnostics.
  AxisCommand axisCommand(Axis axis, const AxisState& s) const;

 private:
  AxisState axisState(Axis axis, const TiltState& tilt) const;

  PositionLawParams params_;
  double gravity_m_s2_;
  std::string name_;
  HorizontalState horizontal_;
};

/// The law names makePositionController() accepts.
std::vector<std::string> positionControllerNames();

/// Builds the law `name` from its config section (e.g. the `nested_saturation:` mapping of
/// config/controllers/nested_saturation.yaml). Throws ConfigError naming the key.
std::unique_ptr<PositionController> makePositionController(const std::string& name,
                                                           const ConfigNode& config,
                                                           double gravity_m_s2 = kGravity_m_s2);

}  // namespace quadvio::control
