#pragma once
// The book's landing pad (§6.1.3): four dark circles of different radii at the corners of a
// rectangle on a light background. Detection: dark blobs (Otsu threshold, contours) whose outline
// fits an ellipse, sub-pixel centroids, four of them ordered by radius (1 smallest, upper left ...
// 4 largest, lower right), the parallelism test (6.2)-(6.3); then the homography from the four
// centroids and the pose with K ((6.1), K of (5.19)), or solvePnP's IPPE as the reference; the
// camera's position in the pad frame and its covariance from the centroids' pixel noise (first
// order). The prediction when the pad is lost (§6.1.3.3, (6.9)-(6.10)) is LandingPadTracker.
// docs/frontend.md has the maths.
#include <Eigen/Core>
#include <array>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "quadvio/calib/camera.hpp"
#include "quadvio/core/downward.hpp"
#include "quadvio/core/geometry.hpp"
#include "quadvio/core/measurements.hpp"
#include "quadvio/frontend/optical_flow.hpp"

namespace quadvio {
class ConfigNode;
}

namespace quadvio::frontend {

/// The pad's circles in the pad frame P (origin at the pad's centre, z up, x along the pad's u
/// axis: sim::LandingPadInfo's frame), in the book's order 1..4 (smallest radius first). Defaults:
/// sim::defaultLandingPad() (a test compares them).
struct LandingPadGeometry {
  std::array<Eigen::Vector2d, 4> centres_P_m = {
      Eigen::Vector2d(-0.25, 0.17), Eigen::Vector2d(0.25, 0.17), Eigen::Vector2d(-0.25, -0.17),
      Eigen::Vector2d(0.25, -0.17)};
  std::array<double, 4> radii_m = {0.05, 0.06, 0.07, 0.08};
};

enum class PadPoseMethod {
  kHomography,  ///< the book: H from the four centroids, [r1 r2 T] = K^-1 H / s, (6.1)
  kIppe,        ///< cv::solvePnP(SOLVEPNP_IPPE) on the same four points (reference)
};

/// The `pad:` section of config/frontend/down_camera.yaml (docs/config.md).
struct PadDetectorOptions {
  LandingPadGeometry geometry;
  double min_radius_px = 4.0;    ///< smaller blobs are not circle candidates
  double max_radius_px = 200.0;  ///< larger ones neither
  /// A blob must be this much darker than the ring round it (grey levels); an image whose range is
  /// smaller has no candidates (black, saturated, flat frames).
  double min_contrast = 40.0;
  /// Outline test: every contour point's normalised radius on the fitted ellipse within
  /// 1 +- max(ellipse_tolerance, 1 px / minor semi-axis).
  double ellipse_tolerance = 0.12;
  int max_candidates = 12;  ///< the largest this many candidates are combined four by four
  /// (6.3): opposite sides of the quadrilateral 1-2-4-3 must be parallel within epsilon. The
  /// printed test compares slopes (6.2), undefined for vertical sides; we compare directions:
  /// |sin(angle between the two sides)| < epsilon (the same for small slopes, any yaw).
  double parallelism_epsilon = 0.15;
  /// Each circle's radius relative to the mean over the four, divided by the pattern's same ratio,
  /// within 1 +- radius_ratio_tolerance (rejects four blobs that are not the pad).
  double radius_ratio_tolerance = 0.12;
  PadPoseMethod pose_method = PadPoseMethod::kHomography;
  /// A circle's image centroid is the centre of its image ellipse, not the image of its centre
  /// (perspective). When true, the first pose predicts that offset for each circle and the pose is
  /// computed again from the corrected centroids.
  bool correct_centroid_bias = true;
  /// Standard deviation of a centroid coordinate, px: the position covariance's input.
  double centroid_sigma_px = 0.01;

  /// Reads the keys of a `pad:` mapping; absent keys keep the defaults above, unknown keys and
  /// out-of-range values throw ConfigError.
  static PadDetectorOptions fromConfig(const ConfigNode& node);
};
std::ostream& operator<<(std::ostream& os, const PadDetectorOptions& o);

/// A dark elliptical blob: a circle candidate.
struct CircleCandidate {
  Eigen::Vector2d centroid_px = Eigen::Vector2d::Zero();  ///< intensity-weighted, sub-pixel
  double radius_px = 0.0;  ///< sqrt(area / pi), area intensity-weighted
};

/// Why the last detection failed (for tests, logs and the docs' tables).
enum class PadRejection {
  kNone,           ///< detected
  kEmptyImage,     ///< empty or unusable image
  kFewCircles,     ///< fewer than four circle candidates
  kNoValidLayout,  ///< no four candidates pass the layout, radius and parallelism tests
  kPoseFailed,     ///< homography or pose degenerate
};
std::string toString(PadRejection r);

/// Normalised DLT (Hartley): H with dst ~ H src, from n >= 4 correspondences (no outlier
/// rejection). nullopt when the sizes differ, n < 4, or the points are degenerate.
std::optional<Eigen::Matrix3d> homographyDlt(const std::vector<Eigen::Vector2d>& src,
                                             const std::vector<Eigen::Vector2d>& dst);

/// (6.1) with Z = 0: H maps pad-plane points (X, Y, 1) to normalised image coordinates (K^-1
/// applied), H = s [r1 r2 T]. Returns T_C_P with r3 = r1 x r2, the rotation projected onto SO(3)
/// (SVD) and the sign chosen so that the pad is in front of the camera. nullopt if degenerate.
std::optional<SE3> poseFromHomography(const Eigen::Matrix3d& H_norm_P);

/// (6.2)-(6.3) on centroids ordered 1..4 (1 upper left, 2 upper right, 3 lower left, 4 lower
/// right): the larger of |sin| of the angles between sides 1-2 and 3-4 and between 1-3 and 2-4.
double parallelismError(const std::array<Eigen::Vector2d, 4>& c);

class LandingPadDetector {
 public:
  /// Throws quadvio::Error on a camera without a positive size.
  LandingPadDetector(const calib::PinholeRadtan& camera, PadDetectorOptions options = {});

