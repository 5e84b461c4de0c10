#pragma once
// What the downward camera gives the estimators (chapter 6): its image, the optical-flow velocity
// (§5.3, §6.1.4), the landing pad's pose (§6.1.3). Plain types, so the backend needs no frontend
// or OpenCV header (DESIGN.md: what crosses a border is a core type).
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "quadvio/core/geometry.hpp"
#include "quadvio/core/measurements.hpp"
#include "quadvio/core/time.hpp"

namespace quadvio {

/// 8-bit three-channel image, row-major, R G B interleaved, tightly packed (stride == 3 * width).
struct RgbImage {
  int width = 0;
  int height = 0;
  std::shared_ptr<const std::vector<std::uint8_t>> pixels;  ///< 3 * width * height bytes, shared

  bool empty() const { return width <= 0 || height <= 0 || !pixels || pixels->empty(); }
};

/// One exposure of the downward camera: always grey; colour too when the camera renders colour
/// (the road's segmentation needs it, §6.3.3.1).
struct DownwardFrame {
  Timestamp t_ns = 0;
  GrayImage gray;
  RgbImage rgb;  ///< empty for a grey camera
};

/// How far a vision measurement can be trusted.
enum class VisionStatus {
  kOk,         ///< measured, every quality test passed
  kDegraded,   ///< measured, a quality test warned (few inliers, weak geometry)
  kPredicted,  ///< not measured this frame: predicted for a bounded time (e.g. (6.9)-(6.10))
  kLost,       ///< nothing usable
};

/// Optical-flow velocity from the downward camera (§5.3, (6.4)-(6.8)).
struct FlowMeasurement {
  Timestamp t_ns = 0;   ///< stamp of the newer image
  Timestamp dt_ns = 0;  ///< time between the two images
  VisionStatus status = VisionStatus::kLost;
  /// Translational flow with the rotational part (5.43) removed, as the book's pseudo-speeds in the
  /// camera frame C: (V_x / z, V_y / z, V_z / z), 1/s.
  Eigen::Vector3d pseudo_speed_C_1_s = Eigen::Vector3d::Zero();
  Eigen::Matrix3d pseudo_speed_cov = Eigen::Matrix3d::Identity();  ///< (1/s)^2
  /// Metric velocity of the camera in C, when an altitude was given (pseudo-speed times depth).
  std::optional<Eigen::Vector3d> v_C_m_s;
  double depth_m = 0.0;  ///< the depth used for v_C_m_s (0 when none)
  bool rotation_compensated = false;
  int features = 0;  ///< tracked in the tracking zone
  int inliers = 0;
  double min_eigenvalue = 0.0;  ///< of the flow's normal matrix, the §5.3.1 test
};

/// The landing pad seen from the downward camera (§6.1.3).
struct PadObservation {
  Timestamp t_ns = 0;
  VisionStatus status = VisionStatus::kLost;
  /// Pose of the camera C in the pad frame P (origin at the pad's centre, z up, x along the pad's
  /// u axis: sim::LandingPadInfo's frame).
  SE3 T_P_C;
  Eigen::Matrix3d p_P_C_cov_m2 =
      Eigen::Matrix3d::Identity();  ///< covariance of T_P_C's translation
  /// Image centroids of circles 1..4, ordered by radius (1 smallest ... 4 largest), pixels.
  std::array<Eigen::Vector2d, 4> centroids_px{};
  double since_detection_s = 0.0;  ///< 0 when detected in this frame
};

/// Why a road observation is not (fully) usable: one reason, the first the detector met.
enum class RoadProblem {
  kNone,
  kNoImage,       ///< empty or non-colour image
  kNoRoad,        ///< no red or blue line found (road out of view, dark patch over the view)
  kOneBorder,     ///< one red border only: omega from the barrier and that border (degraded)
  kNoBarrier,     ///< both borders, no blue barrier: the centre from the borders (degraded)
  kInconsistent,  ///< lines found, but not the road's layout (widths, order, parallelism)
};

/// The road seen from the downward camera (§6.3.3.1-6.3.3.2). Image quantities are in pixels of
/// a virtual *level* camera: the same centre and focal length f (= f_x) as the real one, its
/// optical axis vertical and its heading the real camera's (the attitude removes roll and pitch;
/// without one the real camera is taken as level). Lateral offsets are signed distances from the
/// principal point along the road's normal n (pointing from the left border to the right one);
/// every field is finite whatever the status (zeros when unseen).
struct RoadObservation {
  Timestamp t_ns = 0;
  VisionStatus status = VisionStatus::kLost;
  RoadProblem problem = RoadProblem::kNoImage;
  int borders_seen = 0;  ///< red borders found (0..2)
  bool barrier_seen = false;
  /// The points of Fig. 6.14 as offsets along n: left border's edges x_l1 < x_l2, the barrier's
  /// x_min < x_max, the right border's x_r1 < x_r2 (px).
  double x_l1_px = 0.0, x_l2_px = 0.0, x_min_px = 0.0, x_max_px = 0.0, x_r1_px = 0.0, x_r2_px = 0.0;
  double omega_px = 0.0;          ///< (6.109)-(6.111): x_rm - x_lm = f W / z (6.114)
  double inv_omega_1_px = 0.0;    ///< 1 / omega = K_im z (6.115); 0 when not measured
  double varsigma_px = 0.0;       ///< (6.116): f (x - x_b) / z, the camera right of the barrier > 0
  double road_angle_rad = 0.0;    ///< the camera's heading relative to the road's, CCW (+: left)
  bool levelled = false;          ///< an attitude was used to level the lines
  double f_px = 0.0;              ///< the level camera's focal length (the real f_x)
  Mat3 R_L_C = Mat3::Identity();  ///< the rotation used to level (camera C to level camera L)
};

/// The image-based state the road laws of §6.3.4 use, from the `road` estimator: the road
/// detector's 1/omega and varsigma with their rates, the flow's forward pseudo-speed, all in the
/// level camera's pixels. Axes of the road: lateral along its normal (left border to right
/// border), forward along the road (the body's heading when road_angle_rad = 0).
struct RoadState {
  Timestamp t_ns = 0;
  VisionStatus status = VisionStatus::kLost;
  double K_im_1_px_m = 0.0;            ///< (6.115): 1 / (f W), 1/(px m)
  double inv_omega_1_px = 0.0;         ///< 1 / omega = K_im z
  double inv_omega_rate_1_px_s = 0.0;  ///< d/dt (1 / omega) by numerical differentiation (6.128)
  double varsigma_px = 0.0;            ///< (6.116)
  double varsigma_rate_px_s = 0.0;     ///< (6.119), = -V_OFx (6.125): from the flow
  /// The forward optical-flow speed f y' / z (px/s), positive forward; the book's V_OFy (6.126) is
  /// its negative. The longitudinal law (6.136) regulates it.
  double forward_flow_px_s = 0.0;
  double road_angle_rad = 0.0;  ///< the body's heading relative to the road, CCW
  bool flow_valid = false;      ///< the rates come from this frame's flow
  /// The ultrasonic altimeter's height of the body above the floor (m, tilt-corrected) and its
  /// rate, low-pass filtered; range_valid when a reading at most the estimator's max age old was
  /// used. The road laws hold the altitude on it while the road is lost (the vision altitude
  /// 1/omega is then unknown).
  bool range_valid = false;
  double range_height_m = 0.0;
  double range_rate_m_s = 0.0;
};

/// K_im of (6.115) for a focal length f and a road whose border centre lines are W apart (the
/// road's outer width less one border width): 1 / (f W), so that z = (1 / omega) / K_im.
inline double roadKim(double f_px, double centre_width_m) {
  return 1.0 / (f_px * centre_width_m);
}

}  // namespace quadvio
