#pragma once
// The vision-based road laws of §6.3.4 on the image-based state (core RoadState), a velocity-
// setpoint mode: the altitude law (6.128) on 1/omega with the gains of (6.131) corrected, the yaw
// law (6.132) on the road's angle, the longitudinal law (6.136)-(6.138) regulating the forward
// optical-flow speed, the lateral law (6.143)-(6.145) on (varsigma, varsigma'). The maths, signs
// and stability conditions: docs/control.md, "Road following".
#include <optional>
#include <string>

#include "quadvio/control/flight_controller.hpp"
#include "quadvio/control/mixer.hpp"
#include "quadvio/control/pd_loops.hpp"
#include "quadvio/control/types.hpp"
#include "quadvio/core/downward.hpp"
#include "quadvio/core/vehicle.hpp"

namespace quadvio {
class ConfigNode;
}

namespace quadvio::control {

/// config/controllers/road.yaml (keys in docs/config.md).
struct RoadLawParams {
  double attitude_rate_hz = 500.0;
  /// (6.131): the altitude's closed loop z'' = -kp (z - z_ref) - kd z'. The printed text asks
  /// k1^omega = K_im kp; since 1/omega = K_im z it is k1^omega = kp / K_im (and k2^omega = kd /
  /// K_im) that gives (6.131) -- the book's evident typo, corrected.
  double altitude_kp_1_s2 = 4.0;
  double altitude_kd_1_s = 3.6;
  double yaw_k1_1_s2 = 16.0;  ///< (6.132): tau_psi = -k2 psi' - k1 psi
  double yaw_k2_1_s = 8.0;
  /// (6.136): theta_ref = -k1 (V - V_ref), V the forward flow speed [px/s]: rad per px/s.
  double longitudinal_k1_rad_s_px = 7.4e-4;
  /// Ours, not the book's: an integral of the speed error, theta_ref -= ki int (V - V_ref) dt
  /// [rad/px], because the P law (6.136) leaves a steady error when drag (or an attitude bias)
  /// needs a steady tilt, and lets the hover drift along the road as a random walk. int V dt is
  /// the distance flown in flow pixels, so this is a PD on the flow-integrated position. Its
  /// contribution is clipped to max_tilt_rad and reset when the state is lost. 0: the book's law.
  double longitudinal_ki_rad_px = 5.5e-4;
  /// Ours: integral action on that flow-integrated distance d = int (V - V_ref) dt, theta_ref -=
  /// kii int d dt [rad/(px s)]: the PD on d holds a constant force (drag, the air's slow part, an
  /// attitude bias) only with a standing offset; the integral takes it up, as the velocity
  /// integral of PX4's position controller does. Clipped to max_integral_tilt_rad, reset when the
  /// state is lost. 0: no integral.
  double longitudinal_kii_rad_px_s = 1.4e-4;
  AnglePdGains pitch{144.0, 16.8};  ///< (6.138)
  /// (6.143): phi_ref = -k2 varsigma' - k1 varsigma [rad/px, rad s/px].
  double lateral_k1_rad_px = 5.5e-4;
  double lateral_k2_rad_s_px = 7.4e-4;
  /// Ours: phi_ref -= ki int (varsigma - varsigma_ref) dt [rad/(px s)], for the same reason as
  /// longitudinal_kii_rad_px_s (the PD (6.143) stands off the barrier by k1^-1 times the tilt a
  /// constant force needs). Clipped to max_integral_tilt_rad, reset when lost. 0: the book's law.
  double lateral_ki_rad_px_s = 1.4e-4;
  AnglePdGains roll{144.0, 16.8};  ///< (6.145)
  double max_tilt_rad = 10.0 * M_PI / 180.0;
  /// The clip of each integral's tilt (anti-windup): a force up to m g tan of it is taken up.
  double max_integral_tilt_rad = 3.0 * M_PI / 180.0;
  double max_climb_acc_m_s2 = 3.0;  ///< |k1 (.) + k2 (.)| of (6.128) clipped to this