  /// Detects the pad and computes T_P_C with its covariance. status kOk when found, kLost
  /// otherwise (lastRejection() says why). Never throws on image content; never returns NaN.
  PadObservation detect(const GrayImage& image, Timestamp t_ns) const;

  /// The pose from four centroids (px, ordered 1..4) as detect() computes it (bias correction per
  /// the options), with the covariance; status kOk, or kLost if degenerate. Used for prediction.
  PadObservation poseFromCentroids(const std::array<Eigen::Vector2d, 4>& centroids_px,
                                   Timestamp t_ns, bool correct_bias) const;

  /// T_C_P from four centroids (px) without bias correction or covariance, by `method`.
  std::optional<SE3> solvePose(const std::array<Eigen::Vector2d, 4>& centroids_px,
                               PadPoseMethod method) const;

  /// Where circle i's image centroid (the centre of its image ellipse) lies for a camera at T_C_P,
  /// px: the projected circle's conic centre (differs from the projected centre under tilt).
  Eigen::Vector2d ellipseCentrePx(const SE3& T_C_P, int i) const;

  /// Dark elliptical blobs of the image (the circle candidates), largest first.
  std::vector<CircleCandidate> findCircleCandidates(const GrayImage& image) const;

  PadRejection lastRejection() const { return last_rejection_; }
  const PadDetectorOptions& options() const { return options_; }
  const calib::PinholeRadtan& camera() const { return camera_; }

 private:
  calib::PinholeRadtan camera_;
  PadDetectorOptions options_;
  mutable PadRejection last_rejection_ = PadRejection::kNone;
};

/// The whole `down_camera:` file: flow, pad and the prediction's bound.
struct LandingPadTrackerOptions {
  OpticalFlowOptions flow;
  PadDetectorOptions pad;
  /// §6.1.3.3: how long the centroids are predicted by the flow (6.9)-(6.10) after the last
  /// detection before the pad is reported kLost, s.
  double max_prediction_s = 1.0;

  /// Reads a `down_camera:` mapping with the sections `flow`, `pad`, `tracker`.
  static LandingPadTrackerOptions fromConfig(const ConfigNode& node);
  /// Loads a file like config/frontend/down_camera.yaml (its root holds `down_camera:` only).
  static LandingPadTrackerOptions loadFile(const std::string& path);
};
std::ostream& operator<<(std::ostream& os, const LandingPadTrackerOptions& o);

struct PadTrackerOutput {
  PadObservation pad;
  FlowMeasurement flow;
};

/// The downward camera's frontend of §6.1.3: pad detection, optical flow velocity, and the
/// prediction of the pad's centroids by the flow when the detection fails ((6.9)-(6.10), per
/// centroid with the fitted flow model), for at most max_prediction_s; then kLost.
/// The flow's tracking zone is centred on the pad when it is known; the flow's depth is the pad's
/// height (detected or predicted) or else `altitude_m` (e.g. the ultrasonic), and its plane normal
/// the pad's z axis or else straight down the camera's axis.
class LandingPadTracker {
 public:
  LandingPadTracker(const calib::PinholeRadtan& camera, const SE3& T_B_C,
                    LandingPadTrackerOptions options = {});

  /// `omega_B_rad_s`: mean body rate since the previous frame (meanBodyRate), absent = no
  /// rotation compensation. `altitude_m`: the camera's height above the ground when known
  /// otherwise (ultrasonic), used when the pad gives none.
  PadTrackerOutput process(const DownwardFrame& frame, const std::optional<Vec3>& omega_B_rad_s,
                           std::optional<double> altitude_m = std::nullopt);

  void reset();
  const LandingPadDetector& detector() const { return detector_; }
  const OpticalFlowVelocity& flow() const { return flow_; }
  const LandingPadTrackerOptions& options() const { return options_; }

 private:
  LandingPadTrackerOptions options_;
  LandingPadDetector detector_;
  OpticalFlowVelocity flow_;
  std::optional<PadObservation> last_pad_;        ///< last detected or predicted
  std::optional<Timestamp> last_detection_t_ns_;  ///< since the last reset
};

}  // namespace quadvio::frontend
