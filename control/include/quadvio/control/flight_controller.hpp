#pragma once
// The cascade of §6.1.4 / §6.2.3 (docs/control.md): a position loop at the vision rate (13 Hz by
// default) latches position and velocity from the latest StateEstimate, possibly stale, and holds
// them; an attitude loop at 500 Hz evaluates the selected x-theta / y-phi law with the current
// attitude, the altitude PD (6.11) and the yaw PD (6.12), maps the Euler-angle accelerations to
// body torques and mixes them into the four rotor speeds.
#include <array>
#include <memory>
#include <optional>
#include <string>

#include "quadvio/control/mixer.hpp"
#include "quadvio/control/pd_loops.hpp"
#include "quadvio/control/position_controller.hpp"
#include "quadvio/control/types.hpp"
#include "quadvio/core/constants.hpp"
#include "quadvio/core/state.hpp"
#include "quadvio/core/vehicle.hpp"

namespace quadvio::control {

struct FlightControllerConfig {
  double attitude_rate_hz = 0.0;        ///< attitude loop, torques and mixer
  double position_rate_hz = 0.0;        ///< position and altitude loops (the book: 13 Hz, §7.2.4)
  AltitudePdParams altitude;            ///< (6.11), §6.4
  AnglePdGains yaw;                     ///< (6.12)
  PositionLawParams law;                ///< selected by the file's `controller:` key
  double gravity_m_s2 = kGravity_m_s2;  ///< not read from the file

  std::string lawName() const { return control::lawName(law); }
  /// Multi-line, key: value, for logs and reports.
  std::string describe() const;
};

/// Reads a config/controllers/*.yaml file (keys in docs/config.md). Throws ConfigError naming
/// file, line and key.
FlightControllerConfig loadFlightControllerConfig(const std::string& path);
FlightControllerConfig flightControllerConfigFromNode(const ConfigNode& root);

/// One call's output: the rotor commands and what led to them.
struct FlightCommand {
  std::array<double, 4> rotor_speed_rad_s{};  ///< VehicleParams order
  double thrust_cmd_N = 0.0;                  ///< (6.11) before the mixer
  double thrust_N = 0.0;                      ///< what the mixer delivers
  Vec3 torque_cmd_B_N_m = Vec3::Zero();
  Vec3 torque_B_N_m = Vec3::Zero();          ///< delivered
  Vec3 euler_acc_cmd_rad_s2 = Vec3::Zero();  ///< (phi'', theta'', psi'') wanted by the laws
  Vec3 rpy_ref_rad = Vec3::Zero();           ///< roll, pitch: PositionController::tiltReference()
  double z_ref_m = 0.0;
  Vec3 rpy_rad = Vec3::Zero();    ///< attitude used
  bool attitude_updated = false;  ///< this call ran the attitude loop (else: held command)
  bool position_updated = false;  ///< this call latched a new estimate
  bool estimate_valid = false;    ///< the latched estimate was tracking or degraded
  Duration estimate_age_ns = 0;   ///< t_ns - estimate.t_ns at the last latch
  struct Saturation {
    bool tilt_law = false;           ///< the x-theta / y-phi law clipped (tilt limit, sigma_b)
    bool altitude = false;           ///< §6.4 asymmetric saturation active
    bool tilt_compensation = false;  ///< cos(theta) cos(phi) floored
    bool mixer_thrust = false;
    bool mixer_roll_pitch = false;
    bool mixer_yaw = false;
  } saturation;
};

class FlightController {
 public:
  FlightController(const FlightControllerConfig& config, const VehicleParams& vehicle);

  /// Call as often as the caller likes with non-decreasing t_ns (throws quadvio::Error if time
  /// goes back or the attitude is not finite). The position loop latches `estimate` when its
  /// period is due (an estimate not tracking or degraded, or not finite, is not latched: the
  /// last one is held, at start the setpoint, i.e. zero error; a finite lost estimate makes the
  /// laws hold level attitude, zero horizontal error and velocity, while the altitude PD uses
  /// its z and v_z); the attitude loop runs when due, otherwise the last command is returned.
  FlightCommand update(Timestamp t_ns, const StateEstimate& estimate, const AttitudeState& attitude,
                       const PositionSetpoint& setpoint);

  /// Forgets latched state and schedules (next update runs both loops).
  void reset();

  const FlightControllerConfig& config() const { return config_; }
  const PositionController& positionController() const { return position_; }
  Duration attitudePeriodNs() const { return attitude_period_ns_; }
  Duration positionPeriodNs() const { return position_period_ns_; }

 private:
  void latchPosition(Timestamp t_ns, const StateEstimate& estimate,
                     const PositionSetpoint& setpoint);

  FlightControllerConfig config_;
  VehicleParams vehicle_;
  XMixer mixer_;
  PositionController position_;
  Duration attitude_period_ns_;
  Duration position_period_ns_;
  std::optional<Timestamp> last_t_ns_;
  std::optional<Timestamp> next_attitude_ns_;
  std::optional<Timestamp> next_position_ns_;
  AltitudePdTerm altitude_term_;
  double z_ref_m_ = 0.0;
  Eigen::Vector2d tilt_ref_rad_ = Eigen::Vector2d::Zero();  // roll, pitch held by the laws
  bool estimate_valid_ = false;
  Duration estimate_age_ns_ = 0;
  FlightCommand last_;
};

}  // namespace quadvio::control
