#pragma once
// The simulated visual world: textured rectangles (room walls, box faces, decals on the floor),
// the solid boxes they bound (for the physics world's collision shapes and ray tests) and 3-D
// landmarks at the textures' strong corners (for the simulator's feature mode).
// Frames: W is z-up; a rectangle's own frame S has the surface in its x-y plane, texture u along
// x_S, v along y_S, the rectangle spanning [0, size_u] x [0, size_v] from S's origin, and its
// visible side towards +z_S (rectangles are one-sided: seen from behind they are not drawn).
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "quadvio/core/geometry.hpp"
#include "quadvio/sim/texture.hpp"

namespace quadvio::sim {

/// A textured rectangle. origin_W + s * axis_u_W + t * axis_v_W, s in [0, size_u_m], t in
/// [0, size_v_m]; the visible side is towards normal_W() = axis_u_W x axis_v_W.
struct Quad {
  Vec3 origin_W = Vec3::Zero();
  Vec3 axis_u_W = Vec3::UnitX();
  Vec3 axis_v_W = Vec3::UnitY();
  double size_u_m = 1.0;
  double size_v_m = 1.0;
  int texture = 0;  ///< index into Scene::textures()
  double texels_per_m = 100.0;
  bool decal = false;  ///< thin marking on another surface (pad, road, poster): no collision shape

  Vec3 normalW() const { return axis_u_W.cross(axis_v_W); }
  Vec3 pointW(double s_m, double t_m) const { return origin_W + s_m * axis_u_W + t_m * axis_v_W; }
};

/// A solid box: T_W_box maps box-frame points into W; the box spans +-half_extents_m in its frame.
struct SceneBox {
  std::string name;
  SE3 T_W_box;
  Vec3 half_extents_m = Vec3::Constant(0.5);
};

/// A 3-D point on a textured surface at a strong image corner.
struct Landmark {
  std::uint64_t id = 0;
  Vec3 p_W = Vec3::Zero();
  int quad = -1;  ///< index into Scene::quads() of the surface it lies on (-1: unknown)
};

struct RayHit {
  double range_m = 0.0;  ///< distance from the ray's origin along the unit direction
  Vec3 p_W = Vec3::Zero();
  Vec3 normal_W = Vec3::Zero();  ///< the hit rectangle's normal (towards the ray's origin)
  int quad = -1;                 ///< index into Scene::quads()
};

/// The book's landing pad as placed in the scene: circle centres in W (z = pad surface height).
struct LandingPadInfo {
  SE3 T_W_pad;  ///< pad frame: origin at the pad's centre, z up, x along the pad's u axis
  std::vector<Vec3> circle_centres_W;
  std::vector<double> circle_radii_m;
};

/// The road as placed: T_W_road has its origin at the road's start on the left border (the book's
/// inertial frame, §6.3.2), y along the road, z up.
struct RoadInfo {
  SE3 T_W_road;
  RoadPattern pattern;
};

class Scene {
 public:
  int addTexture(std::shared_ptr<const Texture> texture);
  /// Adds a rectangle; throws quadvio::Error on non-orthonormal axes, non-positive sizes or an
  /// unknown texture index. Returns its index.
  int addQuad(const Quad& quad);
  /// Adds a rectangle whose frame S is T_W_S (see the header comment) painted with `surface`,
  /// and, if add_landmarks, the surface's corners as landmarks. Returns the quad index.
  int addSurface(const SE3& T_W_S, const TexturedSurface& surface, bool decal, bool add_landmarks);
  /// Adds a solid box with its five or six faces painted with one mosaic each (the bottom face is
  /// skipped when skip_bottom). Landmarks are added from every face's corners.
  void addBox(const SceneBox& box, double texels_per_m, const MosaicOptions& mosaic,
              std::mt19937& rng, bool skip_bottom = true);
  /// Adds a box whose given face (0..5 = +x, -x, +y, -y, +z, -z of the box frame) carries
  /// `face_surface` stretched to that face's size, the other faces the uniform gray `gray`.
  void addBoxWithFace(const SceneBox& box, int face, const TexturedSurface& face_surface,
                      std::uint8_t gray = 128);
  /// Closed room: the inside faces of the axis-aligned box [min_W, max_W], one mosaic each.
  void addRoom(const Vec3& min_W, const Vec3& max_W, double texels_per_m,
               const MosaicOptions& mosaic, std::mt19937& rng);

