// Stage 1 of the moving start's alignment: the span's stereo structure (stereo_span.hpp;
// VINS-Mono §V-A with metric stereo points).
#include "quadvio/backend/alignment/stereo_span.hpp"

#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "quadvio/backend/factors/reprojection_factor.hpp"
#include "quadvio/backend/pose_manifold.hpp"
#include "quadvio/calib/rigid_alignment.hpp"

namespace quadvio::backend::alignment {

double inlierThreshold(double threshold_at_1m, double depth_m) {
  return threshold_at_1m * std::max(1.0, depth_m * depth_m);
}

PairFit fitPairToFirst(const std::vector<Vec3>& src, const std::vector<Vec3>& dst,
                       const VisualInertialAlignmentOptions& o, std::uint32_t seed) {
  PairFit fit;
  if (src.size() < 3) return fit;
  calib::RansacOptions ro;
  ro.max_iterations = o.ransac_iterations;
  ro.seed = seed;
  ro.min_inliers = 3;
  ro.refit_rounds = 2;
  // Residual over the threshold at 1 m: the pair is an inlier when <= 1.
  const calib::RigidResidual residual = [&](const SE3& T, size_t k) {
    return (T * src[k] - dst[k]).norm() / inlierThreshold(o.ransac_threshold_m, dst[k].z());
  };
  const auto r = calib::ransacAlignPointSets(src, dst, residual, 1.0, ro);
  if (!r) return fit;
  const std::vector<int>& best = r->inliers;
  fit.T_C0first_C0k = r->fit.T_c_p;
  fit.inliers = static_cast<int>(best.size());
  fit.inlier_index = best;
  Vec3 centroid = Vec3::Zero();
  double sq = 0.0;
  for (int k : best) {
    const auto ku = static_cast<size_t>(k);
    sq += (fit.T_C0first_C0k * src[ku] - dst[ku]).squaredNorm();
    centroid += dst[ku];
  }
  centroid /= static_cast<double>(best.size());
  double spread = 0.0;
  for (int k : best) spread += (dst[static_cast<size_t>(k)] - centroid).squaredNorm();
  fit.rms_m = std::sqrt(sq / static_cast<double>(best.size()));
  fit.spread_m = std::sqrt(spread / static_cast<double>(best.size()));
  return fit;
}

SpanBundleResult bundleAdjustSpan(const std::vector<FrameTracks>& frames,
                                  const calib::StereoRig& rig,
                                  const std::vector<std::map<std::uint64_t, Vec3>>& points,
                                  const std::vector<std::set<std::uint64_t>>& outliers,
                                  const VisualInertialAlignmentOptions& o,
                                  std::vector<SE3>* T_B0_B) {
  SpanBundleResult r;
  const size_t n = frames.size();
  PoseManifold manifold;
  ceres::HuberLoss loss(2.0);
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  std::vector<std::array<double, kPoseAmbientSize>> pose(n);
  for (size_t k = 0; k < n; ++k) {
    poseToBlock((*T_B0_B)[k], pose[k].data());
    problem.AddParameterBlock(pose[k].data(), kPoseAmbientSize, &manifold);
  }
  problem.SetParameterBlockConstant(pose[0].data());
  // A point enters when two frames see it; it starts at its first stereo triangulation.
  auto used = [&](size_t k, const FeatureTrack& ft) {
    return ft.left_px.allFinite() && outliers[k].count(ft.id) == 0;
  };
  std::map<std::uint64_t, int> seen;
  for (size_t k = 0; k < n; ++k) {
    for (const auto& ft : frames[k].features) seen[ft.id] += used(k, ft) ? 1 : 0;
  }
  std::map<std::uint64_t, std::array<double, 3>> lm;
  for (size_t k = 0; k < n; ++k) {
    for (const auto& [id, X] : points[k]) {
      if (seen[id] < 2 || lm.count(id) > 0 || outliers[k].count(id) > 0) continue;
      const Vec3 p = (*T_B0_B)[k] * (rig.T_B_C0 * X);
      lm[id] = {p.x(), p.y(), p.z()};
    }
  }
  const Eigen::Matrix2d sqrt_info = reprojectionSqrtInformation(o.pixel_sigma_px);
  const SE3 T_B_C1 = rig.T_B_C1();
  struct Obs {
    size_t frame;
    std::uint64_t id;
    Eigen::Vector2d px;
    bool right;
  };
  std::vector<Obs> obs;
  for (size_t k = 0; k < n; ++k) {
    for (const auto& ft : frames[k].features) {
      const auto it = lm.find(ft.id);
      if (it == lm.end() || !used(k, ft)) continue;
      obs.push_back({k, ft.id, ft.left_px, false});
      problem.AddResidualBlock(
          ReprojectionFactor::Create(rig.cam0, rig.T_B_C0, ft.left_px, sqrt_info), &loss,
          pose[k].data(), it->second.data());
      if (ft.right_px && ft.right_px->allFinite()) {
        obs.push_back({k, ft.id, *ft.right_px, true});
        problem.AddResidualBlock(
            ReprojectionFactor::Create(rig.cam1, T_B_C1, *ft.right_px, sqrt_info), &loss,
            pose[k].data(), it->second.data());
      }
    }
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = 20;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  if (!summary.IsSolutionUsable()) {
    r.why = "stereo bundle adjustment of the span failed (" + summary.message + ")";
    return r;
  }
  r.rms_px.assign(n, 0.0);
  r.observations.assign(n, 0);
  r.median_depth_m.assign(n, 1.0);
  std::vector<std::vector<double>> depth(n);
  for (size_t k = 0; k < n; ++k) (*T_B0_B)[k] = poseFromBlock(pose[k].data());
  for (const Obs& ob : obs) {
    const Vec3 p_B0 = Eigen::Map<const Vec3>(lm[ob.id].data());
    const SE3& T_B_C = ob.right ? T_B_C1 : rig.T_B_C0;
    Eigen::Vector2d e;
    if (!reprojectionResidual(ob.right ? rig.cam1 : rig.cam0, T_B_C, (*T_B0_B)[ob.frame], p_B0,
                              ob.px, &e)) {
      continue;
    }
    r.rms_px[ob.frame] += e.squaredNorm();
    ++r.observations[ob.frame];
    if (!ob.right)
      depth[ob.frame].push_back((T_B_C.inverse() * ((*T_B0_B)[ob.frame].inverse() * p_B0)).z());
  }
  for (size_t k = 0; k < n; ++k) {
    if (r.observations[k] > 0) r.rms_px[k] = std::sqrt(r.rms_px[k] / r.observations[k]);
    auto& d = depth[k];
    if (!d.empty()) {
      std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
      r.median_depth_m[k] = d[d.size() / 2];
    }
  }
  r.ok = true;
  return r;
}

}  // namespace quadvio::backend::alignment
