// The motors and ESCs of §4.6 (sim/quadrotor.hpp) against closed forms, and the two shipped
// scenarios motor_mismatch (open-loop ESCs) and motor_mismatch_esc (the §4.6 loop) flown in the
// Bullet world with truth feedback.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "quadvio/control/flight_controller.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/sim/scenario.hpp"
#include "quadvio/sim/simulator.hpp"
#include "test_util.hpp"
#include "truth_estimate.hpp"

using namespace quadvio;
using namespace quadvio::sim;

namespace {

const std::string kConfig = std::string(QUADVIO_SOURCE_DIR) + "/config";
constexpr double kDeg = M_PI / 180.0;

VehicleParams vehicle(const std::string& name = "x_flyer") {
  return loadVehicleParams(kConfig + "/vehicles/" + name + ".yaml");
}

/// Runs the motors for `t_s` at 1 kHz with the commands held.
void run(const VehicleParams& p, const RotorSpeeds& cmd, double t_s, MotorStates* m) {
  const int n = static_cast<int>(std::lround(t_s * 1000.0));
  for (int k = 0; k < n; ++k) stepMotors(p, cmd, 1e-3, m);
}

RotorSpeeds all(double w) {
  return {w, w, w, w};
}

}  // namespace

TEST(Motors, ShippedVehicleHoversWithinTheDriveLimits) {
  const VehicleParams p = vehicle();
  const double w = p.hoverRotorSpeed();
  const MotorStates m = motorsAtSpeeds(p, all(w));
  // Hover current and voltage as the vehicle file's comment says; the motor's own lag matches
  // the time constant the controllers are designed for.
  EXPECT_NEAR(m[0].current_A, p.torque_coeff * w * w / p.motor.torque_constant_N_m_A, 1e-12);
  EXPECT_NEAR(m[0].current_A, 5.07, 0.01);
  EXPECT_NEAR(p.nominalMotorVoltage(w), 4.55, 0.01);
  EXPECT_NEAR(p.openLoopTimeConstant(w), p.motor_time_constant_s, 0.002);
  EXPECT_NEAR(m[0].shaft_torque_N_m, p.torque_coeff * w * w, 1e-12);
}

TEST(Motors, OpenLoopSteadySpeedIsTheAnalyticRoot) {
  // Open-loop ESC, constant voltage: the speed settles where k_t (V - k_e w) / R = k_m w^2.
  for (const char* name : {"x_flyer", "x_flyer_mismatch"}) {
    VehicleParams p = vehicle(name);
    p.esc.speed_equalisation = false;
    MotorStates m = motorsAtSpeeds(p, all(200.0));
    const double cmd = 420.0;
    run(p, all(cmd), 1.0, &m);  // 33 open-loop time constants
    for (size_t i = 0; i < 4; ++i) {
      const MotorConstants c = motorConstants(p, i);
      const double V = openLoopVoltage(p, i, cmd);
      const double w = steadySpeedAtVoltage(c, V);
      EXPECT_NEAR(c.drag_coeff_N_m_s2 * c.resistance_ohm * w * w +
                      c.torque_constant_N_m_A * c.torque_constant_N_m_A * w -
                      c.torque_constant_N_m_A * V,
                  0.0, 1e-12);
      EXPECT_NEAR(m[i].speed_rad_s, w, 1e-6 * w) << name << " motor " << i;
      EXPECT_NEAR(m[i].current_A, c.drag_coeff_N_m_s2 * w * w / c.torque_constant_N_m_A, 1e-6);
      EXPECT_NEAR(m[i].shaft_torque_N_m, c.drag_coeff_N_m_s2 * w * w, 1e-8);
      // The nominal motor reaches the command: the open-loop ESC is calibrated on it.
      if (std::string(name) == "x_flyer") {
        EXPECT_NEAR(m[i].speed_rad_s, cmd, 1e-6 * cmd);
      }
    }
  }
}

