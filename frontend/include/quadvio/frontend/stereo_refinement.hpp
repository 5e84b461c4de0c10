#pragma once
// Refinement of the book VO's motion estimate (not in the book): after RANSAC over the SVD
// alignment (7.10)-(7.17), the motion and the 3-D points are refined jointly on the reprojection
// error in both cameras of both frames (a two-frame stereo bundle adjustment). The SVD treats every
// triangulated point as equally certain, although a stereo point's depth error grows with depth^2;
// reprojection errors are in pixels, where each observation's noise is about the same, so far
// points count as little as their depth deserves.
#include <optional>
#include <vector>

#include "quadvio/core/geometry.hpp"

namespace quadvio::frontend {

/// One point seen in both cameras of the reference and of the current frame: undistorted
/// normalised coordinates (z = 1 plane) of C0 and C1.
struct StereoPairObservation {
  Eigen::Vector2d ref0, ref1, cur0, cur1;
};

struct StereoRefinementOptions {
  int max_iterations = 10;  ///< Levenberg-Marquardt iterations
  /// Huber threshold on each 2-D residual, in pixels (residuals are normalised coordinates times
  /// the camera's focal length).
  double huber_px = 1.0;
};

struct StereoRefinementResult {
  SE3 T_c_p;  ///< refined motion, X_c = T_c_p X_p as in (7.10)
  double rms_px_before = 0.0;
  double rms_px_after = 0.0;
  int iterations = 0;
};

/// Minimises sum_i sum_{cam, frame} huber(|f_cam (pi(T_cam_B T_frame X_i) - obs)|) over T_c_p and
/// the points X_i (reference body frame), starting at T_c_p0 and X_p (the reference frame's
/// triangulated points). T_ref = identity, T_cur = T_c_p. The points are eliminated with the Schur
/// complement (3x3 blocks), so one iteration costs O(n). nullopt for fewer than 3 points, sizes
/// that differ, or a non-finite result; the caller then keeps T_c_p0.
std::optional<StereoRefinementResult> refineStereoMotion(
    const SE3& T_c_p0, const std::vector<Vec3>& X_p,
    const std::vector<StereoPairObservation>& observations, const SE3& T_C0_B, const SE3& T_C1_B,
    double f0_px, double f1_px, const StereoRefinementOptions& options = {});

}  // namespace quadvio::frontend
