#include "quadvio/core/vehicle.hpp"
#include "quadvio/core/constants.hpp"

#include <cmath>

#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio {

std::array<Vec3, 4> VehicleParams::rotorPositions() const {
  const double a = arm_length_m / std::sqrt(2.0);
  return {Vec3(a, a, 0), Vec3(a, -a, 0), Vec3(-a, -a, 0), Vec3(-a, a, 0)};
}

double VehicleParams::hoverRotorSpeed(double g) const {
  return std::sqrt(mass_kg * g / (4.0 * thrust_coeff));
}

double VehicleParams::nominalMotorVoltage(double w) const {
  const double k = motor.torque_constant_N_m_A;
  return k * w + motor.resistance_ohm * torque_coeff * w * w / k;
}

double VehicleParams::openLoopTimeConstant(double w) const {
  const double k = motor.torque_constant_N_m_A;
  return motor.rotor_inertia_kg_m2 / (k * k / motor.resistance_ohm + 2.0 * torque_coeff * w);
}

namespace {
Vec3 vec3(const ConfigNode& c, const std::string& key, double min, double max) {
  const auto v = c.getDoubleList(key, 3);
  for (double x : v) {
    if (x < min || x > max) {
      throw ConfigError(c.where(key) + ": each value must be in [" + std::to_string(min) + ", " +
                        std::to_string(max) + "]");
    }
  }
  return Vec3(v[0], v[1], v[2]);
}

std::array<double, 4> percentages(const ConfigNode& c, const std::string& key) {
  const auto v = c.getDoubleList(key, 4);
  std::array<double, 4> out{};
  for (size_t i = 0; i < 4; ++i) {
    if (v[i] < -30.0 || v[i] > 30.0) {
      throw ConfigError(c.where(key) + ": each value must be in [-30, 30] %");
    }
    out[i] = v[i];
  }
  return out;
}

MotorParams loadMotor(const ConfigNode& c) {
  c.requireOnlyKeys({"resistance_ohm", "inductance_H", "torque_constant_N_m_A",
                     "rotor_inertia_kg_m2", "torque_constant_mismatch_pct"});
  MotorParams m;
  m.resistance_ohm = c.getDouble("resistance_ohm", 1e-4, 100.0);
  m.inductance_H = c.getDouble("inductance_H", 1e-7, 1.0);
  m.torque_constant_N_m_A = c.getDouble("torque_constant_N_m_A", 1e-5, 10.0);
  m.rotor_inertia_kg_m2 = c.getDouble("rotor_inertia_kg_m2", 1e-9, 1.0);
  m.torque_constant_mismatch_pct = percentages(c, "torque_constant_mismatch_pct");
  return m;
}

EscParams loadEsc(const ConfigNode& c) {
  c.requireOnlyKeys({"bus_voltage_V", "loop_rate_hz", "speed_equalisation", "current_kp_V_A",
                     "current_ki_V_A_s", "speed_kp_A_s_rad", "speed_ki_A_rad", "max_current_A",
                     "voltage_gain_mismatch_pct"});
  EscParams e;
  e.bus_voltage_V = c.getDouble("bus_voltage_V", 1.0, 1000.0);
  e.loop_rate_hz = c.getDouble("loop_rate_hz", 1000.0, 1e6);
  e.speed_equalisation = c.getBool("speed_equalisation");
  e.current_kp_V_A = c.getDouble("current_kp_V_A", 0.0, 1e3);
  e.current_ki_V_A_s = c.getDouble("current_ki_V_A_s", 0.0, 1e7);
  e.speed_kp_A_s_rad = c.getDouble("speed_kp_A_s_rad", 0.0, 1e3);
  e.speed_ki_A_rad = c.getDouble("speed_ki_A_rad", 0.0, 1e6);
  e.max_current_A = c.getDouble("max_current_A", 0.1, 1e4);
  e.voltage_gain_mismatch_pct = percentages(c, "voltage_gain_mismatch_pct");
  return e;
}
}  // namespace

