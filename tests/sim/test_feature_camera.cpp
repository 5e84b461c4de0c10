#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "book_cameras.hpp"
#include "quadvio/calib/rig_io.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/sim/feature_camera.hpp"
#include "test_util.hpp"

using namespace quadvio;
using namespace quadvio::sim;

namespace {

calib::StereoRig bookRig() {
  return test::loadBookRig();
}

TrueState hoverAt(const Vec3& p, double yaw) {
  TrueState s;
  s.T_W_B = SE3(expSO3(Vec3(0, 0, yaw)), p);
  return s;
}

}  // namespace

TEST(FeatureCamera, ProjectsVisibleLandmarksIntoBothCameras) {
  const Scene scene = makeIndoorRoom(SceneOptions{});
  const calib::StereoRig rig = bookRig();
  FeatureCameraOptions o;
  o.pixel_noise_px = 0.0;
  FeatureCamera cam(scene, rig, o, 1);
  const TrueState s = hoverAt(Vec3(0, 0, 1.5), 0.0);
  const FrameTracks t = cam.observe(s);
  ASSERT_GT(t.features.size(), 100u) << "the book's rig should see the far wall";
  int stereo = 0;
  for (const FeatureTrack& f : t.features) {
    EXPECT_TRUE(rig.cam0.inImage(f.left_px));
    EXPECT_EQ(f.age, 0);
    if (!f.right_px) continue;
    ++stereo;
    // Noise-free: the pair triangulates back onto the landmark.
    const Landmark* l = nullptr;
    for (const auto& m : scene.landmarks())
      if (m.id == f.id) l = &m;
    ASSERT_NE(l, nullptr);
    const SE3 T_W_C0 = s.T_W_B * rig.T_B_C0;
    const Vec3 p_C0 = T_W_C0.inverse() * l->p_W;
    EXPECT_LT((rig.cam0.project(p_C0) - f.left_px).norm(), 1e-9);
    // Right pixel lies on the epipolar line of the left one (rectified-free check): the ray
    // through the right pixel passes through the landmark.
    const Vec3 p_C1 = rig.T_C0_C1.inverse() * p_C0;
    EXPECT_LT((rig.cam1.project(p_C1) - *f.right_px).norm(), 1e-9);
  }
  EXPECT_GT(stereo, 50);
  // Ages count consecutive sightings.
  const FrameTracks t2 = cam.observe(s);
  for (const FeatureTrack& f : t2.features) EXPECT_EQ(f.age, 1);
}

TEST(FeatureCamera, OccludedAndBehindLandmarksAreNotSeen) {
  const Scene scene = makeIndoorRoom(SceneOptions{});
  const calib::StereoRig rig = bookRig();
  FeatureCameraOptions o;
  o.pixel_noise_px = 0.0;
  o.max_features = 100000;
  FeatureCamera cam(scene, rig, o, 1);
  const TrueState s = hoverAt(Vec3(0, 0, 1.5), 0.3);
  const FrameTracks t = cam.observe(s);
  const SE3 T_W_C0 = s.T_W_B * rig.T_B_C0;
  for (const FeatureTrack& f : t.features) {
    for (const auto& m : scene.landmarks()) {
      if (m.id != f.id) continue;
      const Vec3 p_C0 = T_W_C0.inverse() * m.p_W;
      EXPECT_GT(p_C0.z(), 0.0);
      // Nothing in between: the scene's first hit along the ray is the landmark itself.
      const Vec3 d = m.p_W - T_W_C0.translation();
      const auto hit = scene.intersect(T_W_C0.translation(), d.normalized(), d.norm() + 1);
      ASSERT_TRUE(hit.has_value());
      EXPECT_NEAR(hit->range_m, d.norm(), 1e-3);
    }
  }
  // Some landmarks in the field of view are hidden (boxes, other walls): fewer seen than in view.
  int in_view = 0;
  for (const auto& m : scene.landmarks()) {
    const Vec3 p = T_W_C0.inverse() * m.p_W;
    if (p.z() > 0.05 && rig.cam0.inImage(rig.cam0.project(p), 2.0)) ++in_view;
  }
  EXPECT_LE(static_cast<int>(t.features.size()), in_view);
}

TEST(FeatureCamera, NoiseHasTheConfiguredSigmaAndIsSeeded) {
  const Scene scene = makeIndoorRoom(SceneOptions{});
  const calib::StereoRig rig = bookRig();
  FeatureCameraOptions o;
  o.pixel_noise_px = 0.5;
  FeatureCamera a(scene, rig, o, 3), b(scene, rig, o, 3);
  FeatureCameraOptions exact = o;
  exact.pixel_noise_px = 0.0;
  FeatureCamera ref(scene, rig, exact, 3);
  double sq = 0;
  int n = 0;
  const TrueState s = hoverAt(Vec3(0.2, -0.5, 1.2), -0.2);
  for (int k = 0; k < 20; ++k) {
    const FrameTracks ta = a.observe(s), tb = b.observe(s), tr = ref.observe(s);
    ASSERT_EQ(ta.features.size(), tr.features.size());
    for (size_t i = 0; i < ta.features.size(); ++i) {
      EXPECT_EQ(ta.features[i].left_px, tb.features[i].left_px);
      sq += (ta.features[i].left_px - tr.features[i].left_px).squaredNorm();
      n += 2;
    }
  }
  EXPECT_NEAR(std::sqrt(sq / n), 0.5, 0.02);
}

