#pragma once
// Open-loop replay of recorded motion: the vehicle follows a TrajectorySpline exactly (no
// physics, no controller) and the same sensor models as the closed loop measure it, at the same
// rates and with the same seeded noise streams. Every estimator then sees the very same data.
#include <functional>

#include "quadvio/core/constants.hpp"
#include "quadvio/sim/sensors.hpp"
#include "quadvio/sim/simulator.hpp"
#include "quadvio/sim/trajectory_spline.hpp"

namespace quadvio::sim {

class ReplaySimulator {
 public:
  /// `ray` gives the distance to the first surface along a direction (for the ultrasonic
  /// sensor); by default the floor z = 0. The sim clock starts at 0 at the spline's start.
  using RayFn = SensorSchedule::RayFn;
  ReplaySimulator(const TrajectorySpline& spline, const SensorSuiteParams& sensors,
                  std::uint64_t seed, RayFn ray = {}, Duration step_ns = fromMicroseconds(1000),
                  double gravity_m_s2 = kGravity_m_s2);

  /// Advances one step and emits every measurement due, as Simulator::step does.
  void step(SensorSink* sink);
  bool done() const { return truth_.t_ns >= duration_ns_; }
  Timestamp now() const { return truth_.t_ns; }
  const TrueState& truth() const { return truth_; }
  GroundTruthRecord groundTruth() const;
  Duration durationNs() const { return duration_ns_; }

 private:
  TrueState stateAt(Timestamp t_sim_ns) const;
  ImuTruth imuTruth(const TrueState& s) const;

  const TrajectorySpline& spline_;
  RayFn ray_;
  Duration step_ns_;
  Duration duration_ns_;
  TrueState truth_;
  SensorSchedule sensors_;
};

}  // namespace quadvio::sim
