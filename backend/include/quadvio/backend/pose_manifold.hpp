#pragma once
// The manifold of the pose block T_W_B (state_layout.hpp): R^3 x SO(3), ambient (p, q_xyzw),
// tangent (dp_W, dtheta_B) with Plus(x, d) = (p + dp, q Exp(dtheta)) and the full rotation angle
// in dtheta. Ceres' own EigenQuaternionManifold multiplies on the left and uses a half-angle
// tangent, which would disagree with core's R ⊞ d = R Exp(d) and with every Jacobian in Forster
// et al. (2017); hence this one.
#include <ceres/manifold.h>

#include <Eigen/Core>

namespace quadvio::backend {

class PoseManifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 7; }
  int TangentSize() const override { return 6; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  /// 7x6, row-major, at delta = 0.
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool RightMultiplyByPlusJacobian(const double* x, int num_rows, const double* ambient_matrix,
                                   double* tangent_matrix) const override;
  /// (p_y - p_x, Log(q_x^-1 q_y)); the quaternion of y need not be normalised.
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  /// 6x7, row-major, d Minus(y, x) / d y at y = x.
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

/// d Minus(y, x) / d y at y = x (6x7): the matrix that turns a tangent-space Jacobian J (n x 6)
/// into an ambient one J * M (n x 7) whose product with PlusJacobian is J again. Factors with
/// analytic Jacobians use it to hand Ceres their tangent-space derivatives.
Eigen::Matrix<double, 6, 7, Eigen::RowMajor> poseMinusJacobian(const double* pose);

/// J_t * poseMinusJacobian(pose) written into the row-major R x 7 array `ambient`, without the
/// 6x7 product: the position columns are J_t's, the quaternion columns J_t's rotation columns
/// times 2 (w I - [v]x | -v). For the factors evaluated thousands of times per update.
template <typename Derived>
void poseTangentToAmbient(const Eigen::MatrixBase<Derived>& J_t, const double* pose,
                          double* ambient) {
  constexpr int R = Derived::RowsAtCompileTime;
  static_assert(R != Eigen::Dynamic && Derived::ColsAtCompileTime == 6);
  const double x = pose[3], y = pose[4], z = pose[5], w = pose[6];
  Eigen::Map<Eigen::Matrix<double, R, 7, Eigen::RowMajor>> A(ambient);
  A.template leftCols<3>() = J_t.template leftCols<3>();
  for (int i = 0; i < R; ++i) {
    const double a = 2.0 * J_t(i, 3), b = 2.0 * J_t(i, 4), c = 2.0 * J_t(i, 5);
    // Row (a, b, c) times (w I - [v]x | -v), w I - [v]x = [w z -y; -z w x; y -x w].
    A(i, 3) = a * w - b * z + c * y;
    A(i, 4) = a * z + b * w - c * x;
    A(i, 5) = -a * y + b * x + c * w;
    A(i, 6) = -(a * x + b * y + c * z);
  }
}

}  // namespace quadvio::backend