TEST(ViewRayIndex, SameHitsAsSceneIntersectBitForBit) {
  // Rays from many viewpoints (some a few millimetres from a surface, so the near-origin path
  // is used), inside and outside the grid, forward and backward: the index must give exactly
  // Scene::intersect's answer.
  const Scene scene = makeIndoorRoom(SceneOptions{});
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> ux(-2.9, 4.9), uy(-4.4, 1.4), uz(0.05, 2.95);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), unit(-1.0, 1.0);
  const Eigen::Vector2d lo(-0.5, -0.4), hi(0.55, 0.35);  // about the book camera's view
  int rays = 0, hits = 0, in_grid = 0;
  double quads_per_cell = 0.0, facing = 0.0;
  int views = 0;
  for (int view = 0; view < 200; ++view) {
    Vec3 origin(ux(rng), uy(rng), uz(rng));
    if (view % 10 == 0) {
      // 3 mm in front of a box face.
      const SceneBox& b = scene.boxes()[static_cast<size_t>(view / 10) % scene.boxes().size()];
      origin = b.T_W_box * Vec3(b.half_extents_m.x() + 0.003, 0.0, 0.0);
    }
    const Quat q_W_C(expSO3(Vec3(angle(rng), angle(rng), angle(rng))));
    const ViewRayIndex index(scene, origin, q_W_C, lo, hi);
    quads_per_cell += index.meanQuadsPerCell();
    facing += index.facingQuads();
    ++views;
    for (int k = 0; k < 200; ++k) {
      Vec3 d_C(0.7 * unit(rng), 0.5 * unit(rng), 1.0);              // mostly in the grid
      if (k % 4 == 3) d_C = Vec3(unit(rng), unit(rng), unit(rng));  // any direction
      if (d_C.x() >= lo.x() && d_C.x() <= hi.x() && d_C.y() >= lo.y() && d_C.y() <= hi.y() &&
          d_C.z() == 1.0) {
        ++in_grid;
      }
      const Vec3 dir_W = q_W_C * d_C;
      const double max_range = k % 5 == 0 ? 1.0 : 1e9;
      const auto a = scene.intersect(origin, dir_W, max_range);
      const auto b = index.intersect(dir_W, max_range);
      ++rays;
      ASSERT_EQ(a.has_value(), b.has_value()) << "view " << view << " ray " << k;
      if (!a) continue;
      ++hits;
      EXPECT_EQ(a->quad, b->quad);
      EXPECT_EQ(a->range_m, b->range_m);
      EXPECT_EQ(a->p_W, b->p_W);
      EXPECT_EQ(a->normal_W, b->normal_W);
    }
  }
  std::printf(
      "[ figures  ] %d rays (%d in the grid), %d hits: identical; %.1f of %zu rectangles face "
      "a viewpoint, %.1f per grid cell\n",
      rays, in_grid, hits, facing / views, scene.quads().size(), quads_per_cell / views);
  EXPECT_GT(hits, rays / 2);
  EXPECT_GT(in_grid, rays / 4);
  EXPECT_LT(quads_per_cell / views, facing / views);  // the grid prunes
  EXPECT_THROW(ViewRayIndex(scene, Vec3::Zero(), Quat::Identity(), hi, lo), Error);
  EXPECT_THROW(ViewRayIndex(scene, Vec3::Zero(), Quat::Identity(), lo, hi).intersect(Vec3::Zero()),
               Error);
}

TEST(FeatureCamera, RayIndexGivesTheSameTracksAsBruteForce) {
  const Scene scene = makeIndoorRoom(SceneOptions{});
  const calib::StereoRig rig = bookRig();
  FeatureCameraOptions o;
  FeatureCameraOptions brute = o;
  brute.use_ray_index = false;
  FeatureCamera fast(scene, rig, o, 11), slow(scene, rig, brute, 11);
  size_t total = 0;
  for (int k = 0; k < 40; ++k) {
    const double t = 0.25 * k;
    TrueState s;
    s.t_ns = fromSeconds(t);
    s.T_W_B = SE3(expSO3(Vec3(0.1 * std::sin(t), 0.08 * std::cos(1.3 * t), 0.7 * t)),
                  Vec3(1.2 * std::sin(0.5 * t), -1.5 + 1.5 * std::cos(0.4 * t),
                       0.3 + 1.0 * (1 + std::sin(0.9 * t))));
    const FrameTracks a = fast.observe(s), b = slow.observe(s);
    ASSERT_EQ(a.features.size(), b.features.size()) << "frame " << k;
    for (size_t i = 0; i < a.features.size(); ++i) {
      EXPECT_EQ(a.features[i].id, b.features[i].id);
      EXPECT_EQ(a.features[i].left_px, b.features[i].left_px);
      EXPECT_EQ(a.features[i].right_px.has_value(), b.features[i].right_px.has_value());
      if (a.features[i].right_px && b.features[i].right_px) {
        EXPECT_EQ(*a.features[i].right_px, *b.features[i].right_px);
      }
      EXPECT_EQ(a.features[i].age, b.features[i].age);
    }
    total += a.features.size();
  }
  EXPECT_GT(total, 40u * 100u);
}
