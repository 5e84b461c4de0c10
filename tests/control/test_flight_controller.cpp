#include <gtest/gtest.h>

#include <cmath>

#include "quadvio/control/flight_controller.hpp"
#include "quadvio/core/error.hpp"
#include "test_util.hpp"

using namespace quadvio;
using namespace quadvio::control;

namespace {
VehicleParams xFlyer() {
  return loadVehicleParams(std::string(QUADVIO_SOURCE_DIR) + "/config/vehicles/x_flyer.yaml");
}
FlightControllerConfig shipped(const std::string& name) {
  return loadFlightControllerConfig(std::string(QUADVIO_SOURCE_DIR) + "/config/controllers/" +
                                    name + ".yaml");
}
StateEstimate estimateAt(Timestamp t, const Vec3& p, double yaw = 0.0) {
  StateEstimate e;
  e.t_ns = t;
  e.T_W_B = SE3(rotationFromRollPitchYaw(0, 0, yaw), p);
  e.status = StateEstimate::Status::kTracking;
  return e;
}
AttitudeState levelAt(Timestamp t, double yaw = 0.0) {
  AttitudeState a;
  a.t_ns = t;
  a.q_W_B = Quat(rotationFromRollPitchYaw(0, 0, yaw));
  return a;
}
}  // namespace

TEST(FlightController, HoverAtTheSetpointCommandsHoverSpeeds) {
  const VehicleParams v = xFlyer();
  for (const std::string& name : positionControllerNames()) {
    FlightController fc(shipped(name), v);
    PositionSetpoint sp;
    sp.p_W_m = Vec3(1.0, 2.0, 1.5);
    const FlightCommand c = fc.update(0, estimateAt(0, sp.p_W_m), levelAt(0), sp);
    for (double w : c.rotor_speed_rad_s) EXPECT_NEAR(w, v.hoverRotorSpeed(9.81), 1e-6) << name;
    EXPECT_NEAR(c.thrust_N, v.mass_kg * 9.81, 1e-9);
    EXPECT_TRUE(c.attitude_updated && c.position_updated && c.estimate_valid);
  }
}

TEST(FlightController, LoopsRunAtTheirRatesAndHoldBetween) {
  const VehicleParams v = xFlyer();
  FlightController fc(shipped("pd"), v);
  PositionSetpoint sp;
  sp.p_W_m = Vec3(0, 0, 1.5);
  int att = 0, pos = 0;
  FlightCommand prev;
  for (int k = 0; k < 1000; ++k) {  // 1 s at 1 kHz
    const Timestamp t = k * fromMilliseconds(1);
    // The estimate changes every call; only latched values may act.
    const FlightCommand c = fc.update(t, estimateAt(t, Vec3(0.001 * k, 0, 1.5)), levelAt(t), sp);
    att += c.attitude_updated ? 1 : 0;
    pos += c.position_updated ? 1 : 0;
    if (!c.attitude_updated) {
      EXPECT_EQ(c.rotor_speed_rad_s, prev.rotor_speed_rad_s);
    }
    prev = c;
  }
  EXPECT_EQ(att, 500);  // t = 0, 2, ..., 998 ms
  EXPECT_EQ(pos, 13);   // t = 0, 76.9, ..., 923 ms
  EXPECT_EQ(fc.attitudePeriodNs(), 2'000'000);
  EXPECT_EQ(fc.positionPeriodNs(), 76'923'077);
}