TEST(Motors, OpenLoopSpeedStepHasTheSmallSignalTimeConstant) {
  // A small step around hover under a constant voltage: first order with
  // tau = J_r / (k_t k_e / R + 2 k_m w) (the electrical lag L/R = 0.4 ms adds a little delay).
  VehicleParams p = vehicle();
  p.esc.speed_equalisation = false;
  const double w0 = p.hoverRotorSpeed(), w1 = w0 + 2.0;
  MotorStates m = motorsAtSpeeds(p, all(w0));
  const double tau = p.openLoopTimeConstant(0.5 * (w0 + w1));
  const int n = static_cast<int>(std::lround(tau * 1000.0));
  run(p, all(w1), n * 1e-3, &m);
  const double expected = w1 - (w1 - w0) * std::exp(-n * 1e-3 / tau);
  std::printf(
      "[ figures  ] open-loop step: tau %.2f ms, after %d ms %.4f rad/s (first order %.4f)\n",
      tau * 1e3, n, m[0].speed_rad_s, expected);
  EXPECT_NEAR(m[0].speed_rad_s, expected, 0.02 * (w1 - w0));
}

TEST(Motors, CurrentLoopStepIsFirstOrderWithTheDesignBandwidth) {
  // Rotor held (inertia 1e30: a locked-rotor test at hover speed), nominal motor. With
  // k_i / k_p = R / L the PI cancels the winding's pole: i(t) = i0 + di (1 - exp(-k_p t / L)).
  VehicleParams p = vehicle();
  const double bw_rad_s = 2.0 * M_PI * 300.0;
  p.esc.current_kp_V_A = p.motor.inductance_H * bw_rad_s;
  p.esc.current_ki_V_A_s = p.motor.resistance_ohm * bw_rad_s;
  MotorConstants c = motorConstants(p, 0);
  c.rotor_inertia_kg_m2 = 1e30;
  const double w = p.hoverRotorSpeed();
  MotorState s = motorsAtSpeeds(p, all(w))[0];
  const double i0 = s.current_A, di = 5.0;
  const double h = 1.0 / p.esc.loop_rate_hz;
  double max_err = 0.0;
  for (int k = 1; k <= 100; ++k) {  // 5 ms = 9.4 time constants
    const double V = escCurrentLoop(p, c, i0 + di, h, &s);
    integrateMotor(c, V, h, &s);
    const double expected = i0 + di * (1.0 - std::exp(-bw_rad_s * k * h));
    max_err = std::max(max_err, std::abs(s.current_A - expected));
  }
  std::printf("[ figures  ] current loop step %.1f A: max deviation from first order %.4f A\n", di,
              max_err);
  // The ESC holds its voltage for a period (zero-order hold, h = 50 us): a delay of about h / 2
  // against the 0.53 ms time constant, i.e. at most ~ (h / 2) / tau e^-1 = 1.7 % of the step.
  EXPECT_LT(max_err, 0.02 * di);
  EXPECT_NEAR(s.current_A, i0 + di, 1e-3 * di);
  // The shipped gains (rounded) give the same response within 1 % of the step at 1 and 5 tau.
  VehicleParams q = vehicle();
  MotorState r = motorsAtSpeeds(q, all(w))[0];
  const double tau_i = q.motor.inductance_H / q.esc.current_kp_V_A;
  const int n_tau = static_cast<int>(std::lround(tau_i / h));
  for (int k = 1; k <= 5 * n_tau; ++k) {
    integrateMotor(c, escCurrentLoop(q, c, i0 + di, h, &r), h, &r);
    if (k == n_tau) {
      EXPECT_NEAR(r.current_A - i0, di * (1.0 - std::exp(-1.0)), 0.03 * di);
    }
  }
  EXPECT_NEAR(r.current_A - i0, di * (1.0 - std::exp(-5.0)), 0.01 * di);
}

