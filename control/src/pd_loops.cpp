#include "quadvio/control/pd_loops.hpp"
#include "quadvio/core/constants.hpp"

#include <algorithm>
#include <cmath>

#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::control {

AnglePdGains AnglePdGains::fromConfig(const ConfigNode& node) {
  node.requireOnlyKeys({"kp_1_s2", "kv_1_s"});
  AnglePdGains g;
  g.kp_1_s2 = node.getDouble("kp_1_s2", 1e-6, 1e6);
  g.kv_1_s = node.getDouble("kv_1_s", 1e-6, 1e4);
  return g;
}

double anglePd(const AnglePdGains& gains, double error_rad, double rate_rad_s) {
  return -gains.kv_1_s * rate_rad_s - gains.kp_1_s2 * error_rad;
}

double wrapAngle(double a) {
  const double two_pi = 2.0 * M_PI;
  a = std::fmod(a + M_PI, two_pi);
  if (a < 0.0) a += two_pi;
  return a - M_PI;
}

AltitudePdParams AltitudePdParams::fromConfig(const ConfigNode& node) {
  node.requireOnlyKeys({"kp_N_m", "kv_N_s_m", "asymmetric_saturation"});
  AltitudePdParams p;
  p.kp_N_m = node.getDouble("kp_N_m", 1e-6, 1e4);
  p.kv_N_s_m = node.getDouble("kv_N_s_m", 1e-6, 1e4);
  const ConfigNode a = node.child("asymmetric_saturation");
  a.requireOnlyKeys({"enabled", "up_limit_m_s2", "down_limit_m_s2"});
  p.asymmetric.enabled = a.getBool("enabled");
  p.asymmetric.up_limit_m_s2 = a.getDouble("up_limit_m_s2", 0.01, 100.0);
  p.asymmetric.down_limit_m_s2 = a.getDouble("down_limit_m_s2", 0.01, kGravity_m_s2);
  if (p.asymmetric.enabled && p.asymmetric.down_limit_m_s2 >= p.asymmetric.up_limit_m_s2) {
    // §6.4: the descent must saturate sooner than the ascent.
    throw ConfigError(a.where("down_limit_m_s2") + ": must be below up_limit_m_s2 (" +
                      std::to_string(p.asymmetric.up_limit_m_s2) + ") when enabled");
  }
  return p;
}

AltitudePdTerm altitudePdTerm(const AltitudePdParams& p, double mass_kg, double error_m,
                              double vel_m_s) {
  AltitudePdTerm out;
  out.force_N = -p.kv_N_s_m * vel_m_s - p.kp_N_m * error_m;  // (6.11)
  if (p.asymmetric.enabled) {
    const double up = mass_kg * p.asymmetric.up_limit_m_s2;
    const double down = mass_kg * p.asymmetric.down_limit_m_s2;
    const double clipped = std::clamp(out.force_N, -down, up);
    out.saturated = clipped != out.force_N;
    out.force_N = clipped;
  }
  return out;
}

double tiltCompensatedThrust(double pd_force_N, double mass_kg, double gravity_m_s2,
                             double roll_rad, double pitch_rad, bool* tilt_limited) {
  const double c = std::cos(roll_rad) * std::cos(pitch_rad);
  const double c_used = std::max(c, kMinTiltCos);
  if (tilt_limited) *tilt_limited = c < kMinTiltCos;
  return std::max(0.0, (pd_force_N + mass_kg * gravity_m_s2) / c_used);  // (6.11)
}

}  // namespace quadvio::control
