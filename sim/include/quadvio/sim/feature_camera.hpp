#pragma once
// The simulator's feature mode (issue 4, item 5): instead of rendering images, project the
// scene's landmarks into both cameras of the rig with pixel noise, producing the same FrameTracks
// the frontend emits, for fast Monte-Carlo runs. A landmark is seen by a camera when it is in
// front, inside the image and not hidden behind another surface (a ray test against the scene).
#include <optional>
#include <random>
#include <vector>

#include "quadvio/calib/rig.hpp"
#include "quadvio/core/measurements.hpp"
#include "quadvio/sim/scene.hpp"
#include "quadvio/sim/sensors.hpp"

namespace quadvio::sim {

struct FeatureCameraOptions {
  double pixel_noise_px = 0.5;  ///< white noise on each coordinate
  double max_range_m = 20.0;
  int max_features = 400;  ///< at most this many per frame (nearest-first is not used:
                           ///< landmarks are taken in id order, deterministic)
  double border_px = 2.0;
  /// Occlusion rays through a per-frame ViewRayIndex (same results as Scene::intersect, tested;
  /// false: brute force over every rectangle, the reference).
  bool use_ray_index = true;
};

class FeatureCamera {
 public:
  FeatureCamera(const Scene& scene, const calib::StereoRig& rig, const FeatureCameraOptions& o,
                std::uint64_t seed);
  /// Tracks seen at the state's time. Left pixel always, right pixel when also seen by cam1.
  /// Age counts consecutive frames in which the landmark was seen in the left camera.
  FrameTracks observe(const TrueState& state);
  /// The exact (noise-free) left and right pixels of a landmark, for tests.
  bool project(const TrueState& state, const Landmark& l, Eigen::Vector2d* left,
               Eigen::Vector2d* right) const;

 private:
  /// One camera at one instant: the transform into it, its ray index and its view bounds.
  struct View {
    Mat3 R_C_W;
    Vec3 t_C_W;
    Vec3 p_W_C;  ///< the camera centre
    const calib::PinholeRadtan* cam = nullptr;
    int index = 0;  ///< 0: left, 1: right
    std::optional<ViewRayIndex> rays;
  };
  View makeView(const SE3& T_W_C, int cam, bool with_rays) const;
  bool inView(const Vec3& p_W, const View& v, Eigen::Vector2d* px) const;
  /// The first surface along the ray from the camera centre is the landmark's own.
  bool unoccluded(const Vec3& p_W, const View& v) const;
  bool visible(const Vec3& p_W, const View& v, Eigen::Vector2d* px) const;

  const Scene& scene_;
  calib::StereoRig rig_;
  FeatureCameraOptions o_;
  std::mt19937_64 rng_;
  /// Per camera: normalised-coordinate bounds of the image (with a margin): the index's grid,
  /// and for a distortion-free camera a test that rejects a landmark before projecting it.
  Eigen::Vector2d view_lo_[2], view_hi_[2];
  bool linear_[2] = {false, false};
  /// Runs of consecutive landmarks on one surface: culled together when it cannot be seen.
  /// Up to 32 consecutive landmarks on one surface and their bounding sphere: culled together
  /// when the surface cannot be seen or the sphere lies outside the view.
  struct Run {
    size_t begin, end;
    int quad;
    Vec3 centre_W;
    double radius_m;
  };
  std::vector<Run> runs_;
  /// Per camera: unit normals (in C) of the view's side planes through the centre, x/z >= lo.x,
  /// x/z <= hi.x, y/z >= lo.y, y/z <= hi.y (distortion-free cameras only).
  Vec3 side_normal_[2][4];
  /// Per landmark (index into scene.landmarks()): frames seen in a row, and the last frame.
  std::vector<int> age_;
  std::vector<std::int64_t> last_seen_;
  std::int64_t frame_ = 0;
};

}  // namespace quadvio::sim
