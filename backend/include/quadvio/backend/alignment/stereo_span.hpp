#pragma once
// Stage 1 of the moving start's visual-inertial alignment (visual_inertial_alignment.hpp): the
// span's structure from stereo alone. Qin, Li, Shen, "VINS-Mono", IEEE T-RO 2018, §V-A builds it
// by monocular SfM up to scale; here the triangulated stereo points give it metric:
//   fitPairToFirst  - frame k's 3-D points aligned to the first frame's (the book VO's rigid
//                     alignment (7.10)-(7.17) in calib's seeded RANSAC, refit on the inliers);
//   bundleAdjustSpan - the stereo bundle adjustment of the span started from those alignments
//                     (VINS-Mono's global SfM bundle adjustment, with both images' pixels).
// Pure functions: no state; bundleAdjustSpan may throw quadvio::Error from a factor's Create.
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "quadvio/backend/visual_inertial_alignment.hpp"

namespace quadvio::backend::alignment {

/// One pair (first frame, frame k): frame k's points mapped into the first frame's C0.
struct PairFit {
  SE3 T_C0first_C0k;
  int inliers = 0;
  double rms_m = 0.0;             ///< RMS distance of the inliers after the refit
  double spread_m = 0.0;          ///< RMS distance of the inlier points from their centroid
  std::vector<int> inlier_index;  ///< into the pair's point lists
};

/// The RANSAC inlier distance at depth z: threshold_at_1m * max(1, z^2), as the stereo depth
/// error grows with z^2 (disparity noise).
double inlierThreshold(double threshold_at_1m, double depth_m);

/// Seeded RANSAC over 3-point rigid alignments (o.ransac_iterations, inlier distance
/// inlierThreshold(o.ransac_threshold_m, z of the first frame's point)), refit twice on the
/// inliers. src: frame k's points in its C0, dst: the first frame's (same order). Fewer than 3
/// points or no consensus: 0 inliers.
PairFit fitPairToFirst(const std::vector<Vec3>& src, const std::vector<Vec3>& dst,
                       const VisualInertialAlignmentOptions& o, std::uint32_t seed);

struct SpanBundleResult {
  bool ok = false;
  std::string why;                     ///< when not ok: the check (Ceres' message)
  std::vector<double> rms_px;          ///< per frame, over its left and right observations
  std::vector<double> median_depth_m;  ///< per frame, of its left observations (1 if none)
  std::vector<int> observations;       ///< per frame
};

/// Stereo bundle adjustment of the span: poses T_B0_Bk (the first held fixed; *T_B0_B is the
/// start and the result) and the points in B0 seen by at least two frames (each started at its
/// first stereo triangulation, `points[k]`: id -> point in frame k's C0), every left and right
/// pixel a ReprojectionFactor with a Huber loss at 2 sigma (sigma o.pixel_sigma_px); features in
/// `outliers[k]` (RANSAC outliers) left out. The 3-D alignments are only its start and outlier
/// filter: stereo depth at 5 m is uncertain to ~0.1 m (book rig), so aligned point clouds alone
/// are off by degrees, the reprojections by hundredths of a degree (docs/backend.md).
SpanBundleResult bundleAdjustSpan(const std::vector<FrameTracks>& frames,
                                  const calib::StereoRig& rig,
                                  const std::vector<std::map<std::uint64_t, Vec3>>& points,
                                  const std::vector<std::set<std::uint64_t>>& outliers,
                                  const VisualInertialAlignmentOptions& o,
                                  std::vector<SE3>* T_B0_B);

}  // namespace quadvio::backend::alignment
