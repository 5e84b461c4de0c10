#pragma once
// The book's stereo visual odometry (§7.1.4.2-7.1.4.3): features matched left/right are
// triangulated (7.5)-(7.9) with the rig's projection matrices (7.2)-(7.4) into the body frame B;
// the previous and current point sets, paired by feature id, are aligned by SVD (7.10)-(7.17)
// inside RANSAC; the motion of the body dT = (R^T, -R^T T) (7.18)-(7.19) is chained onto the pose
// (7.20)-(7.21), and the attitude read as Euler angles (7.22)-(7.24).
#include <cstdint>
#include <optional>
#include <ostream>
#include <string>
#include <unordered_map>

#include "quadvio/calib/rig.hpp"
#include "quadvio/calib/triangulation.hpp"
#include "quadvio/core/measurements.hpp"
#include "quadvio/frontend/rigid_alignment.hpp"
#include "quadvio/frontend/stereo_refinement.hpp"

namespace quadvio {
class ConfigNode;
}

namespace quadvio::frontend {

struct StereoVoOptions {
  double min_depth_m = 0.2;   ///< triangulated points nearer than this (along C0's z) are dropped
  double max_depth_m = 20.0;  ///< and farther than this (depth noise grows with depth^2)
  /// Inlier test of RANSAC: the previous point moved by the hypothesis must reproject within this
  /// distance of the current observation, in both the left and the right image (pixels).
  double ransac_threshold_px = 1.0;
  int ransac_max_iterations = 200;
  double ransac_confidence = 0.999;
  std::uint64_t ransac_seed = 1;
  int min_inliers = 8;               ///< fewer: status lost, the pose is held
  int min_inliers_ok = 30;           ///< fewer: status degraded
  double min_inlier_ratio_ok = 0.3;  ///< inliers / matched points below this: status degraded
  /// Which earlier frame the current one is aligned to. "previous_frame": the book's chain (7.20)
  /// of frame-to-frame motions, one link per frame. "keyframe": the reference frame is kept while
  /// at least keyframe_min_overlap of its points are still matched (and the fit is ok), so a
  /// still or slow camera does not accumulate per-frame noise; (7.20) gets one link per keyframe.
  std::string reference_mode = "previous_frame";
  double keyframe_min_overlap = 0.7;  ///< matched / reference points, in [0, 1]
  /// Weights of the refit on the inliers. "none": the book's plain (7.11)-(7.14).
  /// "depth_variance": each pair weighted by 1 / (z_p^4 + z_c^4) (z = depth in C0), the inverse
  /// of its stereo depth variance up to a constant, since depth noise grows with z^2.
  std::string weighting = "depth_variance";
  /// What follows RANSAC. "none": the book, the SVD refit on the inliers is the answer.
  /// "stereo_ba": the refit is refined jointly with the inliers' 3-D points on their reprojection
  /// errors in both cameras of both frames (refineStereoMotion, Huber at refine_huber_px).
  std::string refinement = "stereo_ba";
  int refine_max_iterations = 10;
  double refine_huber_px = 1.0;  ///< px

  /// Reads a `vo:` mapping. Absent keys keep the defaults above; unknown keys and out-of-range
  /// values throw ConfigError.
  static StereoVoOptions fromConfig(const ConfigNode& node);
};
std::ostream& operator<<(std::ostream& os, const StereoVoOptions& o);

/// The projection matrices of (7.2)-(7.3) in normalised coordinates (K = I, undistorted points):
/// P0 = Pi0 T_C0_B and P1 = Pi0 T_C1_B, so triangulated points come out in the body frame, the
/// role of the book's (7.4) (left camera w.r.t. the vehicle's centre).
struct RigProjections {
  calib::ProjectionMatrix P0;
  calib::ProjectionMatrix P1;
};
RigProjections rigProjections(const calib::StereoRig& rig);

/// A point seen at left_px / right_px (distorted pixels), in the body frame: both undistorted
/// through the rig's cameras, then calib::triangulateLinear (7.5)-(7.9). nullopt when
/// undistortion fails or the point is behind a camera or at infinity.
std::optional<Vec3> triangulateInBody(const calib::StereoRig& rig, const RigProjections& P,
                                      const Eigen::Vector2d& left_px,
                                      const Eigen::Vector2d& right_px);

struct StereoVoResult {
  VoMeasurement measurement;    ///< T_W_B, status, inliers
  Vec3 rpy_rad = Vec3::Zero();  ///< roll phi, pitch theta, yaw psi of R_W_B (7.22)-(7.24)
  bool motion_estimated = false;
  SE3 dT_Bref_Bcur;            ///< (7.18)-(7.19): the body's motion since the reference frame
  bool new_reference = false;  ///< this frame became the reference of the next ones
  int triangulated = 0;        ///< points of this frame within the depth range
  int matched = 0;             ///< of those, also triangulated in the reference frame
  double rms_m = 0.0;          ///< sqrt of (7.11) over the inliers
  int ransac_iterations = 0;
  bool refined = false;              ///< refinement "stereo_ba" ran and was kept
  double reprojection_rms_px = 0.0;  ///< inliers, 4 views, after the refinement (or the refit)
  double vo_ms = 0.0;                ///< wall time of process()
};
const char* toString(VoMeasurement::Status s);

class StereoVo {
 public:
  /// T_W_B0: the body's pose at the first frame, the book's T_0 (identity by default).
  StereoVo(const calib::StereoRig& rig, const StereoVoOptions& options,
           const SE3& T_W_B0 = SE3::Identity());

  /// One frame's tracks. Frames with fewer than min_inliers stereo points, or whose alignment
  /// fails, give status lost and hold the pose; the last frame with stereo points stays the
  /// reference as long as the tracker keeps its ids, so motion across a bad frame is recovered.
  StereoVoResult process(const FrameTracks& tracks);

  /// Starts again at T_W_B0 with no reference.
  void reset(const SE3& T_W_B0 = SE3::Identity());
  const SE3& pose() const { return T_W_B_; }
  const StereoVoOptions& options() const { return options_; }

 private:
  struct Point {
    Vec3 X_B;
    Eigen::Vector2d x0;  // undistorted normalised left observation
    Eigen::Vector2d x1;  // and right
  };
  calib::StereoRig rig_;
  StereoVoOptions options_;
  RigProjections P_;
  SE3 T_C0_B_, T_C1_B_;
  SE3 T_W_B_;
  SE3 T_W_Bref_;  // pose of the reference frame
  bool initialised_ = false;
  int failed_fits_ = 0;  // consecutive frames whose fit to the reference failed
  std::unordered_map<std::uint64_t, Point> reference_;
};

}  // namespace quadvio::frontend
