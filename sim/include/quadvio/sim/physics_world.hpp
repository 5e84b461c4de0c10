#pragma once
// The Bullet world the simulated quad-rotor flies in: gravity along -z of W, a ground plane at
// z = 0, fixed-step integration (1 kHz by default). Bullet types stay inside sim/: this header
// exposes only Eigen and quadvio types.
#include <memory>

#include "quadvio/core/constants.hpp"
#include "quadvio/core/geometry.hpp"
#include "quadvio/core/time.hpp"

namespace quadvio::sim {

struct RigidBodyState {
  SE3 T_W_B;
  Vec3 v_W_m_s = Vec3::Zero();
  Vec3 omega_W_rad_s = Vec3::Zero();
};

struct BodyParams {
  double mass_kg = 1.0;
  Vec3 inertia_kg_m2 = Vec3(0.01, 0.01, 0.02);  ///< principal moments in B
  Vec3 half_extents_m = Vec3(0.2, 0.2, 0.05);   ///< collision box
};

class PhysicsWorld {
 public:
  explicit PhysicsWorld(Duration step_ns = fromMicroseconds(1000),
                        double gravity_m_s2 = kGravity_m_s2);
  ~PhysicsWorld();
  PhysicsWorld(const PhysicsWorld&) = delete;
  PhysicsWorld& operator=(const PhysicsWorld&) = delete;

  /// Adds the vehicle (one rigid body) at `initial`. Only one vehicle per world.
  void addVehicle(const BodyParams& params, const RigidBodyState& initial);
  /// A static box of the scene (walls, furniture) for contact and ray tests.
  void addStaticBox(const SE3& T_W_box, const Vec3& half_extents_m);
  /// Distance from `from_W` along the segment to `to_W` to the first static surface (ground or
  /// box; the vehicle itself is ignored), or a negative value when nothing is hit.
  double rayTest(const Vec3& from_W, const Vec3& to_W) const;
  /// Force and torque in W on the vehicle's centre of mass, held for the next step only.
  void applyWrench(const Vec3& force_W_N, const Vec3& torque_W_Nm);
  /// One fixed step; the clock advances by step_ns.
  void step();

  RigidBodyState vehicleState() const;
  Timestamp now() const { return t_ns_; }
  Duration stepNs() const { return step_ns_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Duration step_ns_;
  Timestamp t_ns_ = 0;
};

}  // namespace quadvio::sim
