#include "quadvio/sim/scene.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "quadvio/core/error.hpp"

namespace quadvio::sim {

namespace {

/// One face of an axis-aligned box centred at the origin, as a rectangle frame in the box frame.
struct FaceFrame {
  Vec3 origin;
  Vec3 u;
  Vec3 v;
  double size_u;
  double size_v;
};

/// Faces +x, -x, +y, -y, +z, -z with outward normals u x v; inward swaps u and v.
std::array<FaceFrame, 6> boxFaces(const Vec3& h, bool inward) {
  const Vec3 X = Vec3::UnitX(), Y = Vec3::UnitY(), Z = Vec3::UnitZ();
  std::array<FaceFrame, 6> f = {{
      {Vec3(h.x(), -h.y(), -h.z()), Y, Z, 2 * h.y(), 2 * h.z()},
      {Vec3(-h.x(), h.y(), -h.z()), -Y, Z, 2 * h.y(), 2 * h.z()},
      {Vec3(h.x(), h.y(), -h.z()), -X, Z, 2 * h.x(), 2 * h.z()},
      {Vec3(-h.x(), -h.y(), -h.z()), X, Z, 2 * h.x(), 2 * h.z()},
      {Vec3(-h.x(), -h.y(), h.z()), X, Y, 2 * h.x(), 2 * h.y()},
      {Vec3(-h.x(), -h.y(), -h.z()), Y, X, 2 * h.y(), 2 * h.x()},
  }};
  if (inward) {
    for (auto& face : f) {
      std::swap(face.u, face.v);
      std::swap(face.size_u, face.size_v);
    }
  }
  return f;
}

SE3 faceToWorld(const SE3& T_W_box, const FaceFrame& f) {
  Mat3 R;
  R.col(0) = f.u;
  R.col(1) = f.v;
  R.col(2) = f.u.cross(f.v);
  return T_W_box * SE3(R, f.origin);
}

void checkBox(const SceneBox& box) {
  if (!(box.half_extents_m.minCoeff() > 0.0) || !box.half_extents_m.allFinite()) {
    throw Error("Scene: box '" + box.name + "' needs positive, finite half extents");
  }
}

}  // namespace

int Scene::addTexture(std::shared_ptr<const Texture> texture) {
  if (!texture) {
    throw Error("Scene::addTexture: null texture");
  }
  textures_.push_back(std::move(texture));
  return static_cast<int>(textures_.size()) - 1;
}

int Scene::addQuad(const Quad& q) {
  if (std::abs(q.axis_u_W.norm() - 1.0) > 1e-9 || std::abs(q.axis_v_W.norm() - 1.0) > 1e-9 ||
      std::abs(q.axis_u_W.dot(q.axis_v_W)) > 1e-9) {
    throw Error("Scene::addQuad: axes must be orthonormal");
  }
  if (!(q.size_u_m > 0.0) || !(q.size_v_m > 0.0) || !(q.texels_per_m > 0.0) ||
      !q.origin_W.allFinite()) {
    throw Error("Scene::addQuad: sizes and texels_per_m must be positive, origin finite");
  }
  if (q.texture < 0 || q.texture >= static_cast<int>(textures_.size())) {
    throw Error("Scene::addQuad: unknown texture index " + std::to_string(q.texture));
  }
  quads_.push_back(q);
  return static_cast<int>(quads_.size()) - 1;
}

int Scene::addSurface(const SE3& T_W_S, const TexturedSurface& surface, bool decal,
                      bool add_landmarks) {
  Quad q;
  const Mat3 R = T_W_S.rotationMatrix();
  q.origin_W = T_W_S.translation();
  q.axis_u_W = R.col(0);
  q.axis_v_W = R.col(1);
  q.size_u_m = surface.size_u_m;
  q.size_v_m = surface.size_v_m;
  q.texels_per_m = surface.texels_per_m;
  q.decal = decal;
  q.texture = addTexture(surface.texture);
  const int index = addQuad(q);
  if (add_landmarks) {
    for (const auto& c : surface.corners_m) {
      landmarks_.push_back(Landmark{landmarks_.size(), q.pointW(c.x(), c.y()), index});
    }
  }
  return index;
}

void Scene::addBox(const SceneBox& box, double texels_per_m, const MosaicOptions& mosaic,
                   std::mt19937& rng, bool skip_bottom) {
  checkBox(box);
  const auto faces = boxFaces(box.half_extents_m, false);
  for (int i = 0; i < 6; ++i) {
    if (skip_bottom && i == 5) {
      continue;
    }
    const auto& f = faces[static_cast<size_t>(i)];
    addSurface(faceToWorld(box.T_W_box, f),
               makeMosaic(f.size_u, f.size_v, texels_per_m, mosaic, rng), false, true);
  }
  boxes_.push_back(box);
}

void Scene::addBoxWithFace(const SceneBox& box, int face, const TexturedSurface& face_surface,
                           std::uint8_t gray) {
  checkBox(box);
  if (face < 0 || face > 5) {
    throw Error("Scene::addBoxWithFace: face must be 0..5");
  }
  const auto faces = boxFaces(box.half_extents_m, false);
  auto flat = std::make_shared<Texture>(1, 1, std::vector<std::uint8_t>{gray});
  for (int i = 0; i < 6; ++i) {
    const auto& f = faces[static_cast<size_t>(i)];
    TexturedSurface s;
    if (i == face) {
      // Stretch the surface's texture over the face; its corners scale with it.
      s = face_surface;
      const double ku = f.size_u / face_surface.size_u_m;
      const double kv = f.size_v / face_surface.size_v_m;
      if (std::abs(ku - kv) > 1e-9 * std::max(ku, kv)) {
        throw Error("Scene::addBoxWithFace: the surface's aspect ratio must match the face's");
      }
      s.texels_per_m = face_surface.texels_per_m / ku;
      s.size_u_m = f.size_u;
      s.size_v_m = f.size_v;
      for (auto& c : s.corners_m) {
        c *= ku;
      }
    } else {
      s.texture = flat;
      s.size_u_m = f.size_u;
      s.size_v_m = f.size_v;
      s.texels_per_m = 1.0 / std::max(f.size_u, f.size_v);
    }
    addSurface(faceToWorld(box.T_W_box, f), s, false, i == face);
  }
  boxes_.push_back(box);
}

void Scene::addRoom(const Vec3& min_W, const Vec3& max_W, double texels_per_m,
                    const MosaicOptions& mosaic, std::mt19937& rng) {
  if (!((max_W - min_W).minCoeff() > 0.0)) {
    throw Error("Scene::addRoom: max_W must exceed min_W on every axis");
  }
  if (room_) {
    throw Error("Scene::addRoom: the scene already has a room");
  }
  const Vec3 h = 0.5 * (max_W - min_W);
  const SE3 T_W_room(Quat::Identity(), 0.5 * (min_W + max_W));
  for (const auto& f : boxFaces(h, true)) {
    addSurface(faceToWorld(T_W_room, f), makeMosaic(f.size_u, f.size_v, texels_per_m, mosaic, rng),
               false, true);
  }
  room_ = std::make_pair(min_W, max_W);
}

std::vector<SceneBox> Scene::collisionBoxes(double wall_thickness_m) const {
  if (!(wall_thickness_m > 0.0)) {
    throw Error("Scene::collisionBoxes: wall_thickness_m must be positive");
  }
  std::vector<SceneBox> out = boxes_;
  if (room_) {
    const Vec3& lo = room_->first;
    const Vec3& hi = room_->second;
    const Vec3 c = 0.5 * (lo + hi);
    const double th = wall_thickness_m;
    // Slabs extend by th beyond the room's edges so the corners are closed.
    const Vec3 h = 0.5 * (hi - lo) + Vec3::Constant(th);
    const char* names[3][2] = {
        {"wall_-x", "wall_+x"}, {"wall_-y", "wall_+y"}, {"floor", "ceiling"}};
    for (int axis = 0; axis < 3; ++axis) {
      for (int side = 0; side < 2; ++side) {
        Vec3 half = h;
        half[axis] = 0.5 * th;
        Vec3 centre = c;
        centre[axis] = side == 0 ? lo[axis] - 0.5 * th : hi[axis] + 0.5 * th;
        out.push_back(SceneBox{names[axis][side], SE3(Quat::Identity(), centre), half});
      }
    }
  }
  return out;
}

namespace {

/// Rectangle `index` against the unit ray (o, d): replaces `best` when hit nearer. The one
/// arithmetic of Scene::intersect and ViewRayIndex::intersect, so that both give the same bits.
inline void testQuad(const Quad& q, int index, const Vec3& o, const Vec3& d, double max_range_m,
                     std::optional<RayHit>& best) {
  const Vec3 n = q.normalW();
  const double nd = n.dot(d);
  if (!(nd < 0.0)) {
    return;  // parallel or seen from behind
  }
  const double r = n.dot(q.origin_W - o) / nd;
  if (!(r >= 0.0) || r > max_range_m || (best && r >= best->range_m)) {
    return;
  }
  const Vec3 p = o + r * d;
  const double s = q.axis_u_W.dot(p - q.origin_W);
  const double t = q.axis_v_W.dot(p - q.origin_W);
  if (s < 0.0 || t < 0.0 || s > q.size_u_m || t > q.size_v_m) {
    return;
  }
  best = RayHit{r, p, n, index};
}

Vec3 unitRay(const Vec3& origin_W, const Vec3& dir_W) {
  const double len = dir_W.norm();
  if (!(len > 0.0) || !origin_W.allFinite() || !dir_W.allFinite()) {
    throw Error("Scene::intersect: the ray needs a finite origin and a non-zero direction");
  }
  return dir_W / len;
}

}  // namespace

std::optional<RayHit> Scene::intersect(const Vec3& origin_W, const Vec3& dir_W,
                                       double max_range_m) const {
  const Vec3 d = unitRay(origin_W, dir_W);
  std::optional<RayHit> best;
  for (size_t i = 0; i < quads_.size(); ++i) {
    testQuad(quads_[i], static_cast<int>(i), origin_W, d, max_range_m, best);
  }
  return best;
}

ViewRayIndex::ViewRayIndex(const Scene& scene, const Vec3& origin_W, const Quat& q_W_C,
                           const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, int cells_x,
                           int cells_y, double near_m)
    : scene_(scene),
      origin_W_(origin_W),
      R_C_W_(q_W_C.normalized().toRotationMatrix().transpose()),
      lo_(lo),
      hi_(hi),
      cells_x_(cells_x),
      cells_y_(cells_y) {
  if (!origin_W.allFinite() || !q_W_C.coeffs().allFinite() || !lo.allFinite() || !hi.allFinite() ||
      !(hi.x() > lo.x()) || !(hi.y() > lo.y()) || cells_x < 1 || cells_y < 1 || !(near_m > 0.0)) {
    throw Error(
        "ViewRayIndex: needs a finite origin and rotation, lo < hi, at least one cell and "
        "near_m > 0");
  }
  cell_w_ = (hi.x() - lo.x()) / cells_x;
  cell_h_ = (hi.y() - lo.y()) / cells_y;
  // |p| / z_C of any direction inside the grid: bounds how far a point with z_C < near_m can be.
  const double k = std::sqrt(1.0 + std::max(lo.x() * lo.x(), hi.x() * hi.x()) +
                             std::max(lo.y() * lo.y(), hi.y() * hi.y()));
  constexpr double kMargin = 1e-7;  // normalised units (~4e-5 px at f = 370 px): rounding
  const size_t num_cells = static_cast<size_t>(cells_x) * static_cast<size_t>(cells_y);
  // Cell ranges per rectangle (x0, x1, y0, y1), then the cells' lists in compressed rows.
  struct Span {
    int quad, x0, x1, y0, y1;
  };
  std::vector<Span> spans;
  const auto cellX = [&](double x) {
    return std::clamp(static_cast<int>(std::floor((x - lo_.x()) / cell_w_)), 0, cells_x_ - 1);
  };
  const auto cellY = [&](double y) {
    return std::clamp(static_cast<int>(std::floor((y - lo_.y()) / cell_h_)), 0, cells_y_ - 1);
  };
  const auto& quads = scene.quads();
  reaches_grid_.assign(quads.size(), 0);
  facing_.reserve(quads.size());
  spans.reserve(quads.size());
  for (size_t i = 0; i < quads.size(); ++i) {
    const Quad& q = quads[i];
    // Seen from behind (or edge-on beyond the plane): Scene::intersect's range n.(o_q - o) / nd
    // is negative for every ray it does not reject already for nd >= 0.
    if (q.normalW().dot(q.origin_W - origin_W) > 0.0) {
      continue;
    }
    const int index = static_cast<int>(i);
    facing_.push_back(index);
    // Within near_m * k of the origin, hits may have z_C < near_m: such a rectangle goes in
    // every cell.
    const Vec3 rel = origin_W - q.origin_W;
    const double s = std::clamp(q.axis_u_W.dot(rel), 0.0, q.size_u_m);
    const double t = std::clamp(q.axis_v_W.dot(rel), 0.0, q.size_v_m);
    if ((q.pointW(s, t) - origin_W).norm() <= near_m * k * (1.0 + 1e-6) + 1e-9) {
      spans.push_back({index, 0, cells_x_ - 1, 0, cells_y_ - 1});
      reaches_grid_[i] = 1;
      continue;
    }
    // Every hit has z_C >= near_m: it lies in the rectangle clipped at z_C = near_m, whose
    // projection is inside the projected vertices' bounding box.
    const Vec3 corners[4] = {R_C_W_ * (q.origin_W - origin_W),
                             R_C_W_ * (q.pointW(q.size_u_m, 0.0) - origin_W),
                             R_C_W_ * (q.pointW(q.size_u_m, q.size_v_m) - origin_W),
                             R_C_W_ * (q.pointW(0.0, q.size_v_m) - origin_W)};
    double bx0 = std::numeric_limits<double>::max(), by0 = bx0;
    double bx1 = -std::numeric_limits<double>::max(), by1 = bx1;
    bool any = false;
    const auto add = [&](const Vec3& p) {
      bx0 = std::min(bx0, p.x() / p.z());
      bx1 = std::max(bx1, p.x() / p.z());
      by0 = std::min(by0, p.y() / p.z());
      by1 = std::max(by1, p.y() / p.z());
      any = true;
    };
    for (int c = 0; c < 4; ++c) {
      const Vec3& a = corners[c];
      const Vec3& b = corners[(c + 1) % 4];
      const bool a_in = a.z() >= near_m, b_in = b.z() >= near_m;
      if (a_in) add(a);
      if (a_in != b_in) add(a + (near_m - a.z()) / (b.z() - a.z()) * (b - a));
    }
    if (!any) {
      continue;  // wholly nearer than near_m along z_C: only rays outside the grid reach it
    }
    bx0 -= kMargin + kMargin * std::abs(bx0);
    by0 -= kMargin + kMargin * std::abs(by0);
    bx1 += kMargin + kMargin * std::abs(bx1);
    by1 += kMargin + kMargin * std::abs(by1);
    if (bx1 < lo_.x() || bx0 > hi_.x() || by1 < lo_.y() || by0 > hi_.y()) {
      continue;
    }
    reaches_grid_[i] = 1;
    spans.push_back({index, cellX(bx0), cellX(bx1), cellY(by0), cellY(by1)});
  }
  cell_begin_.assign(num_cells + 1, 0);
  for (const Span& sp : spans) {
    for (int cy = sp.y0; cy <= sp.y1; ++cy) {
      for (int cx = sp.x0; cx <= sp.x1; ++cx)
        ++cell_begin_[static_cast<size_t>(cy * cells_x_ + cx) + 1];
    }
  }
  for (size_t c = 0; c < num_cells; ++c) cell_begin_[c + 1] += cell_begin_[c];
  cell_quads_.resize(static_cast<size_t>(cell_begin_[num_cells]));
  std::vector<int> fill(cell_begin_.begin(), cell_begin_.end() - 1);
  for (const Span& sp : spans) {  // ascending quad order, so each cell's list is sorted
    for (int cy = sp.y0; cy <= sp.y1; ++cy) {
      for (int cx = sp.x0; cx <= sp.x1; ++cx) {
        cell_quads_[static_cast<size_t>(fill[static_cast<size_t>(cy * cells_x_ + cx)]++)] = sp.quad;
      }
    }
  }
}

double ViewRayIndex::meanQuadsPerCell() const {
  return static_cast<double>(cell_quads_.size()) / static_cast<double>(cells_x_ * cells_y_);
}

std::optional<RayHit> ViewRayIndex::intersect(const Vec3& dir_W, double max_range_m) const {
  const Vec3 d = unitRay(origin_W_, dir_W);
  const auto& quads = scene_.quads();
  std::optional<RayHit> best;
  const Vec3 d_C = R_C_W_ * d;
  if (d_C.z() > 0.0) {
    const double x = d_C.x() / d_C.z(), y = d_C.y() / d_C.z();
    if (x >= lo_.x() && x <= hi_.x() && y >= lo_.y() && y <= hi_.y()) {
      const int cx =
          std::clamp(static_cast<int>(std::floor((x - lo_.x()) / cell_w_)), 0, cells_x_ - 1);
      const int cy =
          std::clamp(static_cast<int>(std::floor((y - lo_.y()) / cell_h_)), 0, cells_y_ - 1);
      const size_t c = static_cast<size_t>(cy * cells_x_ + cx);
      for (int k = cell_begin_[c]; k < cell_begin_[c + 1]; ++k) {
        const int i = cell_quads_[static_cast<size_t>(k)];
        testQuad(quads[static_cast<size_t>(i)], i, origin_W_, d, max_range_m, best);
      }
      return best;
    }
  }
  for (int i : facing_) testQuad(quads[static_cast<size_t>(i)], i, origin_W_, d, max_range_m, best);
  return best;
}

void Scene::pruneHiddenLandmarks() {
  std::vector<Landmark> kept;
  kept.reserve(landmarks_.size());
  for (const auto& l : landmarks_) {
    bool hidden = false;
    for (const auto& b : boxes_) {
      // A landmark on a box's own face lies exactly on its boundary: keep it.
      const Vec3 p = b.T_W_box.inverse() * l.p_W;
      const Vec3 gap = b.half_extents_m - p.cwiseAbs();
      if (gap.minCoeff() > 1e-9 ||
          (std::abs(p.z() + b.half_extents_m.z()) < 1e-9 &&
           (b.half_extents_m.head<2>() - p.head<2>().cwiseAbs()).minCoeff() > -1e-9)) {
        // Strictly inside, or on the bottom face (resting on the floor, never seen).
        hidden = true;
        break;
      }
    }
    for (size_t i = 0; !hidden && i < quads_.size(); ++i) {
      const Quad& q = quads_[i];
      if (!q.decal) {
        continue;
      }
      const Vec3 rel = l.p_W - q.origin_W;
      const double h = q.normalW().dot(rel);
      const double s = q.axis_u_W.dot(rel);
      const double t = q.axis_v_W.dot(rel);
      if (h < 0.0 && h > -2.0 * kDecalOffsetM && s >= 0.0 && t >= 0.0 && s <= q.size_u_m &&
          t <= q.size_v_m) {
        hidden = true;
      }
    }
    if (!hidden) {
      kept.push_back(l);
    }
  }
  for (size_t i = 0; i < kept.size(); ++i) {
    kept[i].id = i;
  }
  landmarks_ = std::move(kept);
}

namespace {

struct Footprint {
  Eigen::Vector2d lo;
  Eigen::Vector2d hi;
  bool overlaps(const Footprint& o, double gap) const {
    return !(hi.x() + gap <= o.lo.x() || o.hi.x() + gap <= lo.x() || hi.y() + gap <= o.lo.y() ||
             o.hi.y() + gap <= lo.y());
  }
};

}  // namespace

Scene makeIndoorRoom(const SceneOptions& o) {
  if (!((o.room_max_W - o.room_min_W).minCoeff() > 0.5)) {
    throw Error("makeIndoorRoom: the room must be larger than 0.5 m on every axis");
  }
  if (o.num_boxes < 0) {
    throw Error("makeIndoorRoom: num_boxes must be >= 0");
  }
  std::mt19937 rng(o.seed);
  Scene scene;
  scene.addRoom(o.room_min_W, o.room_max_W, o.texels_per_m, o.wall_mosaic, rng);
  const double floor_z = o.room_min_W.z();

  // Regions boxes avoid: the flight area, the pad and the road.
  std::vector<Footprint> keep_clear;
  for (const auto& [lo_W, hi_W] : o.keep_clear_W) {
    if (!(hi_W - lo_W).allFinite() || (hi_W - lo_W).minCoeff() < 0.0) {
      throw Error("makeIndoorRoom: a keep-clear region needs finite corners with min <= max");
    }
    keep_clear.push_back({lo_W, hi_W});
  }

  if (o.landing_pad) {
    const LandingPadPattern pattern = defaultLandingPad();
    const TexturedSurface pad = makeLandingPad(pattern, o.texels_per_m);
    const Mat3 R = Eigen::AngleAxisd(o.landing_pad_yaw_rad, Vec3::UnitZ()).toRotationMatrix();
    const Vec3 centre(o.landing_pad_centre_W.x(), o.landing_pad_centre_W.y(),
                      floor_z + kDecalOffsetM);
    const Vec3 half(0.5 * pattern.size_u_m, 0.5 * pattern.size_v_m, 0.0);
    const SE3 T_W_pad(R, centre);
    scene.addSurface(T_W_pad * SE3(Mat3::Identity(), -half), pad, true, true);
    LandingPadInfo info;
    info.T_W_pad = T_W_pad;
    for (size_t i = 0; i < pattern.circle_centres_m.size(); ++i) {
      const Eigen::Vector2d& c = pattern.circle_centres_m[i];
      info.circle_centres_W.push_back(T_W_pad * (Vec3(c.x(), c.y(), 0.0) - half));
      info.circle_radii_m.push_back(pattern.circle_radii_m[i]);
    }
    scene.setLandingPad(info);
    const double r = 0.5 * Eigen::Vector2d(pattern.size_u_m, pattern.size_v_m).norm();
    keep_clear.push_back({o.landing_pad_centre_W - Eigen::Vector2d::Constant(r),
                          o.landing_pad_centre_W + Eigen::Vector2d::Constant(r)});
  }

  if (o.road) {
    const TexturedSurface road = makeRoad(o.road_pattern, o.texels_per_m);
    const SE3 T_W_road(Quat::Identity(),
                       Vec3(o.road_origin_W.x(), o.road_origin_W.y(), floor_z + kDecalOffsetM));
    scene.addSurface(T_W_road, road, true, false);
    scene.setRoad(RoadInfo{T_W_road, o.road_pattern});
    keep_clear.push_back(
        {o.road_origin_W,
         o.road_origin_W + Eigen::Vector2d(o.road_pattern.width_m, o.road_pattern.length_m)});
  }

  // Boxes placed by hand: inside the room, resting on the floor; random boxes avoid them.
  std::vector<Footprint> placed;
  for (const FixedBox& f : o.fixed_boxes) {
    const Vec3 h = 0.5 * f.size_m;
    if (!(h.minCoeff() > 0.0) || !h.allFinite() || !f.centre_W.allFinite() ||
        !std::isfinite(f.yaw_rad)) {
      throw Error("makeIndoorRoom: box '" + f.name +
                  "' needs a positive, finite size and a finite "
                  "centre and yaw");
    }
    const double r = h.head<2>().norm();
    const Footprint fp{f.centre_W - Eigen::Vector2d::Constant(r),
                       f.centre_W + Eigen::Vector2d::Constant(r)};
    // The rotated footprint's corners and the top must lie inside the room.
    const Mat3 R = Eigen::AngleAxisd(f.yaw_rad, Vec3::UnitZ()).toRotationMatrix();
    for (int sx = -1; sx <= 1; sx += 2) {
      for (int sy = -1; sy <= 1; sy += 2) {
        const Vec3 c = R * Vec3(sx * h.x(), sy * h.y(), 0.0);
        const Eigen::Vector2d p = f.centre_W + c.head<2>();
        if ((p - o.room_min_W.head<2>()).minCoeff() < 0.0 ||
            (o.room_max_W.head<2>() - p).minCoeff() < 0.0) {
          throw Error("makeIndoorRoom: box '" + f.name + "' does not fit inside the room");
        }
      }
    }
    if (floor_z + f.size_m.z() > o.room_max_W.z() + 1e-9) {
      throw Error("makeIndoorRoom: box '" + f.name + "' is taller than the room");
    }
    placed.push_back(fp);
    SceneBox box;
    box.name = f.name;
    box.T_W_box = SE3(Quat(Eigen::AngleAxisd(f.yaw_rad, Vec3::UnitZ())),
                      Vec3(f.centre_W.x(), f.centre_W.y(), floor_z + h.z()));
    box.half_extents_m = h;
    scene.addBox(box, o.texels_per_m, o.box_mosaic, rng);
  }

  // Random boxes: rejection sampling inside the room, clear of the walls, the regions above and
  // each other (footprints by their bounding squares, so any yaw is safe).
  if (!(o.box_half_width_m.x() > 0.0) || !(o.box_half_width_m.y() >= o.box_half_width_m.x()) ||
      !(o.box_height_m.x() > 0.0) || !(o.box_height_m.y() >= o.box_height_m.x()) ||
      !o.box_half_width_m.allFinite() || !o.box_height_m.allFinite()) {
    throw Error("makeIndoorRoom: box sizes need 0 < min <= max");
  }
  std::uniform_real_distribution<double> half_xy(o.box_half_width_m.x(), o.box_half_width_m.y());
  std::uniform_real_distribution<double> height(o.box_height_m.x(), o.box_height_m.y());
  const double kPi = std::acos(-1.0);
  std::uniform_real_distribution<double> yaw(-kPi, kPi);
  std::uniform_real_distribution<double> ux(o.room_min_W.x(), o.room_max_W.x());
  std::uniform_real_distribution<double> uy(o.room_min_W.y(), o.room_max_W.y());
  const size_t fixed = placed.size();
  int attempts = 0;
  while (static_cast<int>(placed.size() - fixed) < o.num_boxes) {
    if (++attempts > 10000) {
      throw Error("makeIndoorRoom: could not place " + std::to_string(o.num_boxes) +
                  " boxes; use fewer boxes, a larger room or a smaller keep-clear region");
    }
    const Vec3 h(half_xy(rng), half_xy(rng),
                 0.5 * std::min(height(rng), o.room_max_W.z() - floor_z - 0.2));
    const double a = yaw(rng);
    const Eigen::Vector2d c(ux(rng), uy(rng));
    const double r = h.head<2>().norm();
    const Footprint fp{c - Eigen::Vector2d::Constant(r), c + Eigen::Vector2d::Constant(r)};
    const bool in_room = (fp.lo - o.room_min_W.head<2>()).minCoeff() >= o.box_wall_gap_m &&
                         (o.room_max_W.head<2>() - fp.hi).minCoeff() >= o.box_wall_gap_m;
    if (!in_room || !(h.z() > 0.05)) {
      continue;
    }
    bool clash = false;
    for (const auto& k : keep_clear) {
      clash = clash || fp.overlaps(k, 0.0);
    }
    for (const auto& p : placed) {
      clash = clash || fp.overlaps(p, 0.1);
    }
    if (clash) {
      continue;
    }
    placed.push_back(fp);
    SceneBox box;
    box.name = "box" + std::to_string(placed.size() - fixed - 1);
    box.T_W_box =
        SE3(Quat(Eigen::AngleAxisd(a, Vec3::UnitZ())), Vec3(c.x(), c.y(), floor_z + h.z()));
    box.half_extents_m = h;
    scene.addBox(box, o.texels_per_m, o.box_mosaic, rng);
  }

  // Posters: centred on the walls at 1.6 m, slightly in front of them.
  const Vec3& lo = o.room_min_W;
  const Vec3& hi = o.room_max_W;
  const Vec3 mid = 0.5 * (lo + hi);
  const double z_centre = std::min(floor_z + 1.6, 0.5 * (floor_z + hi.z()) + 0.5);
  // For each wall: centre on the wall (W), u (right as seen from inside), v = +z.
  const std::array<std::pair<Vec3, Vec3>, 4> walls = {{
      {Vec3(hi.x() - kDecalOffsetM, mid.y(), z_centre), -Vec3::UnitY()},
      {Vec3(mid.x(), hi.y() - kDecalOffsetM, z_centre), Vec3::UnitX()},
      {Vec3(mid.x(), lo.y() + kDecalOffsetM, z_centre), -Vec3::UnitX()},
      {Vec3(lo.x() + kDecalOffsetM, mid.y(), z_centre), Vec3::UnitY()},
  }};
  for (size_t i = 0; i < o.poster_paths.size(); ++i) {
    const TexturedSurface poster = makePhotograph(o.poster_paths[i], 1.0);
    const auto& [centre, u] = walls[i % walls.size()];
    // Several posters on one wall go side by side.
    const double shift = 1.3 * static_cast<double>(i / walls.size());
    Mat3 R;
    R.col(0) = u;
    R.col(1) = Vec3::UnitZ();
    R.col(2) = u.cross(Vec3::UnitZ());
    const double wall_half_m = 0.5 * std::abs(u.dot(hi - lo));
    if (shift + 0.5 * poster.size_u_m > wall_half_m || z_centre + 0.5 * poster.size_v_m > hi.z() ||
        z_centre - 0.5 * poster.size_v_m < floor_z) {
      throw Error("makeIndoorRoom: poster " + std::to_string(i) + " ('" + o.poster_paths[i] +
                  "') does not fit on its wall; use fewer posters or a larger room");
    }
    const Vec3 origin =
        centre + (shift - 0.5 * poster.size_u_m) * u - 0.5 * poster.size_v_m * Vec3::UnitZ();
    scene.addSurface(SE3(R, origin), poster, true, true);
  }

  scene.pruneHiddenLandmarks();
  return scene;
}

}  // namespace quadvio::sim
