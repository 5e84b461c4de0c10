#include "quadvio/frontend/stereo_vo.hpp"

#include <chrono>
#include <cmath>
#include <limits>

#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/frontend/timing.hpp"

namespace quadvio::frontend {

StereoVoOptions StereoVoOptions::fromConfig(const ConfigNode& n) {
  n.requireOnlyKeys({"min_depth_m", "max_depth_m", "ransac_threshold_px", "ransac_max_iterations",
                     "ransac_confidence", "ransac_seed", "min_inliers", "min_inliers_ok",
                     "min_inlier_ratio_ok", "reference_mode", "keyframe_min_overlap", "weighting",
                     "refinement", "refine_max_iterations", "refine_huber_px"});
  const StereoVoOptions d;
  StereoVoOptions o;
  o.min_depth_m = n.getDoubleOr("min_depth_m", d.min_depth_m, 0.0, 1e6);
  o.max_depth_m = n.getDoubleOr("max_depth_m", d.max_depth_m, 0.0, 1e6);
  if (!(o.max_depth_m > o.min_depth_m)) {
    throw ConfigError(n.where("max_depth_m") + ": must be larger than min_depth_m");
  }
  o.ransac_threshold_px = n.getDoubleOr("ransac_threshold_px", d.ransac_threshold_px, 1e-3, 1e3);
  o.ransac_max_iterations =
      static_cast<int>(n.getIntOr("ransac_max_iterations", d.ransac_max_iterations, 1, 1000000));
  o.ransac_confidence = n.getDoubleOr("ransac_confidence", d.ransac_confidence, 0.5, 0.999999);
  o.ransac_seed = static_cast<std::uint64_t>(
      n.getIntOr("ransac_seed", static_cast<std::int64_t>(d.ransac_seed), 0));
  o.min_inliers = static_cast<int>(n.getIntOr("min_inliers", d.min_inliers, 3, 100000));
  o.min_inliers_ok =
      static_cast<int>(n.getIntOr("min_inliers_ok", d.min_inliers_ok, o.min_inliers, 100000));
  o.min_inlier_ratio_ok = n.getDoubleOr("min_inlier_ratio_ok", d.min_inlier_ratio_ok, 0.0, 1.0);
  o.reference_mode = n.has("reference_mode")
                         ? n.getChoice("reference_mode", {"keyframe", "previous_frame"})
                         : d.reference_mode;
  o.keyframe_min_overlap = n.getDoubleOr("keyframe_min_overlap", d.keyframe_min_overlap, 0.0, 1.0);
  o.weighting =
      n.has("weighting") ? n.getChoice("weighting", {"depth_variance", "none"}) : d.weighting;
  o.refinement =
      n.has("refinement") ? n.getChoice("refinement", {"stereo_ba", "none"}) : d.refinement;
  o.refine_max_iterations =
      static_cast<int>(n.getIntOr("refine_max_iterations", d.refine_max_iterations, 1, 1000));
  o.refine_huber_px = n.getDoubleOr("refine_huber_px", d.refine_huber_px, 1e-3, 1e3);
  return o;
}

std::ostream& operator<<(std::ostream& os, const StereoVoOptions& o) {
  return os << "vo:\n  min_depth_m: " << o.min_depth_m << "\n  max_depth_m: " << o.max_depth_m
            << "\n  ransac_threshold_px: " << o.ransac_threshold_px
            << "\n  ransac_max_iterations: " << o.ransac_max_iterations
            << "\n  ransac_confidence: " << o.ransac_confidence
            << "\n  ransac_seed: " << o.ransac_seed << "\n  min_inliers: " << o.min_inliers
            << "\n  min_inliers_ok: " << o.min_inliers_ok
            << "\n  min_inlier_ratio_ok: " << o.min_inlier_ratio_ok
            << "\n  reference_mode: " << o.reference_mode
            << "\n  keyframe_min_overlap: " << o.keyframe_min_overlap
            << "\n  weighting: " << o.weighting << "\n  refinement: " << o.refinement
            << "\n  refine_max_iterations: " << o.refine_max_iterations
            << "\n  refine_huber_px: " << o.refine_huber_px << "\n";
}

const char* toString(VoMeasurement::Status s) {
  switch (s) {
    case VoMeasurement::Status::kOk:
      return "ok";
    case VoMeasurement::Status::kDegraded:
      return "degraded";
    case VoMeasurement::Status::kLost:
      return "lost";
  }
  return "?";
}

RigProjections rigProjections(const calib::StereoRig& rig) {
  // (7.2)-(7.3) with K = I: Pi_l = Pi0 T_C0_B, Pi_r = Pi0 T_C1_C0 T_C0_B.
  const Mat4 T_C0_B = rig.T_B_C0.inverse().matrix();
  const Mat4 T_C1_B = rig.T_B_C1().inverse().matrix();
  RigProjections P;
  P.P0 = T_C0_B.topRows<3>();
  P.P1 = T_C1_B.topRows<3>();
  return P;
}

std::optional<Vec3> triangulateInBody(const calib::StereoRig& rig, const RigProjections& P,
                                      const Eigen::Vector2d& left_px,
                                      const Eigen::Vector2d& right_px) {
  const auto b0 = rig.cam0.unproject(left_px);
  const auto b1 = rig.cam1.unproject(right_px);
  if (!b0 || !b1) return std::nullopt;
  return calib::triangulateLinear(P.P0, P.P1, b0->head<2>(), b1->head<2>());
}

StereoVo::StereoVo(const calib::StereoRig& rig, const StereoVoOptions& options, const SE3& T_W_B0)
    : rig_(rig),
      options_(options),
      P_(rigProjections(rig)),
      T_C0_B_(rig.T_B_C0.inverse()),
      T_C1_B_(rig.T_B_C1().inverse()),
      T_W_B_(T_W_B0),
      T_W_Bref_(T_W_B0) {
  if (!(options.max_depth_m > options.min_depth_m) || options.min_inliers < 3) {
    throw Error("StereoVo: needs max_depth_m > min_depth_m and min_inliers >= 3");
  }
  if (options.reference_mode != "keyframe" && options.reference_mode != "previous_frame") {
    throw Error("StereoVo: reference_mode must be keyframe or previous_frame, got '" +
                options.reference_mode + "'");
  }
  if (options.refinement != "none" && options.refinement != "stereo_ba") {
    throw Error("StereoVo: refinement must be none or stereo_ba, got '" + options.refinement + "'");
  }
  if (options.weighting != "none" && options.weighting != "depth_variance") {
    throw Error("StereoVo: weighting must be none or depth_variance, got '" + options.weighting +
                "'");
  }
}

void StereoVo::reset(const SE3& T_W_B0) {
  T_W_B_ = T_W_B0;
  T_W_Bref_ = T_W_B0;
  initialised_ = false;
  failed_fits_ = 0;
  reference_.clear();
}

StereoVoResult StereoVo::process(const FrameTracks& tracks) {
  const auto t0 = std::chrono::steady_clock::now();
  StereoVoResult r;
  r.measurement.t_ns = tracks.t_ns;
  r.measurement.status = VoMeasurement::Status::kLost;

  // §7.1.4.2: 3-D points of this frame, in B, keyed by feature id (in the tracks' order, so the
  // sample indices and thus RANSAC's draws are deterministic).
  std::vector<std::uint64_t> ids;
  std::vector<Point> current;
  for (const FeatureTrack& f : tracks.features) {
    if (!f.right_px || !f.left_px.allFinite() || !f.right_px->allFinite()) continue;
    const auto b0 = rig_.cam0.unproject(f.left_px);
    const auto b1 = rig_.cam1.unproject(*f.right_px);
    if (!b0 || !b1) continue;
    const auto X = calib::triangulateLinear(P_.P0, P_.P1, b0->head<2>(), b1->head<2>());
    if (!X || !X->allFinite()) continue;
    const double depth = (T_C0_B_ * *X).z();
    if (depth < options_.min_depth_m || depth > options_.max_depth_m) continue;
    ids.push_back(f.id);
    current.push_back(Point{*X, b0->head<2>(), b1->head<2>()});
  }
  r.triangulated = static_cast<int>(current.size());

  auto finish = [&]() {
    r.measurement.T_W_B = T_W_B_;
    r.rpy_rad = bookEulerAngles(T_W_B_.rotationMatrix());
    r.vo_ms = elapsedMs(t0);
    return r;
  };
  auto makeReference = [&]() {
    reference_.clear();
    for (size_t i = 0; i < ids.size(); ++i) reference_.emplace(ids[i], current[i]);
    T_W_Bref_ = T_W_B_;
    r.new_reference = true;
  };

  if (r.triangulated < options_.min_inliers) return finish();  // lost; keep the reference
  if (!initialised_) {
    // The first frame defines the VO world: T_W_B = T_0 (7.20), exact by definition.
    makeReference();
    initialised_ = true;
    r.measurement.status = VoMeasurement::Status::kOk;
    return finish();
  }

  // Pair previous and current points by id.
  std::vector<Vec3> X_p, X_c;
  std::vector<double> weights;
  std::vector<const Point*> obs, ref_obs;
  for (size_t i = 0; i < ids.size(); ++i) {
    const auto it = reference_.find(ids[i]);
    if (it == reference_.end()) continue;
    X_p.push_back(it->second.X_B);
    X_c.push_back(current[i].X_B);
    obs.push_back(&current[i]);
    ref_obs.push_back(&it->second);
    const double zp = (T_C0_B_ * X_p.back()).z(), zc = (T_C0_B_ * X_c.back()).z();
    weights.push_back(1.0 / (zp * zp * zp * zp + zc * zc * zc * zc));
  }
  r.matched = static_cast<int>(X_p.size());

  // Inlier residual: the previous point moved by the hypothesis, reprojected into both current
  // images, against the current observations (pixels; worst of the two views). Depth noise grows
  // with depth^2, so a fixed 3-D threshold would either drop the far points or admit bad near ones.
  const double f0 = std::sqrt(rig_.cam0.fx * rig_.cam0.fy);
  const double f1 = std::sqrt(rig_.cam1.fx * rig_.cam1.fy);
  const RigidResidual residual = [&](const SE3& T_c_p, size_t i) {
    const Vec3 X_B = T_c_p * X_p[i];
    const Vec3 p0 = T_C0_B_ * X_B, p1 = T_C1_B_ * X_B;
    if (p0.z() <= 0.0 || p1.z() <= 0.0) return std::numeric_limits<double>::infinity();
    const double e0 = (p0.head<2>() / p0.z() - obs[i]->x0).norm() * f0;
    const double e1 = (p1.head<2>() / p1.z() - obs[i]->x1).norm() * f1;
    return std::max(e0, e1);
  };
  RansacOptions ro;
  ro.max_iterations = options_.ransac_max_iterations;
  ro.confidence = options_.ransac_confidence;
  ro.seed = options_.ransac_seed;
  ro.min_inliers = options_.min_inliers;
  std::optional<RansacFit> fit;
  if (r.matched >= options_.min_inliers) {
    fit = ransacAlignPointSets(X_p, X_c, residual, options_.ransac_threshold_px, ro,
                               options_.weighting == "none" ? nullptr : &weights);
  }
  if (!fit) {
    // Lost. Keep the old reference for one more try if it still shares min_inliers_ok ids with
    // the tracks (a single bad fit); otherwise restart from this frame (the motion in between is
    // unknown, the pose is held). A handful of shared ids that give no consensus frame after
    // frame would keep the VO lost for good.
    if (r.matched < options_.min_inliers_ok || ++failed_fits_ > 1) {
      makeReference();
      failed_fits_ = 0;
    }
    return finish();
  }
  failed_fits_ = 0;
  SE3 T_c_p = fit->fit.T_c_p;
  {
    // Not in the book: refine (R, T) and the inliers' points on their reprojection errors in the
    // four views (the SVD weighs a far point's noisy depth like a near one's).
    std::vector<Vec3> X_in;
    std::vector<StereoPairObservation> o_in;
    X_in.reserve(fit->inliers.size());
    o_in.reserve(fit->inliers.size());
    for (int i : fit->inliers) {
      X_in.push_back(X_p[static_cast<size_t>(i)]);
      const Point& rp = *ref_obs[static_cast<size_t>(i)];
      const Point& cp = *obs[static_cast<size_t>(i)];
      o_in.push_back(StereoPairObservation{rp.x0, rp.x1, cp.x0, cp.x1});
    }
    std::optional<StereoRefinementResult> ref;
    if (options_.refinement == "stereo_ba") {
      StereoRefinementOptions so;
      so.max_iterations = options_.refine_max_iterations;
      so.huber_px = options_.refine_huber_px;
      ref = refineStereoMotion(T_c_p, X_in, o_in, T_C0_B_, T_C1_B_, f0, f1, so);
    }
    if (ref) {
      T_c_p = ref->T_c_p;
      r.refined = true;
      r.reprojection_rms_px = ref->rms_px_after;
    } else {
      double sq = 0.0;
      for (size_t k = 0; k < X_in.size(); ++k) {
        const double e = residual(T_c_p, static_cast<size_t>(fit->inliers[k]));
        sq += e * e;
      }
      r.reprojection_rms_px = X_in.empty() ? 0.0 : std::sqrt(sq / X_in.size());
    }
  }
  // (7.10): X_c = R X_p + T maps points of the reference body frame into the current one, so
  // (R, T) = T_Bc_Bref and the body's motion is its inverse, dT = (R^T, -R^T T) (7.18)-(7.19).
  const SE3 dT = T_c_p.inverse();
  const SE3 T_W_B = T_W_Bref_ * dT;  // (7.20)-(7.21): right-multiply the reference's pose
  if (!T_W_B.translation().allFinite() || !T_W_B.quaternion().coeffs().allFinite()) {
    return finish();
  }
  T_W_B_ = T_W_B;
  r.motion_estimated = true;
  r.dT_Bref_Bcur = dT;
  r.rms_m = fit->fit.rms_m;
  r.ransac_iterations = fit->iterations;
  r.measurement.inliers = static_cast<int>(fit->inliers.size());
  const double ratio = static_cast<double>(r.measurement.inliers) / r.matched;
  r.measurement.status =
      r.measurement.inliers >= options_.min_inliers_ok && ratio >= options_.min_inlier_ratio_ok
          ? VoMeasurement::Status::kOk
          : VoMeasurement::Status::kDegraded;
  const double overlap = static_cast<double>(r.matched) / static_cast<double>(reference_.size());
  if (options_.reference_mode == "previous_frame" ||
      r.measurement.status != VoMeasurement::Status::kOk ||
      overlap < options_.keyframe_min_overlap) {
    makeReference();
  }
  return finish();
}

}  // namespace quadvio::frontend