  const std::vector<Quad>& quads() const { return quads_; }
  const std::vector<std::shared_ptr<const Texture>>& textures() const { return textures_; }
  /// The solid boxes inside the room (not the room itself).
  const std::vector<SceneBox>& boxes() const { return boxes_; }
  const std::vector<Landmark>& landmarks() const { return landmarks_; }
  /// Room bounds, if addRoom was called.
  std::optional<std::pair<Vec3, Vec3>> roomBoundsW() const { return room_; }
  const std::optional<LandingPadInfo>& landingPad() const { return landing_pad_; }
  const std::optional<RoadInfo>& road() const { return road_; }
  void setLandingPad(const LandingPadInfo& info) { landing_pad_ = info; }
  void setRoad(const RoadInfo& info) { road_ = info; }

  /// Everything solid as boxes, for a physics world: boxes() plus, if there is a room, six slabs of
  /// wall_thickness_m whose inner faces are the room's floor (z = min_W.z), ceiling and walls.
  std::vector<SceneBox> collisionBoxes(double wall_thickness_m = 0.2) const;

  /// First rectangle hit by the ray (origin_W, dir_W) within max_range_m (dir_W need not be unit).
  /// Only visible sides count, as in the renderer. Decals win ties with the surface they lie on
  /// because they sit slightly in front of it.
  std::optional<RayHit> intersect(const Vec3& origin_W, const Vec3& dir_W,
                                  double max_range_m = 1e9) const;

  /// Removes landmarks inside a box (e.g. floor points under a box) or covered by a decal.
  void pruneHiddenLandmarks();

 private:
  std::vector<std::shared_ptr<const Texture>> textures_;
  std::vector<Quad> quads_;
  std::vector<SceneBox> boxes_;
  std::vector<Landmark> landmarks_;
  std::optional<std::pair<Vec3, Vec3>> room_;
  std::optional<LandingPadInfo> landing_pad_;
  std::optional<RoadInfo> road_;
};

/// Scene::intersect for many rays from one viewpoint (the feature camera's occlusion tests),
/// accelerated by an image-plane grid. Built once per viewpoint: the rectangles whose visible
/// side faces the origin (no other can be hit from it: Scene::intersect's range would be
/// negative) are projected through the frame C (z forward) onto the plane z_C = 1, clipped at
/// z_C = near_m, and binned by their bounding boxes into a grid over [lo, hi] of normalised
/// coordinates (x_C/z_C, y_C/z_C). A ray then tests only its cell's rectangles, in index order and
/// with the same arithmetic as Scene::intersect, so the result is the same, bit for bit: every
/// rectangle it can hit is in its cell (bounding boxes carry a margin for rounding; rectangles
/// that reach within near_m of the origin are in every cell). Rays outside the grid or not
/// pointing forward test every rectangle facing the origin.
class ViewRayIndex {
 public:
  /// Throws quadvio::Error on non-finite input, an empty [lo, hi] or a grid without cells.
  ViewRayIndex(const Scene& scene, const Vec3& origin_W, const Quat& q_W_C,
               const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, int cells_x = 16,
               int cells_y = 12, double near_m = 0.01);
  /// The same as scene.intersect(origin_W, dir_W, max_range_m).
  std::optional<RayHit> intersect(const Vec3& dir_W, double max_range_m = 1e9) const;
  const Vec3& originW() const { return origin_W_; }
  /// False when no ray inside the grid can hit rectangle `quad` (it faces away, or it projects
  /// outside the grid and stays farther than near_m): a point on it then projects outside.
  bool reachesGrid(int quad) const { return reaches_grid_[static_cast<size_t>(quad)] != 0; }
  /// Rectangles facing the origin, and the mean number per grid cell (for tests and stats).
  int facingQuads() const { return static_cast<int>(facing_.size()); }
  double meanQuadsPerCell() const;

