#include "quadvio/sim/feature_camera.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "quadvio/core/error.hpp"

namespace quadvio::sim {

FeatureCamera::FeatureCamera(const Scene& scene, const calib::StereoRig& rig,
                             const FeatureCameraOptions& o, std::uint64_t seed)
    : scene_(scene), rig_(rig), o_(o), rng_(seed) {
  const auto& lms = scene_.landmarks();
  constexpr size_t kRunSize = 32;
  for (size_t k = 0; k < lms.size(); ++k) {
    if (runs_.empty() || runs_.back().quad != lms[k].quad || lms[k].quad < 0 ||
        runs_.back().end - runs_.back().begin >= kRunSize) {
      runs_.push_back({k, k + 1, lms[k].quad, Vec3::Zero(), 0.0});
    } else {
      runs_.back().end = k + 1;
    }
  }
  for (Run& r : runs_) {
    Vec3 lo = lms[r.begin].p_W, hi = lo;
    for (size_t k = r.begin; k < r.end; ++k) {
      lo = lo.cwiseMin(lms[k].p_W);
      hi = hi.cwiseMax(lms[k].p_W);
    }
    r.centre_W = 0.5 * (lo + hi);
    double r2 = 0.0;
    for (size_t k = r.begin; k < r.end; ++k) {
      r2 = std::max(r2, (lms[k].p_W - r.centre_W).squaredNorm());
    }
    r.radius_m = std::sqrt(r2) * (1.0 + 1e-9) + 1e-9;  // rounding margin
  }
  age_.assign(lms.size(), 0);
  last_seen_.assign(lms.size(), -2);
  // The index's grid spans the bearings of the image border (exact for a distortion-free camera,
  // a 5 % margin otherwise); rays outside it stay correct, only slower.
  for (int c = 0; c < 2; ++c) {
    const calib::PinholeRadtan& cam = c == 0 ? rig_.cam0 : rig_.cam1;
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::max());
    Eigen::Vector2d hi = -lo;
    const auto add = [&](double u, double v) {
      if (const auto b = cam.unproject(Eigen::Vector2d(u, v))) {
        lo = lo.cwiseMin(b->head<2>() / b->z());
        hi = hi.cwiseMax(b->head<2>() / b->z());
      }
    };
    const double w = cam.width - 0.5, h = cam.height - 0.5;
    for (int k = 0; k <= 64; ++k) {
      const double f = k / 64.0;
      add(-0.5 + f * (w + 0.5), -0.5);
      add(-0.5 + f * (w + 0.5), h);
      add(-0.5, -0.5 + f * (h + 0.5));
      add(w, -0.5 + f * (h + 0.5));
    }
    if (!(hi.x() > lo.x() && hi.y() > lo.y())) {
      throw Error("FeatureCamera: cannot unproject the border of camera " + std::to_string(c));
    }
    const Eigen::Vector2d margin = 0.05 * (hi - lo);
    view_lo_[c] = lo - margin;
    view_hi_[c] = hi + margin;
    linear_[c] = cam.k1 == 0.0 && cam.k2 == 0.0 && cam.p1 == 0.0 && cam.p2 == 0.0 && cam.k3 == 0.0;
    side_normal_[c][0] = Vec3(1.0, 0.0, -view_lo_[c].x()).normalized();
    side_normal_[c][1] = Vec3(-1.0, 0.0, view_hi_[c].x()).normalized();
    side_normal_[c][2] = Vec3(0.0, 1.0, -view_lo_[c].y()).normalized();
    side_normal_[c][3] = Vec3(0.0, -1.0, view_hi_[c].y()).normalized();
  }
}

FeatureCamera::View FeatureCamera::makeView(const SE3& T_W_C, int c, bool with_rays) const {
  View v;
  const SE3 T_C_W = T_W_C.inverse();
  v.R_C_W = T_C_W.rotationMatrix();
  v.t_C_W = T_C_W.translation();
  v.p_W_C = T_W_C.translation();
  v.cam = c == 0 ? &rig_.cam0 : &rig_.cam1;
  v.index = c;
  if (with_rays && o_.use_ray_index) {
    v.rays.emplace(scene_, T_W_C.translation(), T_W_C.quaternion(), view_lo_[c], view_hi_[c]);
  }
  return v;
}

bool FeatureCamera::inView(const Vec3& p_W, const View& v, Eigen::Vector2d* px) const {
  const Vec3 p_C = v.R_C_W * p_W + v.t_C_W;
  if (p_C.z() < 0.05 || p_C.squaredNorm() > o_.max_range_m * o_.max_range_m) return false;
  if (linear_[v.index]) {
    // Without distortion a pixel inside the image has its normalised coordinates inside the
    // image's bounds (which carry a 5 % margin): outside them, no need to project.
    const double x = p_C.x() / p_C.z(), y = p_C.y() / p_C.z();
    const Eigen::Vector2d& lo = view_lo_[v.index];
    const Eigen::Vector2d& hi = view_hi_[v.index];
    if (x < lo.x() || x > hi.x() || y < lo.y() || y > hi.y()) return false;
  }
  *px = v.cam->project(p_C);
  return v.cam->inImage(*px, o_.border_px);
}

