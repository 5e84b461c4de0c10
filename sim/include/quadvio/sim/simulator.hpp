#pragma once
// The simulated vehicle and its sensors on one clock: a 1 kHz Bullet world, the rotor model,
// wind, and the IMU, attitude sensor, ultrasonic altimeter and camera triggers at their rates.
// The caller closes the loop: it passes rotor commands to step() and receives measurements
// through a SensorSink (apps/ composes sim, estimators and controllers; sim knows neither).
#include <memory>
#include <optional>
#include <random>
#include <vector>

#include "quadvio/core/constants.hpp"
#include "quadvio/core/vehicle.hpp"
#include "quadvio/sim/physics_world.hpp"
#include "quadvio/sim/quadrotor.hpp"
#include "quadvio/sim/sensors.hpp"

namespace quadvio::sim {

struct WindGust {
  double start_s = 0.0;
  double duration_s = 0.0;
  Vec3 force_W_N = Vec3::Zero();
};

struct StaticBoxGeometry {
  SE3 T_W_box;
  Vec3 half_extents_m = Vec3::Zero();
};

struct SimulatorConfig {
  VehicleParams vehicle;
  SensorSuiteParams sensors;
  std::uint64_t seed = 1;
  Duration physics_step_ns = fromMicroseconds(1000);
  double gravity_m_s2 = kGravity_m_s2;
  SE3 initial_T_W_B;  ///< resting pose (on the floor: z = collision half height)
  Vec3 initial_v_W_m_s = Vec3::Zero();
  /// Motors start in equilibrium at these speeds (motorsAtSpeeds); default: idle (min speed).
  std::optional<RotorSpeeds> initial_rotor_speeds;
  std::vector<WindGust> wind;
  /// Turbulence: a first-order Gauss-Markov force per axis with this stationary standard
  /// deviation and correlation time (0: none); its own seeded stream.
  Vec3 turbulence_force_std_N = Vec3::Zero();  ///< per axis of W
  double turbulence_time_constant_s = 1.0;
  std::vector<StaticBoxGeometry> scene_boxes;  ///< collision geometry besides the floor z = 0
};

/// Ground truth at one physics tick, for logs (pose, velocity, true biases, rotor state).
struct GroundTruthRecord {
  TrueState state;
  Vec3 bias_gyro_rad_s = Vec3::Zero();
  Vec3 bias_accel_m_s2 = Vec3::Zero();
};

class Simulator {
 public:
  explicit Simulator(const SimulatorConfig& config);
  ~Simulator();

  /// Advances one physics step with the given rotor speed commands (clamped to the vehicle's
  /// range), then emits every measurement due at the new time.
  void step(const RotorSpeeds& command, SensorSink* sink);

  Timestamp now() const { return truth_.t_ns; }
  const TrueState& truth() const { return truth_; }
  GroundTruthRecord groundTruth() const;
  RotorSpeeds rotorSpeeds() const { return speedsOf(motors_); }
  /// Each motor's speed, current, voltage and ESC state (sim/quadrotor.hpp).
  const MotorStates& motors() const { return motors_; }
  const BodyWrench& lastWrench() const { return wrench_; }
  /// True once the vehicle tipped over (|roll| or |pitch| > 80 deg), left the finite world,
  /// or produced a non-finite state; the simulation keeps running but the flight has failed.
  bool crashed() const { return crashed_; }
  const SimulatorConfig& config() const { return config_; }
  /// Distance along `dir_W` from `from_W` to the first static surface, or -1 (ultrasonic rays).
  double rayDistance(const Vec3& from_W, const Vec3& dir_W, double max_m) const;

 private:
  SimulatorConfig config_;
  std::unique_ptr<PhysicsWorld> world_;
  SensorSchedule sensors_;
  TrueState truth_;
  MotorStates motors_{};
  BodyWrench wrench_;
  std::mt19937_64 turbulence_rng_;
  Vec3 turbulence_W_N_ = Vec3::Zero();
  bool crashed_ = false;
};

/// Rotor speeds that hold the vehicle still in hover (no drag, no sag).
RotorSpeeds hoverRotorSpeeds(const VehicleParams& p, double gravity_m_s2 = kGravity_m_s2);

}  // namespace quadvio::sim
