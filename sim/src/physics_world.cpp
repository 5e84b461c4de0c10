#include "quadvio/sim/physics_world.hpp"

#include <btBulletDynamicsCommon.h>

#include <vector>

#include "quadvio/core/error.hpp"

// Bullet must be the float64 build (DESIGN.md): a float build would silently disagree with the
// BT_USE_DOUBLE_PRECISION layout the pkg-config flags give us.
static_assert(sizeof(btScalar) == sizeof(double), "quadvio needs Bullet's float64 build");

namespace quadvio::sim {

namespace {
btVector3 bt(const Vec3& v) {
  return btVector3(v.x(), v.y(), v.z());
}
Vec3 eig(const btVector3& v) {
  return Vec3(v.x(), v.y(), v.z());
}
}  // namespace

struct PhysicsWorld::Impl {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world{&dispatcher, &broadphase, &solver, &config};
  btStaticPlaneShape ground_shape{btVector3(0, 0, 1), 0.0};
  btDefaultMotionState ground_motion;
  std::unique_ptr<btRigidBody> ground;
  std::unique_ptr<btBoxShape> vehicle_shape;
  std::unique_ptr<btDefaultMotionState> vehicle_motion;
  std::unique_ptr<btRigidBody> vehicle;
  struct StaticBox {
    std::unique_ptr<btBoxShape> shape;
    std::unique_ptr<btDefaultMotionState> motion;
    std::unique_ptr<btRigidBody> body;
  };
  std::vector<StaticBox> boxes;

  ~Impl() {
    for (auto& b : boxes) world.removeRigidBody(b.body.get());
    if (vehicle) world.removeRigidBody(vehicle.get());
    if (ground) world.removeRigidBody(ground.get());
  }
};

PhysicsWorld::PhysicsWorld(Duration step_ns, double gravity_m_s2)
    : impl_(std::make_unique<Impl>()), step_ns_(step_ns) {
  if (step_ns <= 0) throw Error("PhysicsWorld: step must be positive");
  impl_->world.setGravity(btVector3(0, 0, -gravity_m_s2));
  // Static bodies never move: refresh only the active (vehicle's) bounding box each step instead
  // of all of them (Bullet's default); same contacts, same ray tests.
  impl_->world.setForceUpdateAllAabbs(false);
  btRigidBody::btRigidBodyConstructionInfo info(0.0, &impl_->ground_motion, &impl_->ground_shape);
  impl_->ground = std::make_unique<btRigidBody>(info);
  impl_->world.addRigidBody(impl_->ground.get());
}

PhysicsWorld::~PhysicsWorld() = default;

void PhysicsWorld::addVehicle(const BodyParams& p, const RigidBodyState& s) {
  if (impl_->vehicle) throw Error("PhysicsWorld: a vehicle is already in the world");
  if (!(p.mass_kg > 0.0)) throw Error("PhysicsWorld: vehicle mass must be positive");
  impl_->vehicle_shape = std::make_unique<btBoxShape>(bt(p.half_extents_m));
  const Quat& q = s.T_W_B.quaternion();
  btTransform tr(btQuaternion(q.x(), q.y(), q.z(), q.w()), bt(s.T_W_B.translation()));
  impl_->vehicle_motion = std::make_unique<btDefaultMotionState>(tr);
  btRigidBody::btRigidBodyConstructionInfo info(p.mass_kg, impl_->vehicle_motion.get(),
                                                impl_->vehicle_shape.get(), bt(p.inertia_kg_m2));
  impl_->vehicle = std::make_unique<btRigidBody>(info);
  impl_->vehicle->setActivationState(DISABLE_DEACTIVATION);  // never "sleep" mid-hover
  impl_->vehicle->setDamping(0.0, 0.0);                      // drag is modelled explicitly
  impl_->vehicle->setLinearVelocity(bt(s.v_W_m_s));
  impl_->vehicle->setAngularVelocity(bt(s.omega_W_rad_s));
  impl_->world.addRigidBody(impl_->vehicle.get());
}

void PhysicsWorld::addStaticBox(const SE3& T_W_box, const Vec3& half_extents_m) {
  if (!(half_extents_m.minCoeff() > 0.0)) throw Error("PhysicsWorld: box extents must be positive");
  Impl::StaticBox b;
  b.shape = std::make_unique<btBoxShape>(bt(half_extents_m));
  const Quat& q = T_W_box.quaternion();
  b.motion = std::make_unique<btDefaultMotionState>(
      btTransform(btQuaternion(q.x(), q.y(), q.z(), q.w()), bt(T_W_box.translation())));
  btRigidBody::btRigidBodyConstructionInfo info(0.0, b.motion.get(), b.shape.get());
  b.body = std::make_unique<btRigidBody>(info);
  impl_->world.addRigidBody(b.body.get());
  impl_->boxes.push_back(std::move(b));
}

double PhysicsWorld::rayTest(const Vec3& from_W, const Vec3& to_W) const {
  // Closest hit among static bodies only: the callback skips the vehicle.
  struct StaticOnly : btCollisionWorld::ClosestRayResultCallback {
    StaticOnly(const btVector3& a, const btVector3& b, const btCollisionObject* skip)
        : ClosestRayResultCallback(a, b), skip_(skip) {}
    bool needsCollision(btBroadphaseProxy* proxy) const override {
      return static_cast<const btCollisionObject*>(proxy->m_clientObject) != skip_ &&
             ClosestRayResultCallback::needsCollision(proxy);
    }
    const btCollisionObject* skip_;
  };
  StaticOnly cb(bt(from_W), bt(to_W), impl_->vehicle.get());
  impl_->world.rayTest(bt(from_W), bt(to_W), cb);
  if (!cb.hasHit()) return -1.0;
  return cb.m_closestHitFraction * (to_W - from_W).norm();
}

void PhysicsWorld::applyWrench(const Vec3& force_W_N, const Vec3& torque_W_Nm) {
  if (!impl_->vehicle) throw Error("PhysicsWorld: no vehicle");
  impl_->vehicle->applyCentralForce(bt(force_W_N));
  impl_->vehicle->applyTorque(bt(torque_W_Nm));
}

void PhysicsWorld::step() {
  const double dt = toSeconds(step_ns_);
  // One fixed substep per call: deterministic, no interpolation between substeps.
  impl_->world.stepSimulation(dt, 0, dt);
  impl_->world.clearForces();
  t_ns_ += step_ns_;
}

RigidBodyState PhysicsWorld::vehicleState() const {
  if (!impl_->vehicle) throw Error("PhysicsWorld: no vehicle");
  const btTransform& tr = impl_->vehicle->getCenterOfMassTransform();
  const btQuaternion q = tr.getRotation();
  RigidBodyState s;
  s.T_W_B = SE3(Quat(q.w(), q.x(), q.y(), q.z()), eig(tr.getOrigin()));
  s.v_W_m_s = eig(impl_->vehicle->getLinearVelocity());
  s.omega_W_rad_s = eig(impl_->vehicle->getAngularVelocity());
  return s;
}

}  // namespace quadvio::sim