TEST(FlightController, StaleOrUninitialisedEstimatesAreHeldNotLatched) {
  const VehicleParams v = xFlyer();
  FlightController fc(shipped("backstepping"), v);
  PositionSetpoint sp;
  sp.p_W_m = Vec3(0, 0, 1.5);
  // A 40 ms old estimate, 0.5 m ahead: the age is reported, the vehicle pitches back.
  const Timestamp t0 = fromMilliseconds(100);
  FlightCommand c =
      fc.update(t0, estimateAt(t0 - fromMilliseconds(40), Vec3(0.5, 0, 1.5)), levelAt(t0), sp);
  EXPECT_EQ(c.estimate_age_ns, fromMilliseconds(40));
  EXPECT_LT(c.euler_acc_cmd_rad_s2.y(), 0.0);
  EXPECT_LT(c.rpy_ref_rad.y(), 0.0);
  const double held_ref = c.rpy_ref_rad.y();
  // Next position tick: the estimator is not initialised (again) and reports nonsense; the last
  // latch is held.
  StateEstimate lost = estimateAt(0, Vec3(-100, 0, 0));
  lost.status = StateEstimate::Status::kNotInitialised;
  const Timestamp t1 = t0 + fc.positionPeriodNs();
  c = fc.update(t1, lost, levelAt(t1), sp);
  EXPECT_TRUE(c.position_updated);
  EXPECT_FALSE(c.estimate_valid);
  EXPECT_NEAR(c.rpy_ref_rad.y(), held_ref, 1e-12);
  // Non-finite numbers from a tracking estimator are not latched either.
  StateEstimate nan_est = estimateAt(t1, Vec3(std::nan(""), 0, 1.5));
  const Timestamp t2 = t1 + fc.positionPeriodNs();
  c = fc.update(t2, nan_est, levelAt(t2), sp);
  EXPECT_TRUE(c.position_updated);
  EXPECT_FALSE(c.estimate_valid);
  for (double w : c.rotor_speed_rad_s) EXPECT_TRUE(std::isfinite(w));
  EXPECT_NEAR(c.rpy_ref_rad.y(), held_ref, 1e-12);
  EXPECT_THROW(fc.update(t2 - 1, lost, levelAt(t2), sp), Error);
  AttitudeState bad = levelAt(t2);
  bad.omega_B_rad_s.x() = std::nan("");
  EXPECT_THROW(fc.update(t2 + fc.attitudePeriodNs(), lost, bad, sp), Error);
}

TEST(FlightController, LostEstimatesHoldLevelAttitudeAndTheAltitude) {
  const VehicleParams v = xFlyer();
  for (const std::string& name : positionControllerNames()) {
    FlightController fc(shipped(name), v);
    PositionSetpoint sp;
    sp.p_W_m = Vec3(0, 0, 1.5);
    // Tracking, 0.3 m off and moving: the laws tilt the vehicle back.
    const Timestamp t0 = fromMilliseconds(100);
    StateEstimate e = estimateAt(t0, Vec3(0.3, -0.2, 1.5));
    e.v_W_m_s = Vec3(0.2, 0.1, 0.0);
    FlightCommand c = fc.update(t0, e, levelAt(t0), sp);
    EXPECT_GT(c.rpy_ref_rad.head<2>().norm(), 1e-3) << name;
    // Lost: whatever horizontal position and velocity it reports, the tilt reference is level,
    // and a level vehicle gets no roll/pitch acceleration.
    StateEstimate lost = estimateAt(t0, Vec3(-100, 40, 1.5));
    lost.v_W_m_s = Vec3(3.0, -2.0, 0.0);
    lost.status = StateEstimate::Status::kLost;
    Timestamp t = t0 + fc.positionPeriodNs();
    c = fc.update(t, lost, levelAt(t), sp);
    EXPECT_TRUE(c.position_updated) << name;
    EXPECT_FALSE(c.estimate_valid) << name;
    EXPECT_NEAR(c.rpy_ref_rad.x(), 0.0, 1e-9) << name;
    EXPECT_NEAR(c.rpy_ref_rad.y(), 0.0, 1e-9) << name;
    EXPECT_NEAR(c.euler_acc_cmd_rad_s2.x(), 0.0, 1e-9) << name;
    EXPECT_NEAR(c.euler_acc_cmd_rad_s2.y(), 0.0, 1e-9) << name;
    // At the set altitude, at rest: hover thrust. 0.2 m low: more thrust; sinking: more too.
    EXPECT_NEAR(c.thrust_N, v.mass_kg * 9.81, 1e-9) << name;
    lost.T_W_B = SE3(Quat::Identity(), Vec3(-100, 40, 1.3));
    t += fc.positionPeriodNs();
    c = fc.update(t, lost, levelAt(t), sp);
    EXPECT_GT(c.thrust_N, v.mass_kg * 9.81 + 0.5) << name;
    lost.T_W_B = SE3(Quat::Identity(), Vec3(-100, 40, 1.5));
    lost.v_W_m_s.z() = -0.3;
    t += fc.positionPeriodNs();
    c = fc.update(t, lost, levelAt(t), sp);
    EXPECT_GT(c.thrust_N, v.mass_kg * 9.81 + 0.5) << name;
    // A non-finite lost estimate changes nothing.
    lost.T_W_B = SE3(Quat::Identity(), Vec3(0, 0, std::nan("")));
    const double held = c.thrust_N;
    t += fc.positionPeriodNs();
    c = fc.update(t, lost, levelAt(t), sp);
    EXPECT_NEAR(c.thrust_N, held, 1e-9) << name;
  }
}

