#include "quadvio/sim/trajectory_spline.hpp"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>

#include "quadvio/core/error.hpp"

namespace quadvio::sim {

namespace {

// Uniform cubic B-spline basis on one segment, u in [0, 1]: weights of control points
// i, i+1, i+2, i+3 and their first and second derivatives with respect to u.
void basis(double u, double b[4], double db[4], double ddb[4]) {
  const double u2 = u * u, u3 = u2 * u;
  b[0] = (1 - 3 * u + 3 * u2 - u3) / 6.0;
  b[1] = (4 - 6 * u2 + 3 * u3) / 6.0;
  b[2] = (1 + 3 * u + 3 * u2 - 3 * u3) / 6.0;
  b[3] = u3 / 6.0;
  db[0] = (-3 + 6 * u - 3 * u2) / 6.0;
  db[1] = (-12 * u + 9 * u2) / 6.0;
  db[2] = (3 + 6 * u - 9 * u2) / 6.0;
  db[3] = 3 * u2 / 6.0;
  ddb[0] = (6 - 6 * u) / 6.0;
  ddb[1] = (-12 + 18 * u) / 6.0;
  ddb[2] = (6 - 18 * u) / 6.0;
  ddb[3] = 6 * u / 6.0;
}

// Cumulative basis for the SO(3) spline: B~_j = sum_{k >= j} B_k, j = 1..3.
void cumulative(double u, double c[4]) {
  double b[4], db[4], ddb[4];
  basis(u, b, db, ddb);
  c[0] = 1.0;
  c[1] = b[1] + b[2] + b[3];
  c[2] = b[2] + b[3];
  c[3] = b[3];
}

}  // namespace

TrajectorySpline::TrajectorySpline(const std::vector<StampedPose>& poses, double knot_spacing_s)
    : dt_s_(knot_spacing_s) {
  if (!(knot_spacing_s > 0.0)) throw Error("TrajectorySpline: knot spacing must be positive");
  if (poses.size() < 4) throw Error("TrajectorySpline: need at least 4 poses");
  for (size_t i = 1; i < poses.size(); ++i) {
    if (poses[i].t_ns <= poses[i - 1].t_ns) {
      throw Error("TrajectorySpline: pose times must strictly increase (sample " +
                  std::to_string(i) + ")");
    }
  }
  t0_ = poses.front().t_ns;
  const double span = toSeconds(poses.back().t_ns - t0_);
  const int segments = static_cast<int>(std::floor(span / dt_s_));
  if (segments < 4) throw Error("TrajectorySpline: the poses span fewer than 4 knot intervals");
  t_end_ = t0_ + fromSeconds(segments * dt_s_);
  const int n_ctrl = segments + 3;

  // Orientation control points: the sample rotation nearest to each knot time (control point k
  // sits at t0 + (k - 1) dt), sign-aligned so consecutive quaternions are in the same hemisphere.
  q_ctrl_.resize(static_cast<size_t>(n_ctrl));
  size_t j = 0;
  for (int k = 0; k < n_ctrl; ++k) {
    const Timestamp tk = t0_ + fromSeconds((k - 1) * dt_s_);
    while (j + 1 < poses.size() &&
           std::llabs(poses[j + 1].t_ns - tk) <= std::llabs(poses[j].t_ns - tk))
      ++j;
    Quat q = poses[j].T_W_B.quaternion();
    if (k > 0 && q.dot(q_ctrl_[static_cast<size_t>(k - 1)]) < 0.0) q.coeffs() *= -1.0;
    q_ctrl_[static_cast<size_t>(k)] = q;
  }

  // Position control points: least squares over all samples, with a tiny second-difference
  // regulariser so that knots without samples are still determined.
  std::vector<Eigen::Triplet<double>> trip;
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n_ctrl, 3);
  Eigen::MatrixXd AtA_dense;  // not used: sparse normal equations below
  Eigen::SparseMatrix<double> AtA(n_ctrl, n_ctrl);
  std::vector<Eigen::Triplet<double>> ata;
  for (const StampedPose& p : poses) {
    if (p.t_ns > t_end_) break;
    int i;
    double u;
    locate(p.t_ns, &i, &u);
    double b[4], db[4], ddb[4];
    basis(u, b, db, ddb);
    for (int a = 0; a < 4; ++a) {
      rhs.row(i + a) += b[a] * p.T_W_B.translation().transpose();
      for (int c = 0; c < 4; ++c) ata.emplace_back(i + a, i + c, b[a] * b[c]);
    }
  }
  const double reg = 1e-6;
  for (int k = 0; k + 2 < n_ctrl; ++k) {
    const int idx[3] = {k, k + 1, k + 2};
    const double w[3] = {1.0, -2.0, 1.0};
    for (int a = 0; a < 3; ++a)
      for (int c = 0; c < 3; ++c) ata.emplace_back(idx[a], idx[c], reg * w[a] * w[c]);
  }
  AtA.setFromTriplets(ata.begin(), ata.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(AtA);
  if (solver.info() != Eigen::Success) throw Error("TrajectorySpline: position fit failed");
  const Eigen::MatrixXd ctrl = solver.solve(rhs);
  p_ctrl_.resize(static_cast<size_t>(n_ctrl));
  for (int k = 0; k < n_ctrl; ++k) p_ctrl_[static_cast<size_t>(k)] = ctrl.row(k).transpose();
}

void TrajectorySpline::locate(Timestamp t_ns, int* i, double* u) const {
  const double s = toSeconds(std::clamp(t_ns, t0_, t_end_) - t0_) / dt_s_;
  const int segments = static_cast<int>(p_ctrl_.empty() ? q_ctrl_.size() - 3 : p_ctrl_.size() - 3);
  int k = static_cast<int>(std::floor(s));
  if (k >= segments) k = segments - 1;
  *i = k;
  *u = s - k;
}

SE3 TrajectorySpline::pose(Timestamp t_ns) const {
  int i;
  double u;
  locate(t_ns, &i, &u);
  double b[4], db[4], ddb[4], c[4];
  basis(u, b, db, ddb);
  cumulative(u, c);
  Vec3 p = Vec3::Zero();
  for (int a = 0; a < 4; ++a) p += b[a] * p_ctrl_[static_cast<size_t>(i + a)];
  Quat q = q_ctrl_[static_cast<size_t>(i)];
  for (int a = 1; a < 4; ++a) {
    const Vec3 omega = logSO3(q_ctrl_[static_cast<size_t>(i + a - 1)].conjugate() *
                              q_ctrl_[static_cast<size_t>(i + a)]);
    q = q * expSO3(c[a] * omega);
  }
  return SE3(q.normalized(), p);
}

Vec3 TrajectorySpline::positionDerivativeInU(Timestamp t_ns, int order) const {
  int i;
  double u;
  locate(t_ns, &i, &u);
  double b[4], db[4], ddb[4];
  basis(u, b, db, ddb);
  const double* w = order == 0 ? b : order == 1 ? db : ddb;
  Vec3 d = Vec3::Zero();
  for (int a = 0; a < 4; ++a) d += w[a] * p_ctrl_[static_cast<size_t>(i + a)];
  return d;
}

Vec3 TrajectorySpline::velocityW(Timestamp t_ns) const {
  return positionDerivativeInU(t_ns, 1) / dt_s_;
}

Vec3 TrajectorySpline::accelerationW(Timestamp t_ns) const {
  return positionDerivativeInU(t_ns, 2) / (dt_s_ * dt_s_);
}

}  // namespace quadvio::sim
