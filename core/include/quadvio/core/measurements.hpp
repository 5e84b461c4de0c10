#pragma once
// Plain measurement types that cross module borders (DESIGN.md). No OpenCV here: images are a
// small shared byte buffer that the frontend wraps in a cv::Mat header without copying.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "quadvio/core/geometry.hpp"
#include "quadvio/core/time.hpp"

namespace quadvio {

/// One IMU reading in the IMU (= body) frame B.
struct ImuSample {
  Timestamp t_ns = 0;
  Vec3 gyro_rad_s = Vec3::Zero();  ///< angular rate of B w.r.t. W, in B
  Vec3 accel_m_s2 = Vec3::Zero();  ///< specific force in B (reads +g up at rest)
};

/// 8-bit single-channel image, row-major, tightly packed (stride == width).
struct GrayImage {
  int width = 0;
  int height = 0;
  std::shared_ptr<const std::vector<std::uint8_t>> pixels;  ///< width*height bytes, shared

  bool empty() const { return width <= 0 || height <= 0 || !pixels || pixels->empty(); }
  std::uint8_t at(int x, int y) const { return (*pixels)[static_cast<size_t>(y) * width + x]; }
};

/// A hardware-synchronised stereo pair: C0 is the left camera, C1 the right one.
struct StereoFrame {
  Timestamp t_ns = 0;
  GrayImage left;
  GrayImage right;
  /// Optional: the body's rotation since the previous frame given to the same frontend,
  /// integrated from the gyro by the caller (maps this frame's body vectors into the previous
  /// frame's body frame). The tracker starts its temporal search where it moves the features.
  std::optional<Quat> q_Bprev_B;
};

/// Ultrasonic altimeter reading: distance along the sensor's axis (frame U's +z).
struct RangeSample {
  Timestamp t_ns = 0;
  double range_m = 0.0;
  bool valid = true;  ///< false when the sensor reported no echo (then range_m is meaningless)
};

/// Attitude reported by an attitude sensor (the book's IMU with on-board AHRS, §7.2).
struct AttitudeSample {
  Timestamp t_ns = 0;
  Quat q_W_B = Quat::Identity();
  Vec3 omega_B_rad_s = Vec3::Zero();  ///< body rates from the autopilot's rate sensors
};

/// One tracked feature in a stereo frame.
struct FeatureTrack {
  std::uint64_t id = 0;  ///< stable over time while the feature is tracked
  Eigen::Vector2d left_px = Eigen::Vector2d::Zero();
  std::optional<Eigen::Vector2d> right_px;  ///< set when matched in the right image
  int age = 0;                              ///< frames since first detection (0 = new)
};

/// What the backend sees of the images: the frontend and the simulator's feature mode both emit
/// this, so the backend needs no frontend header.
struct FrameTracks {
  Timestamp t_ns = 0;
  std::vector<FeatureTrack> features;
};

/// The book's stereo VO output (§7.1.4): pose of the body in the VO world frame.
struct VoMeasurement {
  enum class Status { kOk, kDegraded, kLost };
  Timestamp t_ns = 0;
  SE3 T_W_B;
  Status status = Status::kLost;
  int inliers = 0;
};

}  // namespace quadvio
