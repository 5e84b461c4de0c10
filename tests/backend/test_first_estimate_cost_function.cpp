// FirstEstimateCostFunction (factors/first_estimate_cost_function.hpp): the residual at the
// current estimate, the Jacobians at the first estimate, in the tangent space Ceres sees; and the
// gauge (global translation, yaw) annihilated at the mixed point, which is what keeps the
// window's null space.
#include <ceres/autodiff_cost_function.h>
#include <gtest/gtest.h>

#include <random>

#include "backend_test_util.hpp"
#include "quadvio/backend/factors/first_estimate_cost_function.hpp"
#include "quadvio/backend/pose_manifold.hpp"
#include "quadvio/backend/state_layout.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {
namespace {

using namespace quadvio::test;  // backend_test_util.hpp
using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// A point in the body frame: r = R_W_B^T (p_W - t_W_B), invariant under a global rigid motion.
struct PointInBody {
  template <typename T>
  bool operator()(const T* pose, const T* p_W, T* r) const {
    const Eigen::Quaternion<T> q(pose[6], pose[3], pose[4], pose[5]);
    const Eigen::Matrix<T, 3, 1> d(p_W[0] - pose[0], p_W[1] - pose[1], p_W[2] - pose[2]);
    Eigen::Map<Eigen::Matrix<T, 3, 1>> out(r);
    out = q.conjugate() * d;
    return true;
  }
};

void poseArray(const SE3& T, double* a) {
  poseToBlock(T, a);
}

// The wrapped factor, a current pose, a first-estimate pose and a point drawn from `seed`.
struct FejCase {
  explicit FejCase(std::uint64_t seed) : rng(seed) {
    poseArray(randomPose(rng), cur);
    poseArray(randomPose(rng), lin);
    l = randomVec3(rng, 3.0);
  }
  /// The factor with the pose at its first estimate and the point at its estimate.
  FirstEstimateCostFunction fej() const {
    return FirstEstimateCostFunction(&inner, {{lin, true}, {nullptr, false}});
  }

  std::mt19937_64 rng;
  const ceres::AutoDiffCostFunction<PointInBody, 3, 7, 3> inner{new PointInBody};
  double cur[7], lin[7];
  Vec3 l;
};

// Tangent Jacobians (3x6 pose, 3x3 point) of `f` at (pose, point), and the residual.
void tangentJacobians(const ceres::CostFunction& f, const double* pose, const double* point,
                      Eigen::Vector3d* r, RowMajor* J_pose, RowMajor* J_point) {
  const double* params[2] = {pose, point};
  RowMajor A(3, 7), B(3, 3);
  double* jac[2] = {A.data(), B.data()};
  ASSERT_TRUE(f.Evaluate(params, r->data(), jac));
  Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
  PoseManifold().PlusJacobian(pose, P.data());
  *J_pose = A * P;
  *J_point = B;
}

TEST(FirstEstimateCostFunction, ResidualAtTheEstimateJacobiansAtTheFirstEstimate) {
  const FejCase c(5);
  const FirstEstimateCostFunction fej = c.fej();
  EXPECT_TRUE(fej.anyFirstEstimate());
  Eigen::Vector3d r, r_ref, r_lin;
  RowMajor Jp, Jl, Jp_ref, Jl_ref, Jp_cur, Jl_cur;
  tangentJacobians(fej, c.cur, c.l.data(), &r, &Jp, &Jl);
  tangentJacobians(c.inner, c.cur, c.l.data(), &r_ref, &Jp_cur, &Jl_cur);
  tangentJacobians(c.inner, c.lin, c.l.data(), &r_lin, &Jp_ref, &Jl_ref);
  EXPECT_LT((r - r_ref).norm(), 1e-14);                    // the residual at the estimate
  EXPECT_LT((Jp - Jp_ref).norm(), 1e-12 * Jp_ref.norm());  // the Jacobians at the first estimate
  EXPECT_LT((Jl - Jl_ref).norm(), 1e-12 * Jl_ref.norm());
  EXPECT_GT((Jp_cur - Jp_ref).norm(), 1e-3 * Jp_ref.norm());  // and these differ here
  // No first estimate: the factor itself.
  const FirstEstimateCostFunction plain(&c.inner, {{nullptr, true}, {nullptr, false}});
  EXPECT_FALSE(plain.anyFirstEstimate());
  tangentJacobians(plain, c.cur, c.l.data(), &r, &Jp, &Jl);
  EXPECT_LT((Jp - Jp_cur).norm(), 1e-14 * Jp_cur.norm());
  EXPECT_LT((Jl - Jl_cur).norm(), 1e-14 * Jl_cur.norm());
  // A residual-only evaluation works too.
  const double* params[2] = {c.cur, c.l.data()};
  EXPECT_TRUE(fej.Evaluate(params, r.data(), nullptr));
  EXPECT_LT((r - r_ref).norm(), 1e-14);
  EXPECT_THROW(FirstEstimateCostFunction(&c.inner, {{c.lin, true}}), Error);
  EXPECT_THROW(FirstEstimateCostFunction(&c.inner, {{c.lin, false}, {c.lin, true}}), Error);
}

// The gauge generators (x, y, z translation, yaw about z_W) at the mixed point (pose at its first
// estimate, point at its estimate) are annihilated by the wrapped Jacobians, and not by those
// of the current point mixed with the first estimate's generator (what the prior-only FEJ did).
TEST(FirstEstimateCostFunction, AnnihilatesTheGaugeAtTheMixedPoint) {
  const FejCase c(6);
  const FirstEstimateCostFunction fej = c.fej();
  // N: 9 x 4 (pose tangent dp_W, dtheta_B; point dp_W), columns x, y, z, yaw.
  const auto gauge = [&c](const double* pose) {
    const SE3 T = poseFromBlock(pose);
    Eigen::Matrix<double, 9, 4> N = Eigen::Matrix<double, 9, 4>::Zero();
    N.block<3, 3>(0, 0).setIdentity();
    N.block<3, 3>(6, 0).setIdentity();
    const Vec3 ez(0, 0, 1);
    N.block<3, 1>(0, 3) = ez.cross(T.translation());
    N.block<3, 1>(3, 3) = T.rotationMatrix().transpose() * ez;
    N.block<3, 1>(6, 3) = ez.cross(c.l);
    return N;
  };
  Eigen::Vector3d r;
  RowMajor Jp, Jl;
  tangentJacobians(fej, c.cur, c.l.data(), &r, &Jp, &Jl);
  RowMajor J(3, 9);
  J << Jp, Jl;
  EXPECT_LT((J * gauge(c.lin)).norm(), 1e-12 * J.norm());
  tangentJacobians(c.inner, c.cur, c.l.data(), &r, &Jp, &Jl);
  J << Jp, Jl;
  EXPECT_GT((J * gauge(c.lin)).norm(), 1e-3 * J.norm());
}

}  // namespace
}  // namespace quadvio::backend
