#pragma once
// A C2 trajectory through stamped poses, for replaying recorded motion (issue 4, item 6; the
// approach of OpenVINS's simulator): a uniform cubic B-spline on R^3 for the position, fitted to
// the samples by linear least squares, and a cumulative cubic B-spline on SO(3) for the
// orientation (Kim et al. 1995; Sommer et al., "Efficient Derivation and Computation of Lie Group
// B-splines", CVPR 2020) with control rotations taken from the samples. Both are C2, so the
// velocity, acceleration and angular velocity a synthetic IMU needs exist everywhere.
#include <vector>

#include "quadvio/core/trajectory_io.hpp"

namespace quadvio::sim {

class TrajectorySpline {
 public:
  /// Fits a spline with knots every `knot_spacing_s` to the poses (at least 4 knot intervals of
  /// data; times strictly increasing). Throws quadvio::Error otherwise.
  TrajectorySpline(const std::vector<StampedPose>& poses, double knot_spacing_s = 0.05);

  Timestamp startNs() const { return t0_; }
  Timestamp endNs() const { return t_end_; }

  SE3 pose(Timestamp t_ns) const;
  /// Velocity of the body origin in W.
  Vec3 velocityW(Timestamp t_ns) const;
  Vec3 accelerationW(Timestamp t_ns) const;

 private:
  // Segment index and normalised time u in [0, 1) for t.
  void locate(Timestamp t_ns, int* i, double* u) const;
  /// d^order p / du^order of the position spline at t (order 0, 1 or 2; per unit u, not second).
  Vec3 positionDerivativeInU(Timestamp t_ns, int order) const;

  Timestamp t0_ = 0, t_end_ = 0;
  double dt_s_ = 0.05;
  std::vector<Vec3> p_ctrl_;
  std::vector<Quat> q_ctrl_;
};

}  // namespace quadvio::sim