TEST(Motors, MismatchSpreadsTheSpeedsWithTheLoopOffAndNotWithItOn) {
  VehicleParams p = vehicle("x_flyer_mismatch");
  const double cmd = p.hoverRotorSpeed();
  for (const bool loop : {false, true}) {
    p.esc.speed_equalisation = loop;
    MotorStates m = motorsAtSpeeds(p, all(cmd));
    run(p, all(cmd), 1.0, &m);
    const RotorSpeeds w = speedsOf(m);
    const auto [lo, hi] = std::minmax_element(w.begin(), w.end());
    std::printf(
        "[ figures  ] mismatch, loop %s, command %.2f rad/s: speeds %.3f %.3f %.3f %.3f "
        "(spread %.3f rad/s, %.2f %%)\n",
        loop ? "on " : "off", cmd, w[0], w[1], w[2], w[3], *hi - *lo, 100.0 * (*hi - *lo) / cmd);
    if (!loop) {
      // Each motor at its own analytic speed, several rad/s apart.
      for (size_t i = 0; i < 4; ++i) {
        const double expected =
            steadySpeedAtVoltage(motorConstants(p, i), openLoopVoltage(p, i, cmd));
        EXPECT_NEAR(w[i], expected, 1e-6 * cmd);
      }
      EXPECT_GT(*hi - *lo, 0.01 * cmd);
    } else {
      // The integrators remove the mismatch: within 0.01 rad/s (2.6e-5 relative; a thrust
      // error of 5e-5, i.e. a torque of 3e-5 N m, 1e-3 deg of PD attitude offset). What is left
      // after 1 s is the tail of error poles at 79 rad/s: e^-79, nothing.
      for (size_t i = 0; i < 4; ++i) EXPECT_NEAR(w[i], cmd, 0.01) << "motor " << i;
      EXPECT_NEAR(m[0].shaft_torque_N_m, p.torque_coeff * cmd * cmd, 1e-6);
    }
  }
}

TEST(Motors, SpeedLoopFollowsItsFirstOrderReferenceModel) {
  // Loop on: w(t) = w1 - (w1 - w0) exp(-t / motor_time_constant_s), mismatch or not; the speed
  // command is clamped to the rotor's range.
  for (const char* name : {"x_flyer", "x_flyer_mismatch_esc"}) {
    const VehicleParams p = vehicle(name);
    const double w0 = 300.0, w1 = 450.0, tau = p.motor_time_constant_s;
    MotorStates m = motorsAtSpeeds(p, all(w0));
    double max_err = 0.0;
    for (int k = 1; k <= 150; ++k) {
      stepMotors(p, all(w1), 1e-3, &m);
      const double expected = w1 - (w1 - w0) * std::exp(-k * 1e-3 / tau);
      for (const MotorState& s : m) max_err = std::max(max_err, std::abs(s.speed_rad_s - expected));
    }
    std::printf(
        "[ figures  ] %s, speed step %.0f -> %.0f rad/s: max deviation from the "
        "reference model %.3f rad/s\n",
        name, w0, w1, max_err);
    // The current loop lags the torque by tau_i = L / k_p = 0.53 ms, so the speed trails the
    // model by at most (w1 - w0) tau_i / tau = 2.65 rad/s, 1.8 % of the step (the speed PI takes
    // some of it back).
    EXPECT_LT(max_err, 0.018 * (w1 - w0));
    run(p, all(5000.0), 0.5, &m);
    for (const MotorState& s : m) EXPECT_NEAR(s.speed_rad_s, p.max_rotor_speed_rad_s, 1e-3);
    EXPECT_LE(std::abs(m[0].current_ref_A), p.esc.max_current_A);
  }
}