TEST(FlightController, UpsideDownOrAt90DegPitchDoesNotThrow) {
  const VehicleParams v = xFlyer();
  FlightController fc(shipped("pd"), v);
  PositionSetpoint sp;
  sp.p_W_m = Vec3(0, 0, 1.5);
  AttitudeState a = levelAt(0);
  a.q_W_B = Quat(rotationFromRollPitchYaw(0.0, M_PI / 2, 0.0));
  a.omega_B_rad_s = Vec3(0.1, 0.2, 0.3);
  const FlightCommand c = fc.update(0, estimateAt(0, sp.p_W_m), a, sp);
  for (double w : c.rotor_speed_rad_s) {
    EXPECT_TRUE(std::isfinite(w));
    EXPECT_GE(w, v.min_rotor_speed_rad_s - 1e-9);
    EXPECT_LE(w, v.max_rotor_speed_rad_s + 1e-9);
  }
}

TEST(FlightController, PositionErrorIsTakenInTheHeadingFrame) {
  const VehicleParams v = xFlyer();
  FlightController fc(shipped("pd"), v);
  PositionSetpoint sp;
  sp.p_W_m = Vec3(0, 0, 1.5);
  sp.yaw_rad = M_PI / 2;
  // Heading +y_W (x_B = y_W). The vehicle is 0.5 m along +y_W, i.e. 0.5 m ahead of the
  // setpoint in its own frame: it must pitch back (negative pitch), not roll.
  const FlightCommand c =
      fc.update(0, estimateAt(0, Vec3(0, 0.5, 1.5), M_PI / 2), levelAt(0, M_PI / 2), sp);
  EXPECT_LT(c.rpy_ref_rad.y(), -0.01);
  EXPECT_NEAR(c.rpy_ref_rad.x(), 0.0, 1e-9);
  EXPECT_LT(c.torque_cmd_B_N_m.y(), 0.0);
  EXPECT_NEAR(c.torque_cmd_B_N_m.x(), 0.0, 1e-9);
}

TEST(FlightController, TiltCompensatedThrustAndYawCorrection) {
  const VehicleParams v = xFlyer();
  FlightController fc(shipped("nested_saturation"), v);
  PositionSetpoint sp;
  sp.p_W_m = Vec3(0, 0, 1.5);
  AttitudeState a = levelAt(0, 0.2);  // 0.2 rad left of the wanted heading
  a.q_W_B = Quat(rotationFromRollPitchYaw(0.1, 0.0, 0.2));
  const FlightCommand c = fc.update(0, estimateAt(0, sp.p_W_m, 0.2), a, sp);
  EXPECT_NEAR(c.thrust_cmd_N * std::cos(0.1), v.mass_kg * 9.81, 1e-9);  // (6.11)
  EXPECT_LT(c.euler_acc_cmd_rad_s2.z(), 0.0);                           // (6.12)
  EXPECT_NEAR(c.euler_acc_cmd_rad_s2.z(), -16.0 * 0.2, 1e-9);
}
