#pragma once
// Physical constants used across modules: one value for the whole toolkit.

namespace quadvio {

/// Gravity magnitude used by the simulator, the estimators and the controllers (m/s^2): the
/// book's value (§4.2, §7.2). A sensor's range in "g" (e.g. the IMU's ±5 g) uses standard gravity,
/// 9.80665, instead (sim/sensors.hpp).
inline constexpr double kGravity_m_s2 = 9.81;

}  // namespace quadvio
