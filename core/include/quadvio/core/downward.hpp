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

}  // namespace quadvio
