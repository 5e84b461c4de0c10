#pragma once
// Rigid alignment of two corresponding 3-D point sets, the motion estimate of the book's stereo VO
// (§7.1.4.3): the closed-form SVD solution (7.10)-(7.17) with the reflection fix (7.16), and a
// seeded RANSAC that uses it as the hypothesis generator and refits on all inliers. In calib so
// that the frontend's VO and the backend's moving start share it.
#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "quadvio/core/geometry.hpp"

namespace quadvio::calib {

struct RigidFit {
  SE3 T_c_p;  ///< X_c = R X_p + T (7.10), as a transform from the "previous" set to the "current"
  bool reflection_fixed = false;  ///< (7.16) had to flip the last singular direction
  double rms_m = 0.0;             ///< sqrt of e^2(R, T) (7.11) at the solution
};

/// Least-squares R, T minimising (7.11) over n >= 3 pairs. With `weights` (one positive number per
/// pair) the means (7.12)-(7.13), the covariance (7.14) and the error (7.11) are weighted averages
/// instead of plain ones; everything else is unchanged. nullopt for fewer than 3 points, sizes
/// that differ, non-finite input or a degenerate configuration (all points collinear or equal).
std::optional<RigidFit> alignPointSets(const std::vector<Vec3>& X_p, const std::vector<Vec3>& X_c,
                                       const std::vector<double>* weights = nullptr);

struct RansacOptions {
  int max_iterations = 200;   ///< hypotheses drawn at most
  double confidence = 0.999;  ///< stop once an all-inlier sample was drawn with this probability
  std::uint64_t seed = 1;     ///< the generator is re-seeded on every call: same input, same output
  int min_inliers = 3;        ///< fewer inliers than this is a failure
  int refit_rounds = 3;       ///< refit-on-inliers rounds after the search
};

struct RansacFit {
  RigidFit fit;              ///< refit on all inliers of the best hypothesis
  std::vector<int> inliers;  ///< indices into the input, ascending
  int iterations = 0;
};

/// Residual of pair i under a hypothesis T_c_p; the pair is an inlier when residual <= threshold.
using RigidResidual = std::function<double(const SE3& T_c_p, size_t i)>;

/// RANSAC over minimal samples of 3 pairs, hypotheses by alignPointSets(), each new best one
/// refit on its inliers before it is scored (LO-RANSAC); the best hypothesis' inliers are refit
/// (with `weights` if given), and refit again on the refit's inliers until they stop changing (at
/// most refit_rounds times). nullopt when no hypothesis reaches min_inliers.
std::optional<RansacFit> ransacAlignPointSets(const std::vector<Vec3>& X_p,
                                              const std::vector<Vec3>& X_c,
                                              const RigidResidual& residual, double threshold,
                                              const RansacOptions& options,
                                              const std::vector<double>* weights = nullptr);

}  // namespace quadvio::calib