TEST(Motors, BodyFeelsTheShaftTorqueAndTheRotorsGyroscopicTorque) {
  const VehicleParams p = vehicle();
  const double w = p.hoverRotorSpeed();
  MotorStates m = motorsAtSpeeds(p, all(w));
  // In equilibrium the wrench is the mixer's steady-state allocation.
  const BodyWrench steady = rotorWrench(p, speedsOf(m), Vec3::Zero(), Vec3::Zero());
  const BodyWrench full = rotorWrench(p, m, Vec3::Zero(), Vec3::Zero());
  EXPECT_NEAR((full.torque_B_Nm - steady.torque_B_Nm).norm(), 0.0, 1e-12);
  EXPECT_NEAR(full.thrust_N, steady.thrust_N, 1e-12);
  // Speeding up the counter-clockwise rotors (0, 2): while they accelerate, the stators push
  // the body clockwise by more than the drag torque (-z), J_r dw/dt on top of k_m w^2.
  RotorSpeeds cmd = all(w);
  cmd[0] = cmd[2] = w + 50.0;
  stepMotors(p, cmd, 1e-3, &m);
  const BodyWrench accel = rotorWrench(p, m, Vec3::Zero(), Vec3::Zero());
  const BodyWrench quasi = rotorWrench(p, speedsOf(m), Vec3::Zero(), Vec3::Zero());
  EXPECT_LT(accel.torque_B_Nm.z(), quasi.torque_B_Nm.z() - 1e-3);
  // Gyroscopic: net spin momentum h = J_r (w0 - w1 + w2 - w3) z_B; rolling at p about x_B gives
  // -omega x h = -p x_B x h z_B = +p h y_B.
  const double h = p.motor.rotor_inertia_kg_m2 *
                   (m[0].speed_rad_s - m[1].speed_rad_s + m[2].speed_rad_s - m[3].speed_rad_s);
  VehicleParams no_drag = p;
  no_drag.angular_drag_N_m_s.setZero();
  const BodyWrench g = rotorWrench(no_drag, m, Vec3::Zero(), Vec3(0.5, 0, 0));
  const BodyWrench g0 = rotorWrench(no_drag, m, Vec3::Zero(), Vec3::Zero());
  EXPECT_NEAR(g.torque_B_Nm.y() - g0.torque_B_Nm.y(), 0.5 * h, 1e-12);
  EXPECT_GT(h, 0.0);
}

