#pragma once
// What the two cascades (FlightController, RoadFlightController) share around their laws: the
// fixed-rate schedule of a loop, the held command between attitude steps, the Euler attitude the
// laws see and the last stage, Euler accelerations to body torque to rotor speeds.
#include <algorithm>
#include <cmath>
#include <optional>

#include "quadvio/control/attitude_kinematics.hpp"
#include "quadvio/control/flight_controller.hpp"
#include "quadvio/control/mixer.hpp"

namespace quadvio::control::detail {

/// Advances a fixed-rate schedule; returns true when the loop is due at t.
inline bool due(std::optional<Timestamp>* next, Timestamp t, Duration period) {
  if (next->has_value() && t < **next) return false;
  if (!next->has_value()) {
    *next = t + period;
  } else {
    **next += period;
    if (**next <= t) **next = t + period;  // fell behind by more than a period: resynchronise
  }
  return true;
}

/// Between attitude steps: the last command, marked as not updated.
inline FlightCommand heldCommand(const FlightCommand& last, bool position_updated) {
  FlightCommand held = last;
  held.attitude_updated = false;
  held.position_updated = position_updated;
  return held;
}

/// Z-Y-X roll, pitch, yaw of the attitude and their rates. The rates are undefined at +-90 deg of
/// pitch (the laws are meaningless there anyway): the pitch is kept short of it.
struct EulerAttitude {
  Vec3 rpy_rad;
  Vec3 rates_rad_s;
};
inline EulerAttitude eulerAttitude(const AttitudeState& attitude) {
  EulerAttitude e;
  e.rpy_rad = rollPitchYawFromRotation(attitude.q_W_B.toRotationMatrix());
  constexpr double kMaxPitch = M_PI / 2 - 1e-3;
  e.rpy_rad.y() = std::clamp(e.rpy_rad.y(), -kMaxPitch, kMaxPitch);
  e.rates_rad_s = eulerRatesFromBodyRates(e.rpy_rad, attitude.omega_B_rad_s);
  return e;
}

/// The last stage: out->euler_acc_cmd_rad_s2 at out->rpy_rad as a body torque, mixed into the
/// rotor speeds; sets the commanded and delivered torque and thrust and the mixer's flags.
inline void torqueAndMix(const XMixer& mixer, const Vec3& inertia_kg_m2, const Vec3& omega_B_rad_s,
                         FlightCommand* out) {
  out->torque_cmd_B_N_m = bodyTorqueForEulerAcceleration(out->rpy_rad, omega_B_rad_s,
                                                         out->euler_acc_cmd_rad_s2, inertia_kg_m2);
  const MixerOutput mix = mixer.mix(out->thrust_cmd_N, out->torque_cmd_B_N_m);
  out->rotor_speed_rad_s = mix.rotor_speed_rad_s;
  out->thrust_N = mix.achieved[0];
  out->torque_B_N_m = mix.achieved.tail<3>();
  out->saturation.mixer_thrust = mix.thrust_saturated;
  out->saturation.mixer_roll_pitch = mix.roll_pitch_saturated;
  out->saturation.mixer_yaw = mix.yaw_saturated;
}

}  // namespace quadvio::control::detail
