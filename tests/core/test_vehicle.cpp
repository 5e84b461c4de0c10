#include <gtest/gtest.h>

#include <cmath>

#include "quadvio/core/error.hpp"
#include "quadvio/core/vehicle.hpp"
#include "test_util.hpp"

using namespace quadvio;

TEST(Vehicle, ShippedXFlyerLoadsAndCanHover) {
  const VehicleParams p =
      loadVehicleParams(std::string(QUADVIO_SOURCE_DIR) + "/config/vehicles/x_flyer.yaml");
  EXPECT_NEAR(p.mass_kg, 1.35, 1e-12);
  const double w = p.hoverRotorSpeed();
  EXPECT_NEAR(4 * p.thrust_coeff * w * w, p.mass_kg * 9.81, 1e-9);
  EXPECT_GT(w, p.min_rotor_speed_rad_s);
  EXPECT_LT(w, p.max_rotor_speed_rad_s);
  // X configuration: rotors at 45 deg, arm length from the centre.
  for (const Vec3& r : p.rotorPositions()) {
    EXPECT_NEAR(r.norm(), p.arm_length_m, 1e-12);
    EXPECT_NEAR(std::abs(r.x()), std::abs(r.y()), 1e-12);
  }
}

TEST(Vehicle, BadFilesNameTheKey) {
  const auto dir = quadvio::test::scratchDir("vehicle");
  std::string text =
      quadvio::test::readFile(std::string(QUADVIO_SOURCE_DIR) + "/config/vehicles/x_flyer.yaml");
  const auto expectError = [&](const std::string& from, const std::string& to,
                               const std::string& needle) {
    std::string t = text;
    t.replace(t.find(from), from.size(), to);
    quadvio::test::writeFile(dir / "v.yaml", t);
    const std::string msg =
        quadvio::test::errorOf<ConfigError>([&] { loadVehicleParams((dir / "v.yaml").string()); });
    EXPECT_NE(msg.find(needle), std::string::npos) << "for " << to << ": " << msg;
  };
  expectError("mass_kg: 1.35", "mass_kg: -1", "'mass_kg'");
  expectError("mass_kg: 1.35", "mas_kg: 1.35", "'mas_kg': unknown key");
  expectError("arm_length_m: 0.25", "", "'arm_length_m': missing");
  expectError("inertia_kg_m2: [0.0150, 0.0150, 0.0270]", "inertia_kg_m2: [0.015, 0.015]",
              "expected 3 numbers");
  expectError("max_rotor_speed_rad_s: 700.0", "max_rotor_speed_rad_s: 300.0", "cannot lift");
  // The motor and ESC sections (strict keys, ranges, and what the drive must be able to do).
  expectError("  inductance_H: 4.0e-5", "  inductance_mH: 0.04",
              "'motor.inductance_mH': unknown key");
  expectError("  max_current_A: 30.0", "  max_current_A: 30.0\n  deadband: 1", "'esc.deadband'");
  expectError("  bus_voltage_V: 11.1", "", "'esc.bus_voltage_V': missing");
  expectError("voltage_gain_mismatch_pct: [0.0, 0.0, 0.0, 0.0]",
              "voltage_gain_mismatch_pct: [0.0, 40.0, 0.0, 0.0]", "[-30, 30]");
  expectError("torque_constant_mismatch_pct: [0.0, 0.0, 0.0, 0.0]",
              "torque_constant_mismatch_pct: [0.0, 0.0, 0.0]", "expected 4 numbers");
  expectError("  bus_voltage_V: 11.1", "  bus_voltage_V: 7.4", "needs");  // 2S: 8.9 V at w_max
  expectError("  max_current_A: 30.0", "  max_current_A: 10.0", "max_rotor_speed_rad_s");
  expectError("  loop_rate_hz: 20000", "  loop_rate_hz: 4000", "L/R");
  expectError("  speed_equalisation: true", "  speed_equalisation: yes please",
              "speed_equalisation");
}

TEST(Vehicle, MotorSectionsLoadWithTheirUnits) {
  const VehicleParams p =
      loadVehicleParams(std::string(QUADVIO_SOURCE_DIR) + "/config/vehicles/x_flyer.yaml");
  EXPECT_EQ(p.motor.resistance_ohm, 0.10);
  EXPECT_EQ(p.motor.torque_constant_N_m_A, 0.0104);
  EXPECT_EQ(p.esc.loop_rate_hz, 20000.0);
  EXPECT_TRUE(p.esc.speed_equalisation);
  // The nominal motor's steady voltage at w solves the torque balance: k_t i = k_m w^2,
  // V = R i + k_e w.
  const double w = 500.0, i = p.torque_coeff * w * w / p.motor.torque_constant_N_m_A;
  EXPECT_NEAR(p.nominalMotorVoltage(w),
              p.motor.resistance_ohm * i + p.motor.torque_constant_N_m_A * w, 1e-12);
  EXPECT_NEAR(p.openLoopTimeConstant(w),
              p.motor.rotor_inertia_kg_m2 /
                  (std::pow(p.motor.torque_constant_N_m_A, 2) / p.motor.resistance_ohm +
                   2 * p.torque_coeff * w),
              1e-15);
}
