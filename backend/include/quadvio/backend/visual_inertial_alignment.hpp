#pragma once
// Visual-inertial alignment for a moving start (issue 6): from a short span of stereo frames and
// the IMU samples covering it, the gravity direction, every frame's pose and velocity and the gyro
// bias, with no rest assumed. The idea of Qin, Li, Shen, "VINS-Mono: A Robust and Versatile
// Monocular Visual-Inertial State Estimator", IEEE T-RO 2018, §V "Estimator initialisation"
// (gyro bias from rotations, then velocities and gravity from the preintegrated deltas, then
// gravity refined on its sphere), with stereo in place of monocular SfM: the triangulated points
// give metric scale, so there is no scale unknown. Preintegration: Forster et al. T-RO 2017.
// Steps (docs/backend.md, "Initialisation"):
//   1. per frame: stereo points in C0; each frame's pose relative to the first from the points
//      both share (Eigen::umeyama, no scale, in a deterministic RANSAC, refit on the inliers),
//      then a stereo bundle adjustment of the span's poses and points started from them (the
//      RANSAC outliers left out);
//   2. gyro bias: linearised least squares on log(dR_ij(b_g)^T R_i^T R_j), re-preintegrated;
//   3. velocities and gravity in B0 from the dv, dp constraints (one linear solve), gravity then
//      refined with its norm fixed (2-DoF tangent steps), velocities re-solved;
//   4. W: gravity along -z_W, yaw 0, origin at the first frame.
// Pure function: no state, never throws for bad data, never returns NaN; a failure names the
// check, the measured value and the config key.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "quadvio/backend/imu_preintegration.hpp"
#include "quadvio/calib/rig.hpp"
#include "quadvio/core/measurements.hpp"

namespace quadvio::backend {

struct VisualInertialAlignmentOptions {
  int min_frames = 6;            ///< initialisation.moving_min_frames
  int min_stereo_features = 20;  ///< initialisation.moving_min_features, per frame
  int min_inliers = 20;          ///< initialisation.moving_min_inliers, per pair (first, i)
  /// RANSAC inlier distance between the aligned 3-D points at 1 m depth; it grows with depth^2
  /// as the stereo depth error does (initialisation.moving_ransac_threshold_m).
  double ransac_threshold_m = 0.05;
  int ransac_iterations = 100;    ///< minimal 3-point samples per pair
  std::uint32_t ransac_seed = 1;  ///< the sampling is seeded: the result is deterministic
  /// | |g| - gravity_m_s2 | of the unconstrained solve
  /// (initialisation.moving_max_gravity_error_m_s2).
  double max_gravity_error_m_s2 = 0.3;
  /// IMU samples may be at most this far apart inside the span.
  double max_imu_gap_s = 0.1;
  // Stereo triangulation and the bundle adjustment (the window's vision.* keys).
  double pixel_sigma_px = 0.5;
  double min_depth_m = 0.2;
  double max_depth_m = 30.0;
  double max_reprojection_error_px = 3.0;
  // IMU.
  ImuNoiseParams imu_noise;
  double gravity_m_s2 = kGravity_m_s2;
  ImuIntegrationMethod integration = ImuIntegrationMethod::kMidpoint;
};

struct AlignedFrame {
  Timestamp t_ns = 0;
  SE3 T_W_B;                ///< W: gravity along -z_W, yaw 0 and origin at the first frame
  Vec3 v_W = Vec3::Zero();  ///< m/s
  int stereo_features = 0;  ///< triangulated in this frame
  int inliers = 0;          ///< RANSAC inliers against the first frame (the first: its features)
  double alignment_rms_m = 0.0;      ///< RMS 3-D distance of the inliers after the refit
  double reprojection_rms_px = 0.0;  ///< after the span's bundle adjustment
};

struct VisualInertialAlignmentResult {
  bool ok = false;
  std::string failure;  ///< empty when ok: the check, the measured value, the key
  Mat3 R_W_B0 = Mat3::Identity();
  std::vector<AlignedFrame> frames;  ///< in input order
  ImuBias bias;                      ///< gyro estimated, accelerometer 0
  /// Norm of the gravity of the unconstrained linear solve (before the norm is fixed).
  double gravity_norm_before_refinement_m_s2 = 0.0;
  /// RMS of the whitened residuals of the final velocity solve (dv and dp rows; ~1 when the
  /// sigmas fit the data).
  double residual_rms = 0.0;
  /// RMS reprojection error of the span's bundle adjustment (pixels).
  double reprojection_rms_px = 0.0;
  /// RMS of the gyro-bias residuals log(dR^T R_i^T R_j) after the bias (rad).
  double rotation_residual_rms_rad = 0.0;
};

/// Stereo point in C0 from a left and a right pixel (both undistorted, linear triangulation with
/// P0 = [I | 0], P1 = T_C1_C0 in normalised coordinates), accepted when its depth is in
/// [min_depth_m, max_depth_m] in both cameras and it reprojects within max_reprojection_error_px
/// in both images; nullopt otherwise. Shared with the sliding window's landmark creation.
std::optional<Vec3> triangulateStereoPoint(const calib::StereoRig& rig, const Eigen::Vector2d& left,
                                           const Eigen::Vector2d& right, double min_depth_m,
                                           double max_depth_m, double max_reprojection_error_px);

/// Aligns `frames` (time-ordered, stereo pixels) with the IMU samples `imu` (time-ordered,
/// covering the frames' span). See the file comment; never throws for bad data.
VisualInertialAlignmentResult alignVisualInertial(const std::vector<FrameTracks>& frames,
                                                  const calib::StereoRig& rig,
                                                  const std::vector<ImuSample>& imu,
                                                  const VisualInertialAlignmentOptions& options);

}  // namespace quadvio::backend
