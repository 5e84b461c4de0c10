#pragma once
// Headless software renderer: exact pinhole + radial-tangential images of a Scene.
// Method: ray casting with a per-camera table of pixel bearings (calib::PinholeRadtan::unproject
// at every pixel centre, so distortion is exactly the camera model's), tiles of 8 x 8 pixels that
// keep only the rectangles whose projection can reach them, an inverse-depth test that needs no
// division, and trilinear mip-mapped texture sampling with the footprint of each pixel. Pixels on
// a silhouette (a neighbour sees another rectangle at a depth 2 % or more different) are
// re-sampled 2 x 2 and averaged.
// Pixel (u, v) integer coordinates are pixel centres, as in OpenCV and PinholeRadtan.
#include <cstdint>
#include <memory>
#include <vector>

#include "quadvio/calib/camera.hpp"
#include "quadvio/calib/rig.hpp"
#include "quadvio/core/downward.hpp"
#include "quadvio/core/geometry.hpp"
#include "quadvio/core/measurements.hpp"
#include "quadvio/sim/scene.hpp"

namespace quadvio::sim {

struct RenderOptions {
  double z_near_m = 0.01;       ///< nothing closer than this along the optical axis is drawn
  std::uint8_t background = 0;  ///< where no rectangle is hit (or the pixel has no bearing)
  bool antialias_edges = true;  ///< 2 x 2 supersampling on silhouettes
};

/// Depth along the optical axis (camera z, metres) per pixel, row-major; NaN where nothing is hit.
struct DepthImage {
  int width = 0;
  int height = 0;
  std::vector<float> z_m;
  float at(int x, int y) const { return z_m[static_cast<size_t>(y) * width + x]; }
};

class Renderer {
 public:
  /// The scene must outlive the renderer (it is held by reference and must not change while
  /// rendering). Throws quadvio::Error on a camera without a positive size.
  Renderer(const Scene& scene, const calib::PinholeRadtan& camera, RenderOptions options = {});

  /// Image seen by a camera at pose T_W_C (C: z optical axis, x right, y down). Optionally the
  /// depth of every pixel's centre ray. Deterministic: same inputs, same bytes.
  GrayImage render(const SE3& T_W_C, DepthImage* depth = nullptr) const;
  /// The same view in colour (R G B; gray textures give gray pixels), for a colour camera such
  /// as the downward one (§6.3.3.1 segments the road by colour). Optionally the gray image a
  /// camera would deliver beside it: the luminance 0.299 R + 0.587 G + 0.114 B of these pixels.
  RgbImage renderRgb(const SE3& T_W_C, GrayImage* gray = nullptr,
                     DepthImage* depth = nullptr) const;

  const calib::PinholeRadtan& camera() const { return camera_; }

 private:
  struct QuadC;
  template <int kChannels>
  std::shared_ptr<std::vector<std::uint8_t>> renderPixels(const SE3& T_W_C,
                                                          DepthImage* depth) const;
  const Scene& scene_;
  calib::PinholeRadtan camera_;
  RenderOptions options_;
  int tiles_x_ = 0;
  int tiles_y_ = 0;
  std::vector<float> bx_, by_;            ///< pixel bearing (x, y, 1), NaN without one
  std::vector<float> tile_lo_, tile_hi_;  ///< per tile: bearing bounds (x, y) of its pixels
  float pixel_angle_ = 0.0f;              ///< normalised size of a pixel, 1 / sqrt(fx fy)
  bool linear_bearing_ = false;           ///< no distortion: the bearing is affine in the pixel
  float bearing_x_u_ = 0, bearing_x_v_ = 0, bearing_x_0_ = 0, bearing_y_v_ = 0, bearing_y_0_ = 0;
};

/// Both cameras of a rig, rendered at the same instant from the body pose.
class StereoRenderer {
 public:
  /// threads = 2 renders the right image on a second thread while this one renders the left
  /// (each image is computed exactly as with 1: the bytes are the same).
  StereoRenderer(const Scene& scene, const calib::StereoRig& rig, RenderOptions options = {},
                 int threads = 1);
  /// T_W_C0 = T_W_B * T_B_C0, T_W_C1 = T_W_C0 * T_C0_C1.
  StereoFrame render(Timestamp t_ns, const SE3& T_W_B) const;
  int threads() const { return threads_; }
  const Renderer& left() const { return left_; }
  const Renderer& right() const { return right_; }

 private:
  calib::StereoRig rig_;
  Renderer left_;
  Renderer right_;
  int threads_ = 1;
};

}  // namespace quadvio::sim