TEST(MotorMismatch, VehiclesDifferFromTheShippedOneOnlyInTheMotors) {
  const VehicleParams base = vehicle();
  for (const char* name : {"x_flyer_mismatch", "x_flyer_mismatch_esc"}) {
    VehicleParams v = vehicle(name);
    EXPECT_NE(v.motor.torque_constant_mismatch_pct, base.motor.torque_constant_mismatch_pct);
    EXPECT_NE(v.esc.voltage_gain_mismatch_pct, base.esc.voltage_gain_mismatch_pct);
    EXPECT_EQ(v.esc.speed_equalisation, std::string(name) == "x_flyer_mismatch_esc");
    v.motor.torque_constant_mismatch_pct = base.motor.torque_constant_mismatch_pct;
    v.esc.voltage_gain_mismatch_pct = base.esc.voltage_gain_mismatch_pct;
    v.esc.speed_equalisation = base.esc.speed_equalisation;
    // Every remaining field, byte for byte.
    const auto same = [](const auto& a, const auto& b) { return a == b; };
    EXPECT_TRUE(same(v.mass_kg, base.mass_kg) && same(v.inertia_kg_m2, base.inertia_kg_m2) &&
                same(v.arm_length_m, base.arm_length_m) &&
                same(v.thrust_coeff, base.thrust_coeff) &&
                same(v.torque_coeff, base.torque_coeff) &&
                same(v.motor_time_constant_s, base.motor_time_constant_s) &&
                same(v.min_rotor_speed_rad_s, base.min_rotor_speed_rad_s) &&
                same(v.max_rotor_speed_rad_s, base.max_rotor_speed_rad_s) &&
                same(v.linear_drag_N_s_m, base.linear_drag_N_s_m) &&
                same(v.angular_drag_N_m_s, base.angular_drag_N_m_s) &&
                same(v.collision_half_extents_m, base.collision_half_extents_m) &&
                same(v.battery_sag_per_min, base.battery_sag_per_min))
        << name;
    const MotorParams &a = v.motor, &b = base.motor;
    EXPECT_TRUE(a.resistance_ohm == b.resistance_ohm && a.inductance_H == b.inductance_H &&
                a.torque_constant_N_m_A == b.torque_constant_N_m_A &&
                a.rotor_inertia_kg_m2 == b.rotor_inertia_kg_m2)
        << name;
    const EscParams &e = v.esc, &f = base.esc;
    EXPECT_TRUE(e.bus_voltage_V == f.bus_voltage_V && e.loop_rate_hz == f.loop_rate_hz &&
                e.current_kp_V_A == f.current_kp_V_A && e.current_ki_V_A_s == f.current_ki_V_A_s &&
                e.speed_kp_A_s_rad == f.speed_kp_A_s_rad && e.speed_ki_A_rad == f.speed_ki_A_rad &&
                e.max_current_A == f.max_current_A)
        << name;
  }
  // And the two scenarios differ only in the vehicle file.
  const Scenario off = loadScenario(kConfig + "/scenarios/motor_mismatch.yaml");
  const Scenario on = loadScenario(kConfig + "/scenarios/motor_mismatch_esc.yaml");
  EXPECT_FALSE(off.vehicle.esc.speed_equalisation);
  EXPECT_TRUE(on.vehicle.esc.speed_equalisation);
  EXPECT_EQ(off.duration_s, on.duration_s);
  EXPECT_EQ(off.seed, on.seed);
  EXPECT_EQ(off.sensors_file, on.sensors_file);
  EXPECT_EQ(off.initial_p_W_m, on.initial_p_W_m);
  ASSERT_EQ(off.setpoints.size(), on.setpoints.size());
  EXPECT_EQ(off.setpoints[0].p_W_m, on.setpoints[0].p_W_m);
  EXPECT_EQ(off.turbulence_force_std_N, on.turbulence_force_std_N);
  EXPECT_TRUE(off.wind.empty() && on.wind.empty());
}

