#include "quadvio/frontend/stereo_refinement.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>

namespace quadvio::frontend {

namespace {

using Mat23 = Eigen::Matrix<double, 2, 3>;
using Mat26 = Eigen::Matrix<double, 2, 6>;
using Mat63 = Eigen::Matrix<double, 6, 3>;

struct Problem {
  const std::vector<StereoPairObservation>& obs;
  SE3 T_C_B[2];
  double f[2];
  double huber;
};

// Residual (pixels) of the point p_C in camera c against the normalised observation x, and its
// derivative with respect to p_C. false when the point is not in front of the camera.
bool project(const Vec3& p_C, const Eigen::Vector2d& x, double f, Eigen::Vector2d* r, Mat23* J) {
  if (!(p_C.z() > 1e-6)) return false;
  const double iz = 1.0 / p_C.z();
  *r = f * (Eigen::Vector2d(p_C.x() * iz, p_C.y() * iz) - x);
  if (J) {
    *J << f * iz, 0.0, -f * p_C.x() * iz * iz, 0.0, f * iz, -f * p_C.y() * iz * iz;
  }
  return true;
}

// Huber weight (IRLS) of a residual of norm e, and its robust cost.
double huberWeight(double e, double k) {
  return e <= k ? 1.0 : k / e;
}
double huberCost(double e, double k) {
  return e <= k ? 0.5 * e * e : k * (e - 0.5 * k);
}

// Robust cost of the whole problem; infinity when a point falls behind a camera.
double cost(const Problem& P, const SE3& T_c_p, const std::vector<Vec3>& X, double* sq_sum) {
  double c = 0.0, s = 0.0;
  for (size_t i = 0; i < X.size(); ++i) {
    const Vec3 Y = T_c_p * X[i];
    const Eigen::Vector2d* xs[2][2] = {{&P.obs[i].ref0, &P.obs[i].ref1},
                                       {&P.obs[i].cur0, &P.obs[i].cur1}};
    for (int frame = 0; frame < 2; ++frame) {
      for (int cam = 0; cam < 2; ++cam) {
        Eigen::Vector2d r;
        if (!project(P.T_C_B[cam] * (frame == 0 ? X[i] : Y), *xs[frame][cam], P.f[cam], &r,
                     nullptr)) {
          return std::numeric_limits<double>::infinity();
        }
        c += huberCost(r.norm(), P.huber);
        s += r.squaredNorm();
      }
    }
  }
  if (sq_sum) *sq_sum = s;
  return c;
}

}  // namespace

std::optional<StereoRefinementResult> refineStereoMotion(
    const SE3& T_c_p0, const std::vector<Vec3>& X_p,
    const std::vector<StereoPairObservation>& observations, const SE3& T_C0_B, const SE3& T_C1_B,
    double f0_px, double f1_px, const StereoRefinementOptions& options) {
  const size_t n = X_p.size();
  if (n < 3 || observations.size() != n) return std::nullopt;
  const Problem P{observations, {T_C0_B, T_C1_B}, {f0_px, f1_px}, options.huber_px};
  SE3 T = T_c_p0;
  std::vector<Vec3> X = X_p;
  double sq = 0.0;
  double current = cost(P, T, X, &sq);
  if (!std::isfinite(current)) return std::nullopt;
  StereoRefinementResult out;
  out.rms_px_before = std::sqrt(sq / (4.0 * static_cast<double>(n)));
  const Mat3 R_C_B[2] = {T_C0_B.rotationMatrix(), T_C1_B.rotationMatrix()};
  double lambda = 1e-3;
  std::vector<Mat3> Hxx_inv(n);
  std::vector<Mat63> Hpx(n);
  std::vector<Vec3> bx(n);
  for (int it = 0; it < options.max_iterations; ++it) {
    // Normal equations (Gauss-Newton with IRLS Huber weights) of the pose update
    // d = (dt, dw), Y' = Exp(dw) Y + dt (left perturbation of T_c_p), and the point updates dX_i;
    // the points are eliminated by the Schur complement.
    Mat6 Hpp = Mat6::Zero();
    Vec6 bp = Vec6::Zero();
    const Mat3 R = T.rotationMatrix();
    std::vector<Mat3> Hxx(n);
    for (size_t i = 0; i < n; ++i) {
      Mat3 hxx = Mat3::Zero();
      Mat63 hpx = Mat63::Zero();
      Vec3 b_x = Vec3::Zero();
      const Vec3 Y = T * X[i];
      Eigen::Matrix<double, 3, 6> dY_dd;
      dY_dd << Mat3::Identity(), -hat(Y);
      const Eigen::Vector2d* xs[2][2] = {{&observations[i].ref0, &observations[i].ref1},
                                         {&observations[i].cur0, &observations[i].cur1}};
      for (int frame = 0; frame < 2; ++frame) {
        for (int cam = 0; cam < 2; ++cam) {
          Eigen::Vector2d r;
          Mat23 J;
          const Vec3 p_C = P.T_C_B[cam] * (frame == 0 ? X[i] : Y);
          if (!project(p_C, *xs[frame][cam], P.f[cam], &r, &J)) return std::nullopt;
          const double w = huberWeight(r.norm(), options.huber_px);
          const Mat23 J_C = J * R_C_B[cam];  // d r / d (point in the frame's body)
          const Mat23 Jx = frame == 0 ? J_C : Mat23(J_C * R);
          hxx += w * Jx.transpose() * Jx;
          b_x -= w * Jx.transpose() * r;
          if (frame == 1) {
            const Mat26 Jp = J_C * dY_dd;
            Hpp += w * Jp.transpose() * Jp;
            bp -= w * Jp.transpose() * r;
            hpx += w * Jp.transpose() * Jx;
          }
        }
      }
      Hxx[i] = hxx;
      Hpx[i] = hpx;
      bx[i] = b_x;
    }
    bool improved = false;
    for (int attempt = 0; attempt < 5 && !improved; ++attempt) {
      Mat6 S = Hpp;
      Vec6 g = bp;
      for (size_t i = 0; i < n; ++i) {
        Mat3 h = Hxx[i];
        h.diagonal() *= 1.0 + lambda;
        Hxx_inv[i] = h.inverse();
        const Mat63 HpxHinv = Hpx[i] * Hxx_inv[i];
        S -= HpxHinv * Hpx[i].transpose();
        g -= HpxHinv * bx[i];
      }
      S.diagonal() += lambda * Hpp.diagonal();
      const Vec6 d = S.ldlt().solve(g);
      if (!d.allFinite()) return std::nullopt;
      SE3 T_new(expSO3(d.tail<3>()) * T.quaternion(),
                expSO3(d.tail<3>()) * T.translation() + d.head<3>());
      std::vector<Vec3> X_new(n);
      for (size_t i = 0; i < n; ++i) {
        X_new[i] = X[i] + Hxx_inv[i] * (bx[i] - Hpx[i].transpose() * d);
      }
      double sq_new = 0.0;
      const double c_new = cost(P, T_new, X_new, &sq_new);
      if (c_new < current) {
        const double gain = current - c_new;
        T = T_new;
        X = std::move(X_new);
        current = c_new;
        sq = sq_new;
        lambda = std::max(lambda * 0.3, 1e-7);
        improved = true;
        out.iterations = it + 1;
        if (gain < 1e-9 * current) it = options.max_iterations;  // converged
      } else {
        lambda *= 10.0;
      }
    }
    if (!improved) break;
  }
  if (!T.translation().allFinite() || !T.quaternion().coeffs().allFinite()) return std::nullopt;
  out.T_c_p = T;
  out.rms_px_after = std::sqrt(sq / (4.0 * static_cast<double>(n)));
  return out;
}

}  // namespace quadvio::frontend
