#pragma once
// Optical-flow velocity of the downward camera (book §5.3, (5.39)-(5.51); §6.1.3.2, (6.4)-(6.8)).
// Shi-Tomasi features in a tracking zone of the older image, pyramidal Lucas-Kanade into the newer
// one (OpenCV; its per-feature normal matrix A^T W^2 A of (5.48) gives the §5.3.1 eigenvalue test),
// the rotational flow (5.43) removed with the gyro's mean rate between the two frames, and the
// pseudo-speeds (V_x, V_y, V_z) / d fitted by least squares to every inlier's flow with the
// translational model (5.42) -- V_z / d (the book's V_OFz, (6.8)) is the flow field's divergence,
// which the book does not say how to get. Outlier vectors are rejected robustly (median absolute
// deviation of the residuals). Metric velocity = pseudo-speed x distance d to the ground plane
// (the pad's or the ultrasonic altitude). docs/frontend.md has the maths.
#include <Eigen/Core>
#include <memory>
#include <optional>
#include <ostream>
#include <vector>

#include "quadvio/calib/camera.hpp"
#include "quadvio/core/downward.hpp"
#include "quadvio/core/geometry.hpp"
#include "quadvio/core/measurements.hpp"

namespace quadvio {
class ConfigNode;
}

namespace quadvio::frontend {

/// The `flow:` section of config/frontend/down_camera.yaml (docs/config.md).
struct OpticalFlowOptions {
  /// Tracking zone: a rectangle of these fractions of the image's width and height. The book
  /// centres it on the landing pad (§6.1.3.2); when no pad centre is given it is centred on the
  /// image.
  double zone_width_fraction = 0.7;
  double zone_height_fraction = 0.7;
  int max_features = 120;         ///< Shi-Tomasi features kept in the zone
  double quality_level = 0.01;    ///< relative to the best corner's score (goodFeaturesToTrack)
  double min_distance_px = 12.0;  ///< between two features
  int block_size = 5;             ///< px, Shi-Tomasi window
  /// Absolute floor on a feature's smaller structure-tensor eigenvalue ((grey level / px)^2, see
  /// structureMinEigenvalue): quality_level is relative, so on a black or flat frame it would
  /// accept noise; this does not.
  double min_corner_eigenvalue = 4.0;
  int lk_window_px = 21;       ///< side of the LK window
  int lk_pyramid_levels = 3;   ///< pyramid levels above the full image (OpenCV maxLevel)
  int lk_max_iterations = 20;  ///< per level
  double lk_epsilon_px = 0.01;
  /// §5.3.1: a feature whose LK normal matrix A^T W^2 A (divided by the window's pixel count, in
  /// (grey level / px)^2 / 255^2, OpenCV's minEigThreshold) has a smaller eigenvalue than this is
  /// rejected: its inverse, the flow's covariance, is too large.
  double lk_min_eigenvalue = 1e-3;
  /// Photometric check: a feature whose LK patch residual (mean absolute difference of the two
  /// windows, grey levels) exceeds this is rejected (e.g. the newer frame is black or noise).
  /// Features must also keep min_corner_eigenvalue of texture in the newer image.
  double lk_max_residual = 20.0;
  /// Robust rejection of flow vectors: residual (after the rotation and the translational model)
  /// above min(max(outlier_mad_factor * 1.4826 * MAD, outlier_floor_px), outlier_max_px) is an
  /// outlier.
  double outlier_mad_factor = 3.0;
  double outlier_floor_px = 0.5;
  double outlier_max_px = 2.0;  ///< ... and the threshold never above this, px
  int min_inliers = 8;          ///< fewer: kLost
  int min_inliers_ok = 25;      ///< fewer: kDegraded
  /// Smallest eigenvalue of the pseudo-speed fit's normal matrix J^T J / n (normalised image
  /// coordinates, dimensionless): below it the divergence (V_z) is ill-conditioned -> kDegraded.
  double min_fit_eigenvalue = 2e-3;
  /// Floor of the per-coordinate flow noise used for the pseudo-speed covariance, px.
  double flow_noise_floor_px = 0.05;
  bool compensate_rotation = true;  ///< remove (5.43) with the gyro (off: for comparisons only)