namespace {

struct AttitudeTrace {
  std::vector<double> t_s;
  std::vector<Vec3> rpy_err_rad;  ///< true roll, pitch, yaw minus the controller's reference
  std::vector<Vec3> p_W_m;
  std::vector<Vec3> v_W_m_s;
  bool crashed = false;
};

/// Flies a scenario with truth feedback and `controller` (every attitude-loop call recorded).
/// `ideal_attitude`: the attitude sensor without noise and bias, so that what is left is the
/// motors' doing. `attitude_only`: the position and altitude loops never latch an estimate (they
/// hold zero error), so only attitude and yaw are controlled, as in the book's chapter-4
/// attitude experiments; the flight then starts in hover at the set-point.
AttitudeTrace fly(const Scenario& sc, const std::string& controller, bool ideal_attitude,
                  bool attitude_only, double duration_s) {
  SimulatorConfig c = sc.simulatorConfig(sc.seed);
  if (ideal_attitude) {
    c.sensors.attitude.angle_noise_rad = c.sensors.attitude.angle_bias_rad = 0.0;
    c.sensors.attitude.rate_noise_rad_s = 0.0;
  }
  if (attitude_only) {
    c.initial_T_W_B = SE3(Quat::Identity(), sc.setpoints[0].p_W_m);
    c.initial_rotor_speeds = hoverRotorSpeeds(c.vehicle);
  }
  Simulator sim(c);
  control::FlightController ctl(
      control::loadFlightControllerConfig(kConfig + "/controllers/" + controller + ".yaml"),
      c.vehicle);
  struct Sink : SensorSink {
    control::AttitudeState att;
    bool have = false;
    void onAttitude(const AttitudeSample& s) override {
      att = {s.t_ns, s.q_W_B, s.omega_B_rad_s};
      have = true;
    }
  } sink;
  AttitudeTrace tr;
  RotorSpeeds cmd = sim.rotorSpeeds();
  while (sim.now() < fromSeconds(duration_s)) {
    if (sink.have) {
      const StateEstimate e = test::truthEstimate(
          sim.truth(), sim.now(),
          attitude_only ? StateEstimate::Status::kLost : StateEstimate::Status::kTracking);
      const ScenarioSetpoint& sp = sc.setpointAt(toSeconds(sim.now()));
      const control::FlightCommand u =
          ctl.update(sim.now(), e, sink.att, control::PositionSetpoint{sp.p_W_m, sp.yaw_rad});
      cmd = u.rotor_speed_rad_s;
      if (u.attitude_updated) {
        const Vec3 rpy = rollPitchYawFromRotation(sim.truth().T_W_B.rotationMatrix());
        Vec3 err = rpy - u.rpy_ref_rad;
        err.z() = std::remainder(err.z(), 2.0 * M_PI);
        tr.t_s.push_back(toSeconds(sim.now()));
        tr.rpy_err_rad.push_back(err);
        tr.p_W_m.push_back(sim.truth().T_W_B.translation());
        tr.v_W_m_s.push_back(sim.truth().v_W_m_s);
      }
    }
    sim.step(cmd, &sink);
  }
  tr.crashed = sim.crashed();
  return tr;
}

struct Window {
  Vec3 mean_err_deg = Vec3::Zero();
  Vec3 max_abs_err_deg = Vec3::Zero();
  Vec3 err_rate_deg_s = Vec3::Zero();  ///< least-squares slope of the error
  Vec3 p_start_m = Vec3::Zero(), p_end_m = Vec3::Zero();
  double duration_s = 0.0;
  /// Mean horizontal speed over the window, from its end points.
  double horizontalSpeed() const { return (p_end_m - p_start_m).head<2>().norm() / duration_s; }
};

Window window(const AttitudeTrace& tr, double t0, double t1) {
  Window w;
  int n = 0;
  double st = 0, stt = 0, first = -1, last = 0;
  Vec3 se = Vec3::Zero(), ste = Vec3::Zero();
  for (size_t k = 0; k < tr.t_s.size(); ++k) {
    if (tr.t_s[k] < t0 || tr.t_s[k] > t1) continue;
    const Vec3 e = tr.rpy_err_rad[k] / kDeg;
    w.max_abs_err_deg = w.max_abs_err_deg.cwiseMax(e.cwiseAbs());
    if (first < 0) {
      first = tr.t_s[k];
      w.p_start_m = tr.p_W_m[k];
    }
    last = tr.t_s[k];
    w.p_end_m = tr.p_W_m[k];
    se += e;
    ste += tr.t_s[k] * e;
    st += tr.t_s[k];
    stt += tr.t_s[k] * tr.t_s[k];
    ++n;
  }
  w.mean_err_deg = se / n;
  w.err_rate_deg_s = (ste - st * se / n) / (stt - st * st / n);
  w.duration_s = last - first;
  return w;
}

double maxTilt(const Vec3& deg) {
  return std::max(std::abs(deg.x()), std::abs(deg.y()));
}

}  // namespace