bool FeatureCamera::unoccluded(const Vec3& p_W, const View& v) const {
  // The first surface along the ray must be the landmark's own.
  const Vec3 d = p_W - v.p_W_C;
  const double dist = d.norm();
  const auto hit = v.rays ? v.rays->intersect(d / dist, dist + 1.0)
                          : scene_.intersect(v.p_W_C, d / dist, dist + 1.0);
  return hit && hit->range_m > dist - 1e-3;
}

bool FeatureCamera::visible(const Vec3& p_W, const View& v, Eigen::Vector2d* px) const {
  return inView(p_W, v, px) && unoccluded(p_W, v);
}

bool FeatureCamera::project(const TrueState& s, const Landmark& l, Eigen::Vector2d* left,
                            Eigen::Vector2d* right) const {
  const SE3 T_W_C0 = s.T_W_B * rig_.T_B_C0;
  const SE3 T_W_C1 = T_W_C0 * rig_.T_C0_C1;
  // Brute-force rays: the reference for tests.
  if (!visible(l.p_W, makeView(T_W_C0, 0, false), left)) return false;
  if (!visible(l.p_W, makeView(T_W_C1, 1, false), right)) *right = Eigen::Vector2d::Constant(-1.0);
  return true;
}

FrameTracks FeatureCamera::observe(const TrueState& s) {
  FrameTracks out;
  out.t_ns = s.t_ns;
  std::normal_distribution<double> n(0.0, 1.0);
  const SE3 T_W_C0 = s.T_W_B * rig_.T_B_C0;
  const SE3 T_W_C1 = T_W_C0 * rig_.T_C0_C1;
  // Every visible landmark, bucketed on a grid over the left image so that the kept ones cover
  // the view the way a quadrant detector's do (taking them in id order would fill the budget with
  // one surface).
  constexpr int kCols = 8, kRows = 6;
  std::vector<std::vector<std::pair<const Landmark*, Eigen::Vector2d>>> cells(kCols * kRows);
  const View view0 = makeView(T_W_C0, 0, true);
  const View view1 = makeView(T_W_C1, 1, true);
  const auto& lms = scene_.landmarks();
  for (const Run& run : runs_) {
    // A surface that faces away or projects outside the view: none of its landmarks is seen
    // (from behind, a surface is not drawn either). With use_ray_index off, no culling.
    if (view0.rays) {  // with use_ray_index off: no culling (the reference)
      if (run.quad >= 0 && !view0.rays->reachesGrid(run.quad)) continue;
      // Every landmark of the run nearer than inView's 5 cm, or outside a side plane of the view
      // (so outside the bounds inView tests first): none can be in view.
      const Vec3 c_C = view0.R_C_W * run.centre_W + view0.t_C_W;
      if (c_C.z() + run.radius_m < 0.05) continue;
      if (linear_[0] && (side_normal_[0][0].dot(c_C) < -run.radius_m ||
                         side_normal_[0][1].dot(c_C) < -run.radius_m ||
                         side_normal_[0][2].dot(c_C) < -run.radius_m ||
                         side_normal_[0][3].dot(c_C) < -run.radius_m)) {
        continue;
      }
    }
    for (size_t k = run.begin; k < run.end; ++k) {
      const Landmark& l = lms[k];
      Eigen::Vector2d left;
      if (!inView(l.p_W, view0, &left)) continue;  // occlusion tested when picked
      const int cx = std::clamp(static_cast<int>(left.x() * kCols / rig_.cam0.width), 0, kCols - 1);
      const int cy =
          std::clamp(static_cast<int>(left.y() * kRows / rig_.cam0.height), 0, kRows - 1);
      cells[static_cast<size_t>(cy * kCols + cx)].push_back({&l, left});
    }
  }
  std::vector<std::pair<const Landmark*, Eigen::Vector2d>> chosen;
  std::vector<size_t> next(cells.size(), 0);
  while (static_cast<int>(chosen.size()) < o_.max_features) {
    bool any = false;
    for (size_t k = 0; k < cells.size() && static_cast<int>(chosen.size()) < o_.max_features; ++k) {
      // The cell's next unoccluded candidate, in id order.
      while (next[k] < cells[k].size()) {
        const auto& cand = cells[k][next[k]++];
        if (unoccluded(cand.first->p_W, view0)) {
          chosen.push_back(cand);
          any = true;
          break;
        }
      }
    }
    if (!any) break;
  }
  std::sort(chosen.begin(), chosen.end(),
            [](const auto& a, const auto& b) { return a.first->id < b.first->id; });
  out.features.reserve(chosen.size());
  for (const auto& [l, left] : chosen) {
    FeatureTrack f;
    f.id = l->id;
    const double a = n(rng_), b = n(rng_), c = n(rng_), d = n(rng_);  // fixed draw order
    f.left_px = left + o_.pixel_noise_px * Eigen::Vector2d(a, b);
    Eigen::Vector2d right;
    if (visible(l->p_W, view1, &right)) {
      f.right_px = right + o_.pixel_noise_px * Eigen::Vector2d(c, d);
    }
    const size_t k = static_cast<size_t>(l - lms.data());
    f.age = last_seen_[k] == frame_ - 1 ? age_[k] + 1 : 0;
    age_[k] = f.age;
    last_seen_[k] = frame_;
    out.features.push_back(f);
  }
  ++frame_;
  return out;
}

}  // namespace quadvio::sim
