#include "quadvio/sim/simulator.hpp"

#include <cmath>

#include "ground_truth_record.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::sim {

namespace {
TrueState initialState(const SimulatorConfig& c) {
  TrueState s;
  s.T_W_B = c.initial_T_W_B;
  s.v_W_m_s = c.initial_v_W_m_s;
  return s;
}
}  // namespace

RotorSpeeds hoverRotorSpeeds(const VehicleParams& p, double g) {
  const double w = p.hoverRotorSpeed(g);
  return {w, w, w, w};
}

Simulator::Simulator(const SimulatorConfig& c)
    : config_(c),
      world_(std::make_unique<PhysicsWorld>(c.physics_step_ns, c.gravity_m_s2)),
      sensors_(c.sensors, c.seed, c.gravity_m_s2, c.physics_step_ns, initialState(c)),
      turbulence_rng_(sensorSeed(c.seed, "turbulence")) {
  BodyParams body;
  body.mass_kg = c.vehicle.mass_kg;
  body.inertia_kg_m2 = c.vehicle.inertia_kg_m2;
  body.half_extents_m = c.vehicle.collision_half_extents_m;
  RigidBodyState s0;
  s0.T_W_B = c.initial_T_W_B;
  s0.v_W_m_s = c.initial_v_W_m_s;
  world_->addVehicle(body, s0);
  for (const auto& b : c.scene_boxes) world_->addStaticBox(b.T_W_box, b.half_extents_m);
  truth_ = initialState(c);
  const double idle = c.vehicle.min_rotor_speed_rad_s;
  motors_ = motorsAtSpeeds(c.vehicle,
                           c.initial_rotor_speeds.value_or(RotorSpeeds{idle, idle, idle, idle}));
}

Simulator::~Simulator() = default;

double Simulator::rayDistance(const Vec3& from_W, const Vec3& dir_W, double max_m) const {
  return world_->rayTest(from_W, from_W + dir_W.normalized() * max_m);
}

GroundTruthRecord Simulator::groundTruth() const {
  return detail::groundTruthRecord(truth_, sensors_.imu());
}

void Simulator::step(const RotorSpeeds& command, SensorSink* sink) {
  const auto ray = [this](const Vec3& o, const Vec3& d, double m) { return rayDistance(o, d, m); };
  // Measurements due at t = 0 come first, then physics advances.
  if (truth_.t_ns == 0) sensors_.emit(truth_, sink, ray);
  const double dt = toSeconds(config_.physics_step_ns);
  stepMotors(config_.vehicle, command, dt, &motors_);
  const Mat3 R_W_B = truth_.T_W_B.rotationMatrix();
  const Vec3 v_B = R_W_B.transpose() * truth_.v_W_m_s;
  wrench_ = rotorWrench(config_.vehicle, motors_, v_B, truth_.omega_B_rad_s,
                        batteryThrustScale(config_.vehicle, toSeconds(truth_.t_ns)));
  Vec3 force_W = R_W_B * wrench_.force_B_N;
  const double t_s = toSeconds(truth_.t_ns);
  for (const auto& g : config_.wind) {
    if (t_s >= g.start_s && t_s < g.start_s + g.duration_s) force_W += g.force_W_N;
  }
  if (config_.turbulence_force_std_N.maxCoeff() > 0.0) {
    // Exact discretisation of a Gauss-Markov process: x+ = a x + sigma sqrt(1 - a^2) n.
    const double a = std::exp(-dt / config_.turbulence_time_constant_s);
    std::normal_distribution<double> n(0.0, 1.0);
    const double nx = n(turbulence_rng_), ny = n(turbulence_rng_), nz = n(turbulence_rng_);
    turbulence_W_N_ =
        a * turbulence_W_N_ +
        std::sqrt(1.0 - a * a) * config_.turbulence_force_std_N.cwiseProduct(Vec3(nx, ny, nz));
    force_W += turbulence_W_N_;
  }
  world_->applyWrench(force_W, R_W_B * wrench_.torque_B_Nm);
  world_->step();

  const RigidBodyState s = world_->vehicleState();
  // The IMU truth at the tick just left, t_k: Bullet's semi-implicit Euler (v+ = v + a dt, then
  // p+ = p + v+ dt) makes (v_k+1 - v_k) / dt the second difference of the true positions at t_k
  // (contacts included), and the rotation turns at omega_k before t_k and omega_k+1 after it.
  ImuTruth imu;
  imu.t_ns = truth_.t_ns;
  imu.omega_B_rad_s =
      0.5 * (truth_.omega_B_rad_s + truth_.T_W_B.quaternion().conjugate() * s.omega_W_rad_s);
  imu.specific_force_B_m_s2 = specificForceB(
      truth_.T_W_B.quaternion(), (s.v_W_m_s - truth_.v_W_m_s) / dt, config_.gravity_m_s2);
  sensors_.emitImu(imu, sink);

  truth_.t_ns = world_->now();
  truth_.T_W_B = s.T_W_B;
  truth_.v_W_m_s = s.v_W_m_s;
  truth_.omega_B_rad_s = s.T_W_B.quaternion().conjugate() * s.omega_W_rad_s;

  const Vec3 rpy = rollPitchYawFromRotation(truth_.T_W_B.rotationMatrix());
  if (!truth_.T_W_B.translation().allFinite() || !truth_.v_W_m_s.allFinite() ||
      std::abs(rpy.x()) > 80.0 * M_PI / 180.0 || std::abs(rpy.y()) > 80.0 * M_PI / 180.0 ||
      truth_.T_W_B.translation().norm() > 1000.0) {
    crashed_ = true;
  }
  sensors_.emit(truth_, sink, ray);
}

}  // namespace quadvio::sim