VehicleParams loadVehicleParams(const std::string& path) {
  const ConfigNode c = ConfigNode::loadFile(path);
  c.requireOnlyKeys({"name", "mass_kg", "inertia_kg_m2", "arm_length_m", "thrust_coeff",
                     "torque_coeff", "motor_time_constant_s", "min_rotor_speed_rad_s",
                     "max_rotor_speed_rad_s", "linear_drag_N_s_m", "angular_drag_N_m_s",
                     "collision_half_extents_m", "battery_sag_per_min", "motor", "esc"});
  VehicleParams p;
  p.mass_kg = c.getDouble("mass_kg", 0.01, 100.0);
  p.inertia_kg_m2 = vec3(c, "inertia_kg_m2", 1e-6, 100.0);
  p.arm_length_m = c.getDouble("arm_length_m", 0.01, 5.0);
  p.thrust_coeff = c.getDouble("thrust_coeff", 1e-12, 1.0);
  p.torque_coeff = c.getDouble("torque_coeff", 1e-14, 1.0);
  p.motor_time_constant_s = c.getDouble("motor_time_constant_s", 0.0, 1.0);
  p.min_rotor_speed_rad_s = c.getDouble("min_rotor_speed_rad_s", 0.0, 1e5);
  p.max_rotor_speed_rad_s = c.getDouble("max_rotor_speed_rad_s", 1.0, 1e5);
  if (p.max_rotor_speed_rad_s <= p.min_rotor_speed_rad_s) {
    throw ConfigError(c.where("max_rotor_speed_rad_s") + ": must exceed min_rotor_speed_rad_s");
  }
  p.linear_drag_N_s_m = vec3(c, "linear_drag_N_s_m", 0.0, 100.0);
  p.angular_drag_N_m_s = vec3(c, "angular_drag_N_m_s", 0.0, 100.0);
  p.collision_half_extents_m = vec3(c, "collision_half_extents_m", 1e-3, 10.0);
  p.battery_sag_per_min = c.getDouble("battery_sag_per_min", 0.0, 0.5);
  p.motor = loadMotor(c.child("motor"));
  p.esc = loadEsc(c.child("esc"));
  // The sub-step (one ESC period) must resolve the electrical time constant L/R.
  const double tau_e_s = p.motor.inductance_H / p.motor.resistance_ohm;
  if (tau_e_s * p.esc.loop_rate_hz < 2.0) {
    throw ConfigError(c.child("esc").where("loop_rate_hz") + ": the ESC period must be at most " +
                      "half the motor's L/R (" + std::to_string(tau_e_s) + " s)");
  }
  // Every motor, with its mismatch, must reach the top speed within the bus voltage and the
  // current limit (steady state: k_t,i i = k_m w^2, V = (R i + k_e,i w) / ESC gain).
  const double w_max = p.max_rotor_speed_rad_s;
  for (size_t i = 0; i < 4; ++i) {
    const double k =
        p.motor.torque_constant_N_m_A * (1.0 + p.motor.torque_constant_mismatch_pct[i] / 100.0);
    const double current_A = p.torque_coeff * w_max * w_max / k;
    const double gain = 1.0 + p.esc.voltage_gain_mismatch_pct[i] / 100.0;
    const double volts = (p.motor.resistance_ohm * current_A + k * w_max) / gain;
    if (volts > p.esc.bus_voltage_V) {
      throw ConfigError(c.child("esc").where("bus_voltage_V") + ": motor " + std::to_string(i) +
                        " needs " + std::to_string(volts) + " V at max_rotor_speed_rad_s");
    }
    if (current_A > p.esc.max_current_A) {
      throw ConfigError(c.child("esc").where("max_current_A") + ": motor " + std::to_string(i) +
                        " needs " + std::to_string(current_A) + " A at max_rotor_speed_rad_s");
    }
  }
  const double max_thrust =
      4.0 * p.thrust_coeff * p.max_rotor_speed_rad_s * p.max_rotor_speed_rad_s;
  if (max_thrust < 1.2 * p.mass_kg * kGravity_m_s2) {
    throw ConfigError(path + ": the rotors cannot lift the vehicle (max thrust " +
                      std::to_string(max_thrust) + " N < 1.2 m g)");
  }
  return p;
}

}  // namespace quadvio