  /// Reads the keys of a `flow:` mapping; absent keys keep the defaults above, unknown keys and
  /// out-of-range values throw ConfigError.
  static OpticalFlowOptions fromConfig(const ConfigNode& node);
};
std::ostream& operator<<(std::ostream& os, const OpticalFlowOptions& o);

/// What one call to OpticalFlowVelocity::process needs besides the image.
struct FlowInput {
  /// Mean angular rate of the body B w.r.t. W between the previous frame and this one, in B
  /// (e.g. meanBodyRate of the gyro samples); rotated into C with T_B_C. Absent: no compensation.
  std::optional<Vec3> omega_B_rad_s;
  /// Distance of the camera to the ground plane along the plane's normal, m (the pad's height or
  /// the ultrasonic altitude): gives FlowMeasurement::v_C_m_s. Absent or <= 0: pseudo-speeds only.
  std::optional<double> distance_m;
  /// Unit normal of the ground plane in C, pointing from the camera to the plane ((0, 0, 1) when
  /// the camera looks straight down; from the pad's pose or the attitude). Absent: (0, 0, 1).
  std::optional<Vec3> plane_normal_C;
  /// Centre of the tracking zone, px (the book: the landing pad's centre). Absent: image centre.
  std::optional<Eigen::Vector2d> zone_centre_px;
};

/// The fitted flow model of the last call, to predict where image points move (6.9)-(6.10).
struct FlowModel {
  bool valid = false;
  double dt_s = 0.0;
  Vec3 pseudo_speed_C_1_s = Vec3::Zero();  ///< (V_x, V_y, V_z) / d
  Vec3 omega_C_rad_s = Vec3::Zero();       ///< the rate used for the compensation (0 if none)
  Vec3 plane_normal_C = Vec3::UnitZ();
};

/// Tracks features from frame to frame and measures the camera's velocity (§5.3). One instance per
/// camera; copies share the previous frame's state, so do not copy a running instance.
/// Deterministic.
class OpticalFlowVelocity {
 public:
  /// Throws quadvio::Error on a camera without a positive size.
  OpticalFlowVelocity(const calib::PinholeRadtan& camera, const SE3& T_B_C,
                      OpticalFlowOptions options = {});

  /// Flow between the previous frame given and this one. The first frame (or one after a reset, an
  /// empty image, a size change or a non-increasing stamp) gives status kLost with dt_ns 0. Never
  /// throws on image content; never returns NaN.
  FlowMeasurement process(const GrayImage& image, Timestamp t_ns, const FlowInput& input = {});

  /// Where a pixel seen in the previous frame is in the last processed one under the last fitted
  /// model (rotation and translation, on the ground plane): the book's (6.9)-(6.10) applied per
  /// point. Returns px unchanged when the last model is not valid.
  Eigen::Vector2d predictPixel(const Eigen::Vector2d& px) const;
  const FlowModel& lastModel() const { return model_; }
  /// Features tracked into the last frame (px), inliers of the last fit first; for plots/tests.
  const std::vector<Eigen::Vector2d>& lastFeatures() const { return last_features_px_; }

  void reset();
  const OpticalFlowOptions& options() const { return options_; }
  const calib::PinholeRadtan& camera() const { return camera_; }

 private:
  struct State;
  calib::PinholeRadtan camera_;
  SE3 T_B_C_;
  OpticalFlowOptions options_;
  FlowModel model_;
  std::vector<Eigen::Vector2d> last_features_px_;
  std::shared_ptr<State> state_;  // previous image pyramid and features (OpenCV types)
};

/// Mean of the gyro rates of the samples with t0_ns < t_ns <= t1_ns (each sample is the rate at its
/// stamp), in B; nullopt when there is none.
std::optional<Vec3> meanBodyRate(const std::vector<ImuSample>& imu, Timestamp t0_ns,
                                 Timestamp t1_ns);

}  // namespace quadvio::frontend
