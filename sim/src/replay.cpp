#include "quadvio/sim/replay.hpp"

#include <algorithm>
#include <cmath>

#include "ground_truth_record.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::sim {

namespace {
// Flat floor z = 0, when no scene is given.
double floorRay(const Vec3& o, const Vec3& d, double max_m) {
  if (d.z() >= -1e-9) return -1.0;
  const double r = -o.z() / d.normalized().z();
  return r >= 0 && r <= max_m ? r : -1.0;
}
}  // namespace

ReplaySimulator::ReplaySimulator(const TrajectorySpline& spline, const SensorSuiteParams& s,
                                 std::uint64_t seed, RayFn ray, Duration step_ns, double g)
    : spline_(spline),
      ray_(ray ? std::move(ray) : RayFn(floorRay)),
      step_ns_(step_ns),
      duration_ns_(spline.endNs() - spline.startNs()),
      truth_(stateAt(0)),
      sensors_(s, seed, g, step_ns, truth_) {}

TrueState ReplaySimulator::stateAt(Timestamp t) const {
  const Timestamp ts = spline_.startNs() + t;
  TrueState s;
  s.t_ns = t;
  s.T_W_B = spline_.pose(ts);
  s.v_W_m_s = spline_.velocityW(ts);
  // Body rate by a central difference of the C2 rotation spline (exact to O(h^2)); one-sided at
  // the spline's ends, where pose() clamps (a central difference there would halve the rate).
  const Duration h = fromMicroseconds(100);
  const Timestamp ta = std::max(ts - h, spline_.startNs()), tb = std::min(ts + h, spline_.endNs());
  const Quat qa = spline_.pose(ta).quaternion(), qb = spline_.pose(tb).quaternion();
  s.omega_B_rad_s =
      s.T_W_B.quaternion().conjugate() * (qa * logSO3(qa.conjugate() * qb)) / toSeconds(tb - ta);
  return s;
}

GroundTruthRecord ReplaySimulator::groundTruth() const {
  return detail::groundTruthRecord(truth_, sensors_.imu());
}

ImuTruth ReplaySimulator::imuTruth(const TrueState& s) const {
  ImuTruth t;
  t.t_ns = s.t_ns;
  t.omega_B_rad_s = s.omega_B_rad_s;
  t.specific_force_B_m_s2 = specificForceB(
      s.T_W_B.quaternion(), spline_.accelerationW(spline_.startNs() + s.t_ns), sensors_.gravity());
  return t;
}

void ReplaySimulator::step(SensorSink* sink) {
  // The spline's exact rate and specific force at each tick: no latency, unlike the closed loop.
  if (truth_.t_ns == 0) {
    sensors_.emitImu(imuTruth(truth_), sink);
    sensors_.emit(truth_, sink, ray_);
  }
  truth_ = stateAt(truth_.t_ns + step_ns_);
  sensors_.emitImu(imuTruth(truth_), sink);
  sensors_.emit(truth_, sink, ray_);
}

}  // namespace quadvio::sim
