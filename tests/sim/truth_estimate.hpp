#pragma once
// The simulator's true state handed to a controller as its estimate (the closed-loop sim tests
// that fly on truth).
#include "quadvio/core/state.hpp"
#include "quadvio/sim/sensors.hpp"

namespace quadvio::test {

/// A perfect estimate at t_ns: the true pose, velocity and body rates, with `status`.
inline StateEstimate truthEstimate(
    const sim::TrueState& truth, Timestamp t_ns,
    StateEstimate::Status status = StateEstimate::Status::kTracking) {
  StateEstimate e;
  e.t_ns = t_ns;
  e.T_W_B = truth.T_W_B;
  e.v_W_m_s = truth.v_W_m_s;
  e.omega_B_rad_s = truth.omega_B_rad_s;
  e.status = status;
  return e;
}

}  // namespace quadvio::test