TEST(MotorMismatch, WithoutTheEscLoopTheAttitudeSettlesOffItsReference) {
  // What the physics gives: the mismatch is a constant torque on the airframe. The attitude
  // laws have no integral action, so the attitude settles at a constant offset from the
  // reference, where the law cancels that torque (the angle error does not grow). What the
  // vehicle then does depends on the position law: the PD hovers a few cm off its set-point
  // (the reference tilts against the torque); the nested saturation, whose position term is
  // saturated by the needed correction, drifts away at a constant speed; with attitude control
  // alone (the book's chapter-4 experiments) the tilted thrust pushes the UAV away.
  const Scenario off = loadScenario(kConfig + "/scenarios/motor_mismatch.yaml");
  const Scenario on = loadScenario(kConfig + "/scenarios/motor_mismatch_esc.yaml");
  // The torque the mismatch puts on the airframe at the hover command (open-loop speeds).
  const VehicleParams& v = off.vehicle;
  MotorStates m = motorsAtSpeeds(v, all(v.hoverRotorSpeed()));
  run(v, all(v.hoverRotorSpeed()), 1.0, &m);
  const Vec3 tau = rotorWrench(v, m, Vec3::Zero(), Vec3::Zero()).torque_B_Nm;
  std::printf("[ figures  ] motor_mismatch: torque at the hover command %.5f %.5f %.5f N m\n",
              tau.x(), tau.y(), tau.z());
  const double t0 = 10.0, t1 = off.duration_s;
  for (const char* law : {"nested_saturation", "pd"}) {
    const AttitudeTrace a = fly(off, law, true, false, off.duration_s);
    const AttitudeTrace b = fly(on, law, true, false, on.duration_s);
    ASSERT_FALSE(a.crashed || b.crashed) << law;
    const Window wa = window(a, t0, t1), wb = window(b, t0, t1);
    std::printf(
        "[ figures  ] %s, %.0f-%.0f s, attitude minus reference (roll, pitch, yaw): off %.3f "
        "%.3f %.3f deg (slope %.4f %.4f %.4f deg/s), hover point moves %.3f m/s, at %.3f %.3f "
        "m at %.0f s; on %.5f %.5f %.5f deg, %.5f m/s, at %.4f %.4f m\n",
        law, t0, t1, wa.mean_err_deg.x(), wa.mean_err_deg.y(), wa.mean_err_deg.z(),
        wa.err_rate_deg_s.x(), wa.err_rate_deg_s.y(), wa.err_rate_deg_s.z(), wa.horizontalSpeed(),
        wa.p_end_m.x(), wa.p_end_m.y(), t1, wb.mean_err_deg.x(), wb.mean_err_deg.y(),
        wb.mean_err_deg.z(), wb.horizontalSpeed(), wb.p_end_m.x(), wb.p_end_m.y());
    // Off: a steady offset, larger than the 0.5 deg the ESC loop is held to; not a growing angle.
    EXPECT_GT(maxTilt(wa.mean_err_deg), 0.5) << law;
    EXPECT_LT(wa.err_rate_deg_s.cwiseAbs().maxCoeff(), 0.01) << law;
    // On: the mismatch is gone (ideal attitude sensor: nothing else tilts the vehicle).
    EXPECT_LT(wb.max_abs_err_deg.maxCoeff(), 0.01) << law;
    EXPECT_LT((wb.p_end_m - on.setpoints[0].p_W_m).norm(), 0.001) << law;
    if (std::string(law) == "pd") {
      // The book's PD attitude loop (6.35), (6.48), (6.12): phi'' = -k_p (phi - phi_ref) -
      // k_v phi' + tau_x / J_x settles at phi - phi_ref = tau_x / (J_x k_p), and so per axis.
      const ConfigNode cfg = ConfigNode::loadFile(kConfig + "/controllers/pd.yaml");
      const Vec3 kp(cfg.child("pd").child("roll").getDouble("kp_1_s2"),
                    cfg.child("pd").child("pitch").getDouble("kp_1_s2"),
                    cfg.child("yaw").getDouble("kp_1_s2"));
      const Vec3 predicted_deg = tau.cwiseQuotient(v.inertia_kg_m2.cwiseProduct(kp)) / kDeg;
      std::printf("[ figures  ] pd: predicted offset tau / (J k_p) %.3f %.3f %.3f deg\n",
                  predicted_deg.x(), predicted_deg.y(), predicted_deg.z());
      // 10 %: the closed loop's commands differ by a few rad/s per motor from the equal hover
      // command the torque was computed at, and the open-loop gain differs per motor.
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(wa.mean_err_deg[k], predicted_deg[k], 0.1 * std::abs(predicted_deg[k]))
            << "axis " << k;
      }
      EXPECT_LT(wa.horizontalSpeed(), 0.001);  // the PD holds its (displaced) hover point
    } else {
      EXPECT_GT(wa.horizontalSpeed(), 0.05);  // the nested saturation cannot: it drifts away
    }
  }
  // Attitude control alone, from hover: the same steady offset, and the tilted thrust makes the
  // vehicle drift away (the book's "drift of the UAV from its desired angular position").
  const AttitudeTrace a = fly(off, "pd", true, true, 6.0);
  const AttitudeTrace b = fly(on, "pd", true, true, 6.0);
  const Window wa = window(a, 3.0, 6.0), wb = window(b, 3.0, 6.0);
  const double drift_a = (a.p_W_m.back() - a.p_W_m.front()).head<2>().norm();
  const double drift_b = (b.p_W_m.back() - b.p_W_m.front()).head<2>().norm();
  std::printf(
      "[ figures  ] attitude-only pd, 3-6 s: off %.3f %.3f %.3f deg, horizontal drift %.3f m in "
      "6 s (speed %.3f m/s at 6 s); on %.5f %.5f %.5f deg, drift %.5f m\n",
      wa.mean_err_deg.x(), wa.mean_err_deg.y(), wa.mean_err_deg.z(), drift_a,
      a.v_W_m_s.back().head<2>().norm(), wb.mean_err_deg.x(), wb.mean_err_deg.y(),
      wb.mean_err_deg.z(), drift_b);
  EXPECT_GT(maxTilt(wa.mean_err_deg), 0.5);
  EXPECT_GT(drift_a, 0.5);
  EXPECT_LT(drift_b, 0.001);
}