  static RoadLawParams fromConfig(const ConfigNode& node);
  static RoadLawParams loadFile(const std::string& path);
};

/// What the road laws regulate to: 1/omega (the altitude), varsigma (0: over the barrier), the
/// road's angle (0: along the road) and the forward flow speed (the velocity set-point).
struct RoadSetpoint {
  double inv_omega_1_px = 0.0;
  double varsigma_px = 0.0;
  double road_angle_rad = 0.0;
  double forward_flow_px_s = 0.0;
};

/// (6.128): the thrust u [N] for the image-based altitude and its rate, with the corrected
/// (6.131) gains; `*saturated` when the acceleration term was clipped.
double roadAltitudeThrust(const RoadLawParams& p, double mass_kg, double gravity_m_s2,
                          double K_im_1_px_m, double inv_omega_1_px, double inv_omega_rate_1_px_s,
                          double inv_omega_ref_1_px, double roll_rad, double pitch_rad,
                          bool* saturated = nullptr);
/// (6.136): theta_ref of the road's forward axis [rad] (positive: accelerate forward), plus the
/// integral term's contribution `integral_rad` (-ki int (V - V_ref) dt, already clipped).
double roadForwardTiltReference(const RoadLawParams& p, double forward_flow_px_s,
                                double forward_flow_ref_px_s, double integral_rad = 0.0);
/// (6.143): phi_ref of the road's lateral axis [rad] (positive: accelerate towards the right
/// border, i.e. increasing varsigma), plus the integral term's contribution `integral_rad`
/// (-ki int (varsigma - varsigma_ref) dt, already clipped).
double roadLateralTiltReference(const RoadLawParams& p, double varsigma_px,
                                double varsigma_rate_px_s, double varsigma_ref_px,
                                double integral_rad = 0.0);
/// The two road-axis references as the body's (roll, pitch) references when the body is turned by
/// road_angle_rad from the road: the wanted horizontal acceleration g (theta_ref along the road,
/// phi_ref across it) expressed in the heading frame; each clipped to max_tilt_rad.
Eigen::Vector2d roadTiltToBody(const RoadLawParams& p, double forward_ref_rad,
                               double lateral_ref_rad, double road_angle_rad);

/// The cascade on the road state: the laws above at the vision rate (latched), the attitude PDs
/// (6.138), (6.145) and the yaw law (6.132) at the attitude rate, torques and mixer as in
/// FlightController. A state that is lost (or not finite) makes it hold level attitude and the
/// hover thrust (m g / cos theta cos phi), the yaw rate damped: no feedback, no NaN.
class RoadFlightController {
 public:
  RoadFlightController(const RoadLawParams& params, const VehicleParams& vehicle,
                       double gravity_m_s2 = 9.81);

  /// Non-decreasing t_ns (throws quadvio::Error otherwise or on a non-finite attitude). A new
  /// road state (a t_ns newer than the last latched) is latched when it arrives.
  FlightCommand update(Timestamp t_ns, const RoadState& state, const AttitudeState& attitude,
                       const RoadSetpoint& setpoint);
  void reset();
  const RoadLawParams& params() const { return p_; }
  bool stateValid() const { return valid_; }

 private:
  RoadLawParams p_;
  VehicleParams vehicle_;
  double g_;
  XMixer mixer_;
  Duration attitude_period_ns_;
  std::optional<Timestamp> last_t_ns_, next_attitude_ns_;
  std::optional<Timestamp> latched_t_ns_;
  RoadState latched_;
  bool valid_ = false;
  double yaw_at_latch_rad_ = 0.0;
  double forward_integral_rad_ = 0.0;           ///< -ki int (V - V_ref) dt, clipped
  double forward_distance_px_ = 0.0;            ///< int (V - V_ref) dt
  double forward_distance_integral_rad_ = 0.0;  ///< -kii int int (V - V_ref) dt dt, clipped
  double lateral_integral_rad_ = 0.0;           ///< -ki int (varsigma - varsigma_ref) dt, clipped
  bool need_yaw_at_latch_ = false;
  /// While the road is lost: the altimeter's height to hold (its first reading after the loss).
  std::optional<double> altitude_hold_m_;
  FlightCommand last_;
};

}  // namespace quadvio::control
