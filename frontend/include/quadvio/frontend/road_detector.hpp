#pragma once
// The road of §6.3 from the downward camera (§6.3.3.1-6.3.3.2): colour segmentation with the
// thresholds tau_r and tau_b, Gaussian filtering, Hough lines; the points x_l1, x_l2, x_min,
// x_max, x_r1, x_r2 of Fig. 6.14; omega (6.109)-(6.111), 1/omega = K_im z (6.114)-(6.115),
// varsigma (6.116), and the road's direction for the yaw loop. Maths and conventions:
// docs/frontend.md, "Road".
#include <optional>
#include <string>
#include <vector>

#include "quadvio/calib/camera.hpp"
#include "quadvio/core/downward.hpp"
#include "quadvio/core/geometry.hpp"

namespace quadvio {
class ConfigNode;
}

namespace quadvio::frontend {

/// config/frontend/road.yaml (keys in docs/config.md).
struct RoadDetectorOptions {
  int tau_r = 60;                  ///< red: R - max(G, B) > tau_r (gray levels)
  int tau_b = 60;                  ///< blue: B - max(R, G) > tau_b
  double gaussian_sigma_px = 1.0;  ///< Gaussian filter of the two masks (kernel 6 sigma + 1)
  int downsample = 2;              ///< masks and Hough at 1/downsample of the resolution (1 or 2)
  int hough_votes = 60;            ///< cv::HoughLines threshold, in pixels of the reduced image
  double hough_theta_deg = 1.0;    ///< angle resolution of the accumulator
  double max_angle_deg = 60.0;     ///< |road angle| beyond this: not the road (or turned away)
  double parallel_deg = 4.0;       ///< lines within this of the strongest one belong to the road
  double merge_px = 3.0;           ///< lines closer than this (full-resolution px) are one edge
  double border_ratio = 0.0526;    ///< expected K_r / (W - K_r): red band width over omega
  double barrier_ratio = 0.0658;   ///< expected K_b / (W - K_r)
  double ratio_tolerance = 0.6;    ///< a band's width may differ from the expected by this factor
  double min_omega_px = 80.0;      ///< smaller: too high or not the road

  static RoadDetectorOptions fromConfig(const ConfigNode& node);
  static RoadDetectorOptions loadFile(const std::string& path);
};

/// One straight edge in the level image: normal n (unit, n_x > 0 once oriented) and n . p = rho.
struct RoadLine {
  Eigen::Vector2d n = Eigen::Vector2d::UnitX();
  double rho_px = 0.0;
  int votes = 0;
  bool red = true;  ///< red mask (else blue)
};

class RoadDetector {
 public:
  /// Throws quadvio::Error on a camera without a positive size or bad options.
  RoadDetector(const calib::PinholeRadtan& camera, const RoadDetectorOptions& options);

  /// One frame: image (R G B) and, if known, R_L_C, the rotation from the camera to the level
  /// camera (levelRotation()). Never throws on image content; every field finite.
  RoadObservation detect(Timestamp t_ns, const RgbImage& image,
                         const std::optional<Mat3>& R_L_C = std::nullopt);

  /// The level camera's rotation from the real one for a body attitude R_W_B and the mounting
  /// R_B_C: R_L_C = R_W_L^T R_W_C with R_W_L = Rz(yaw of R_W_B) R_B_C.
  static Mat3 levelRotation(const Mat3& R_W_B, const Mat3& R_B_C);

  /// The lines of the last detect() (level image), for tests and figures.
  const std::vector<RoadLine>& lastLines() const { return lines_; }
  const RoadDetectorOptions& options() const { return options_; }

 private:
  calib::PinholeRadtan camera_;
  RoadDetectorOptions options_;
  std::vector<RoadLine> lines_;
};

}  // namespace quadvio::frontend