TEST(MotorMismatch, WithTheEscLoopRollAndPitchStayWithinHalfADegreeOfTheReference) {
  // The shipped scenario as it is: the book's attitude sensor with its noise and its per-seed
  // bias (up to 0.3 deg per axis), which the attitude loop regulates away from the truth.
  const Scenario on = loadScenario(kConfig + "/scenarios/motor_mismatch_esc.yaml");
  const Scenario off = loadScenario(kConfig + "/scenarios/motor_mismatch.yaml");
  for (const char* law : {"nested_saturation", "pd"}) {
    const AttitudeTrace b = fly(on, law, false, false, on.duration_s);
    const AttitudeTrace a = fly(off, law, false, false, off.duration_s);
    ASSERT_FALSE(b.crashed);
    const Window w = window(b, 0.0, on.duration_s), wa = window(a, 0.0, off.duration_s);
    const Window steady = window(b, 10.0, on.duration_s);
    std::printf(
        "[ figures  ] %s, 0-%.0f s, max |attitude - reference| (roll, pitch, yaw): "
        "motor_mismatch_esc %.3f %.3f %.3f deg (mean over 10-20 s %.3f %.3f %.3f: the attitude "
        "sensor's bias); motor_mismatch %.3f %.3f %.3f deg\n",
        law, on.duration_s, w.max_abs_err_deg.x(), w.max_abs_err_deg.y(), w.max_abs_err_deg.z(),
        steady.mean_err_deg.x(), steady.mean_err_deg.y(), steady.mean_err_deg.z(),
        wa.max_abs_err_deg.x(), wa.max_abs_err_deg.y(), wa.max_abs_err_deg.z());
    EXPECT_LT(w.max_abs_err_deg.x(), 0.5) << law;
    EXPECT_LT(w.max_abs_err_deg.y(), 0.5) << law;
    EXPECT_GT(maxTilt(wa.max_abs_err_deg), 0.5) << law;  // the same bound fails without the loop
  }
}