 private:
  const Scene& scene_;
  Vec3 origin_W_;
  Mat3 R_C_W_;
  Eigen::Vector2d lo_, hi_;
  int cells_x_, cells_y_;
  double cell_w_, cell_h_;
  std::vector<int> facing_;      ///< indices of the rectangles facing the origin, ascending
  std::vector<int> cell_begin_;  ///< CSR offsets into cell_quads_, cells_x * cells_y + 1
  std::vector<int> cell_quads_;  ///< per cell, quad indices ascending
  std::vector<std::uint8_t> reaches_grid_;  ///< per quad of the scene
};

/// Height of decals (landing pad, road) above the floor, and of posters in front of walls: enough
/// for float depth tests to separate them, far below the 1 mm the simulator's tests allow.
constexpr double kDecalOffsetM = 2e-4;

/// A box placed by hand: footprint centre in W, size (x, y, z of the box frame), yaw about z_W;
/// its bottom rests on the floor.
struct FixedBox {
  std::string name;
  Eigen::Vector2d centre_W = Eigen::Vector2d::Zero();
  Vec3 size_m = Vec3::Constant(1.0);
  double yaw_rad = 0.0;
};

struct SceneOptions {
  std::uint32_t seed = 1;
  /// Room corners. Default: 8 x 6 x 3 m around the take-off point with room for the book's
  /// `square` flight (1.5 m forward along +x, 3 m right along -y): 3 m behind, 5 m ahead.
  Vec3 room_min_W = Vec3(-3.0, -4.5, 0.0);
  Vec3 room_max_W = Vec3(5.0, 1.5, 3.0);
  double texels_per_m = 100.0;  // 1 cm texels: sharper costs render speed (docs/sim.md)
  MosaicOptions wall_mosaic{0.2, 0.35, 60};
  MosaicOptions box_mosaic{0.1, 0.35, 60};
  /// Random boxes on the floor: how many, their half width (x and y, each uniform in
  /// [min, max]) and height (uniform in [min, max], at most the room's height less 0.2 m).
  int num_boxes = 8;
  Eigen::Vector2d box_half_width_m = Eigen::Vector2d(0.15, 0.45);
  Eigen::Vector2d box_height_m = Eigen::Vector2d(0.3, 1.4);
  /// Random boxes stay out of these x-y regions (min, max corners in W: the flight area) and
  /// keep box_wall_gap_m from the walls.
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> keep_clear_W = {
      {Eigen::Vector2d(-1.0, -3.8), Eigen::Vector2d(2.5, 0.8)}};
  double box_wall_gap_m = 0.05;
  /// Boxes placed by hand (pillars, furniture), resting on the floor, painted like the random
  /// ones; random boxes keep clear of them.
  std::vector<FixedBox> fixed_boxes;
  bool landing_pad = false;
  Eigen::Vector2d landing_pad_centre_W = Eigen::Vector2d(0.0, 0.0);
  double landing_pad_yaw_rad = 0.0;
  bool road = false;
  RoadPattern road_pattern;
  /// The road's start on its left border (book's inertial origin), the road running along +y_W.
  Eigen::Vector2d road_origin_W = Eigen::Vector2d(2.5, -4.3);
  /// Photographs hung on the walls (e.g. opencv-doc's samples), about 1 m wide each, in order on
  /// the far (+x), left (+y), right (-y) and back (-x) walls.
  std::vector<std::string> poster_paths;
};

/// The indoor room with random boxes, deterministic in options.seed. Throws quadvio::Error on
/// inconsistent options (empty room, boxes that cannot be placed).
Scene makeIndoorRoom(const SceneOptions& options);

}  // namespace quadvio::sim
