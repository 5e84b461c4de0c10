#pragma once
// What Simulator and ReplaySimulator report as ground truth: the true state and the IMU's
// current biases.
#include "quadvio/sim/sensors.hpp"
#include "quadvio/sim/simulator.hpp"

namespace quadvio::sim::detail {

inline GroundTruthRecord groundTruthRecord(const TrueState& truth, const ImuSimulator& imu) {
  GroundTruthRecord r;
  r.state = truth;
  r.bias_gyro_rad_s = imu.biasGyro();
  r.bias_accel_m_s2 = imu.biasAccel();
  return r;
}

}  // namespace quadvio::sim::detail
