// Scene: room and box geometry for the physics world, landmarks on strong image corners,
// ray casts, the landing pad and road, determinism and input checks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <set>

#include "book_cameras.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/sim/renderer.hpp"
#include "quadvio/sim/scenario.hpp"
#include "quadvio/sim/scene.hpp"
#include "test_util.hpp"

namespace quadvio::sim {
namespace {

calib::PinholeRadtan bookLeftCamera() {  // K_l (5.31), 376 x 240
  return test::bookStereoRig().cam0;
}

SE3 forwardCamera(const Vec3& p_W, double yaw_W = 0.0) {
  Mat3 R_W_C;
  R_W_C.col(0) = -Vec3::UnitY();
  R_W_C.col(1) = -Vec3::UnitZ();
  R_W_C.col(2) = Vec3::UnitX();
  return SE3(Eigen::AngleAxisd(yaw_W, Vec3::UnitZ()).toRotationMatrix() * R_W_C, p_W);
}

bool onQuad(const Quad& q, const Vec3& p_W, double tol) {
  const Vec3 rel = p_W - q.origin_W;
  const double s = q.axis_u_W.dot(rel), t = q.axis_v_W.dot(rel);
  return std::abs(q.normalW().dot(rel)) < tol && s >= -tol && t >= -tol && s <= q.size_u_m + tol &&
         t <= q.size_v_m + tol;
}

TEST(Scene, RoomAndBoxesGiveCollisionGeometry) {
  SceneOptions o;
  const Scene scene = makeIndoorRoom(o);
  ASSERT_EQ(static_cast<int>(scene.boxes().size()), o.num_boxes);
  EXPECT_EQ(scene.quads().size(), 6u + 5u * scene.boxes().size());
  ASSERT_TRUE(scene.roomBoundsW().has_value());
  EXPECT_TRUE(scene.roomBoundsW()->first.isApprox(o.room_min_W));
  const auto solids = scene.collisionBoxes(0.2);
  ASSERT_EQ(solids.size(), scene.boxes().size() + 6u);
  const auto floor = std::find_if(solids.begin(), solids.end(),
                                  [](const SceneBox& b) { return b.name == "floor"; });
  ASSERT_NE(floor, solids.end());
  EXPECT_NEAR(floor->T_W_box.translation().z() + floor->half_extents_m.z(), 0.0, 1e-12);
  for (size_t i = 0; i < scene.boxes().size(); ++i) {
    const SceneBox& b = scene.boxes()[i];
    const Vec3 c = b.T_W_box.translation();
    // Resting on the floor, inside the room, out of the flight area.
    EXPECT_NEAR(c.z() - b.half_extents_m.z(), 0.0, 1e-12);
    const double r = b.half_extents_m.head<2>().norm();
    EXPECT_GE(c.x() - r, o.room_min_W.x());
    EXPECT_LE(c.x() + r, o.room_max_W.x());
    EXPECT_GE(c.y() - r, o.room_min_W.y());
    EXPECT_LE(c.y() + r, o.room_max_W.y());
    const auto& [lo, hi] = o.keep_clear_W.front();
    const bool clear =
        c.x() + r <= lo.x() || c.x() - r >= hi.x() || c.y() + r <= lo.y() || c.y() - r >= hi.y();
    EXPECT_TRUE(clear) << b.name;
    for (size_t j = 0; j < i; ++j) {
      const SceneBox& a = scene.boxes()[j];
      const double gap =
          (a.T_W_box.translation() - c).head<2>().norm() - r - a.half_extents_m.head<2>().norm();
      EXPECT_GT(gap, -1e-9) << a.name << " overlaps " << b.name;
    }
  }
}

TEST(Scene, LandmarksLieOnVisibleTexturedSurfaces) {
  const Scene scene = makeIndoorRoom(SceneOptions{});
  const auto& lms = scene.landmarks();
  std::printf("default room: %zu landmarks, %zu rectangles, %zu textures\n", lms.size(),
              scene.quads().size(), scene.textures().size());
  ASSERT_GT(lms.size(), 2000u);
  for (size_t i = 0; i < lms.size(); ++i) {
    EXPECT_EQ(lms[i].id, i);
    const bool on_surface = std::any_of(scene.quads().begin(), scene.quads().end(),
                                        [&](const Quad& q) { return onQuad(q, lms[i].p_W, 1e-9); });
    ASSERT_TRUE(on_surface) << "landmark " << i;
    for (const SceneBox& b : scene.boxes()) {
      const Vec3 p = b.T_W_box.inverse() * lms[i].p_W;
      EXPECT_GT((p.cwiseAbs() - b.half_extents_m).maxCoeff(), -1e-9) << "inside " << b.name;
    }
  }
}

TEST(Scene, LandmarksAreWhereTheImageHasCorners) {
  const Scene scene = makeIndoorRoom(SceneOptions{});
  const calib::PinholeRadtan cam = bookLeftCamera();
  const Renderer renderer(scene, cam);
  const SE3 T_W_C = forwardCamera(Vec3(0.0, -1.0, 1.5), 0.3);
  const GrayImage img = renderer.render(T_W_C);
  const cv::Mat m(img.height, img.width, CV_8UC1, const_cast<std::uint8_t*>(img.pixels->data()));
  // Visible landmarks: in front, in the image, nothing closer along the ray.
  const SE3 T_C_W = T_W_C.inverse();
  std::vector<Eigen::Vector2d> projected;
  for (const Landmark& l : scene.landmarks()) {
    const Vec3 p_C = T_C_W * l.p_W;
    if (p_C.z() < 0.1) continue;
    const Eigen::Vector2d px = cam.project(p_C);
    if (!cam.inImage(px, 8.0)) continue;
    const Vec3 d = l.p_W - T_W_C.translation();
    const auto hit = scene.intersect(T_W_C.translation(), d);
    if (hit && hit->range_m < d.norm() - 1e-6) continue;
    projected.push_back(px);
  }
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(m, corners, 300, 0.01, 8.0);
  cv::cornerSubPix(m, corners, cv::Size(4, 4), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
  std::vector<double> dist;
  for (const auto& c : corners) {
    if (!cam.inImage(Eigen::Vector2d(c.x, c.y), 10.0)) continue;  // landmarks stop at 8 px
    double best = 1e9;
    for (const auto& p : projected) best = std::min(best, (p - Eigen::Vector2d(c.x, c.y)).norm());
    dist.push_back(best);
  }
  ASSERT_GT(dist.size(), 100u);
  std::sort(dist.begin(), dist.end());
  const double median = dist[dist.size() / 2];
  const double within_1px = static_cast<double>(std::count_if(dist.begin(), dist.end(),
                                                              [](double d) { return d < 1.0; })) /
                            dist.size();
  std::printf(
      "%zu visible landmarks, %zu Shi-Tomasi corners: median distance %.3f px, %.0f%% "
      "within 1 px of a landmark\n",
      projected.size(), dist.size(), median, 100.0 * within_1px);
  EXPECT_LT(median, 0.5);
  EXPECT_GT(within_1px, 0.7);
}

TEST(Scene, IntersectFindsFloorWallsAndBoxes) {
  const Scene scene = makeIndoorRoom(SceneOptions{});
  const auto down = scene.intersect(Vec3(0.0, 0.0, 1.5), Vec3(0.0, 0.0, -2.0));
  ASSERT_TRUE(down.has_value());
  EXPECT_NEAR(down->range_m, 1.5, 1e-12);
  EXPECT_TRUE(down->normal_W.isApprox(Vec3::UnitZ()));
  const auto ahead = scene.intersect(Vec3(0.0, 0.0, 2.9), Vec3::UnitX());  // above all boxes
  ASSERT_TRUE(ahead.has_value());
  EXPECT_NEAR(ahead->range_m, 5.0, 1e-12);
  EXPECT_FALSE(scene.intersect(Vec3(0.0, 0.0, 1.5), Vec3::UnitZ(), 1.0).has_value());
  // Straight down onto each box's top.
  for (const SceneBox& b : scene.boxes()) {
    const Vec3 c = b.T_W_box.translation();
    const auto hit = scene.intersect(Vec3(c.x(), c.y(), 2.95), -Vec3::UnitZ());
    ASSERT_TRUE(hit.has_value());
    EXPECT_NEAR(hit->p_W.z(), 2.0 * b.half_extents_m.z(), 1e-9) << b.name;
  }
  EXPECT_THROW(scene.intersect(Vec3::Zero(), Vec3::Zero()), Error);
}

TEST(Scene, SameSeedSameSceneOtherSeedOther) {
  SceneOptions o;
  o.seed = 11;
  const Scene a = makeIndoorRoom(o);
  const Scene b = makeIndoorRoom(o);
  o.seed = 12;
  const Scene c = makeIndoorRoom(o);
  ASSERT_EQ(a.landmarks().size(), b.landmarks().size());
  for (size_t i = 0; i < a.landmarks().size(); ++i) {
    EXPECT_EQ(a.landmarks()[i].p_W, b.landmarks()[i].p_W);
  }
  for (size_t i = 0; i < a.textures().size(); ++i) {
    EXPECT_EQ(a.textures()[i]->level(0).texels, b.textures()[i]->level(0).texels);
  }
  EXPECT_NE(a.boxes()[0].T_W_box.translation(), c.boxes()[0].T_W_box.translation());
}

TEST(Scene, LandingPadHasFourCirclesOfDifferentRadii) {
  SceneOptions o;
  o.landing_pad = true;
  o.landing_pad_centre_W = Eigen::Vector2d(0.3, -0.2);
  o.landing_pad_yaw_rad = 0.4;
  const Scene scene = makeIndoorRoom(o);
  ASSERT_TRUE(scene.landingPad().has_value());
  const LandingPadInfo& pad = *scene.landingPad();
  ASSERT_EQ(pad.circle_centres_W.size(), 4u);
  EXPECT_EQ(std::set<double>(pad.circle_radii_m.begin(), pad.circle_radii_m.end()).size(), 4u);
  // A downward camera 1 m above the pad: circle centres dark, pad between them light, the
  // pad 0.2 mm above the floor.
  calib::PinholeRadtan cam = bookLeftCamera();
  const Renderer renderer(scene, cam);
  Mat3 R_W_C;
  R_W_C.col(0) = Vec3::UnitX();
  R_W_C.col(1) = -Vec3::UnitY();
  R_W_C.col(2) = -Vec3::UnitZ();
  const SE3 T_W_C(R_W_C, Vec3(0.3, -0.2, 1.0));
  DepthImage depth;
  const GrayImage img = renderer.render(T_W_C, &depth);
  const SE3 T_C_W = T_W_C.inverse();
  for (const Vec3& c : pad.circle_centres_W) {
    const Eigen::Vector2d px = cam.project(T_C_W * c);
    ASSERT_TRUE(cam.inImage(px));
    EXPECT_LT(img.at(static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y()))),
              40);
  }
  const Eigen::Vector2d mid = cam.project(T_C_W * pad.T_W_pad.translation());
  const int mu = static_cast<int>(std::lround(mid.x())),
            mv = static_cast<int>(std::lround(mid.y()));
  EXPECT_GT(img.at(mu, mv), 200);
  EXPECT_NEAR(depth.at(mu, mv), 1.0 - kDecalOffsetM, 1e-5);
  // No floor landmarks hidden under the pad.
  for (const Landmark& l : scene.landmarks()) {
    const Vec3 p = pad.T_W_pad.inverse() * l.p_W;
    const bool under = std::abs(p.x()) < 0.39 && std::abs(p.y()) < 0.29 && l.p_W.z() < 1e-9;
    EXPECT_FALSE(under);
  }
}

TEST(Scene, RoadHasRedBordersAndBlueBarrier) {
  SceneOptions o;
  o.road = true;
  o.road_pattern.dark_patch = true;
  o.road_pattern.dark_patch_v_m = Eigen::Vector2d(3.0, 3.5);
  const Scene scene = makeIndoorRoom(o);
  ASSERT_TRUE(scene.road().has_value());
  const RoadInfo& road = *scene.road();
  // Gray and colour texels under the point (x, y) of the road frame.
  const auto sample = [&](double x_road_m, double y_road_m, Eigen::Vector3f* rgb) {
    const Vec3 p = road.T_W_road * Vec3(x_road_m, y_road_m, 0.0);
    const auto hit = scene.intersect(p + Vec3(0, 0, 1.0), -Vec3::UnitZ());
    EXPECT_TRUE(hit.has_value());
    const Quad& q = scene.quads()[static_cast<size_t>(hit->quad)];
    EXPECT_TRUE(q.decal);
    const Vec3 rel = hit->p_W - q.origin_W;
    const Texture& t = *scene.textures()[static_cast<size_t>(q.texture)];
    EXPECT_TRUE(t.hasColour());
    const float u = static_cast<float>(q.axis_u_W.dot(rel) * q.texels_per_m);
    const float v = static_cast<float>(q.axis_v_W.dot(rel) * q.texels_per_m);
    t.sampleBilinearRgb(0, u, v, rgb->data());
    return t.sampleBilinear(0, u, v);
  };
  const RoadPattern& rp = road.pattern;
  Eigen::Vector3f c_border, c_lane, c_barrier, c_border_r, c_dark;
  const float border = sample(0.5 * rp.border_m, 2.0, &c_border);
  const float lane = sample(0.25 * rp.width_m, 2.0, &c_lane);
  const float barrier = sample(0.5 * rp.width_m, 2.0, &c_barrier);
  const float border_r = sample(rp.width_m - 0.5 * rp.border_m, 2.0, &c_border_r);
  const float dark = sample(0.5 * rp.border_m, 3.25, &c_dark);
  // Gray: the luminance of the colours (what the gray cameras see).
  EXPECT_NEAR(border, 0.299 * 200 + 0.587 * 20 + 0.114 * 20, 1.0);
  EXPECT_NEAR(barrier, 0.299 * 20 + 0.587 * 40 + 0.114 * 200, 1.0);
  EXPECT_NEAR(lane, 200.0, rp.grain_amplitude + 1.0);
  EXPECT_EQ(border, border_r);
  EXPECT_NEAR(dark, 25.0, 1.0);
  // Colour: red borders, blue barrier, a gray (R = G = B) grained lane, the dark band.
  EXPECT_LT((c_border - Eigen::Vector3f(200, 20, 20)).cwiseAbs().maxCoeff(), 1.0f);
  EXPECT_LT((c_border_r - Eigen::Vector3f(200, 20, 20)).cwiseAbs().maxCoeff(), 1.0f);
  EXPECT_LT((c_barrier - Eigen::Vector3f(20, 40, 200)).cwiseAbs().maxCoeff(), 1.0f);
  EXPECT_NEAR(c_lane.x(), lane, 1.0f);
  EXPECT_NEAR(c_lane.y(), lane, 1.0f);
  EXPECT_NEAR(c_lane.z(), lane, 1.0f);
  EXPECT_LT((c_dark - Eigen::Vector3f(25, 25, 25)).cwiseAbs().maxCoeff(), 1.0f);
  // The grain varies along the lane (the optical flow's texture).
  float lo = 255, hi = 0;
  for (int i = 0; i < 40; ++i) {
    Eigen::Vector3f c;
    const float g = sample(0.25 * rp.width_m, 0.5 + 0.05 * i, &c);
    lo = std::min(lo, g);
    hi = std::max(hi, g);
  }
  EXPECT_GT(hi - lo, 20.0f);
}

TEST(Scene, PostersFromOpencvSamples) {
  const std::string path = test::opencvSamples() + "/graf1.png";
  QUADVIO_REQUIRE_DATA(path);
  SceneOptions o;
  const size_t plain = makeIndoorRoom(o).landmarks().size();
  o.poster_paths = {path, test::opencvSamples() + "/box.png"};
  const Scene scene = makeIndoorRoom(o);
  EXPECT_EQ(scene.quads().size(), 6u + 5u * scene.boxes().size() + 2u);
  EXPECT_TRUE(scene.quads().back().decal);
  // Poster corners are added, the wall corners they cover removed.
  EXPECT_NE(scene.landmarks().size(), plain);
  o.poster_paths = {"/nonexistent/poster.png"};
  EXPECT_THROW(makeIndoorRoom(o), Error);
  o.poster_paths = std::vector<std::string>(16, path);  // four per wall cannot fit in 6 m
  EXPECT_THROW(makeIndoorRoom(o), Error);
}

TEST(Scene, RejectsBadInput) {
  SceneOptions o;
  o.room_max_W = o.room_min_W;
  EXPECT_THROW(makeIndoorRoom(o), Error);
  o = SceneOptions{};
  o.num_boxes = 500;
  EXPECT_THROW(makeIndoorRoom(o), Error);
  Scene s;
  Quad q;
  EXPECT_THROW(s.addQuad(q), Error);  // no texture 0
  s.addTexture(std::make_shared<Texture>(1, 1, std::vector<std::uint8_t>{7}));
  q.axis_v_W = Vec3(1, 1, 0);
  EXPECT_THROW(s.addQuad(q), Error);
  EXPECT_THROW(Texture(2, 2, std::vector<std::uint8_t>(3)), Error);
  EXPECT_THROW(s.collisionBoxes(0.0), Error);
}

TEST(Texture, MipLevelsAverageAndSamplingIsCentred) {
  // 4 x 2: columns 0,1 dark, 2,3 light.
  const Texture t(4, 2, {0, 0, 200, 200, 0, 0, 200, 200});
  ASSERT_EQ(t.numLevels(), 3);
  EXPECT_EQ(t.level(1).texels, (std::vector<std::uint8_t>{0, 200}));
  EXPECT_EQ(t.level(2).texels, (std::vector<std::uint8_t>{100}));
  // The edge between texels 1 and 2 lies at x = 2: half way there on every level.
  EXPECT_FLOAT_EQ(t.sampleBilinear(0, 2.0f, 1.0f), 100.0f);
  EXPECT_FLOAT_EQ(t.sampleBilinear(1, 2.0f, 1.0f), 100.0f);
  EXPECT_FLOAT_EQ(t.sampleBilinear(0, 0.5f, 1.0f), 0.0f);
  EXPECT_FLOAT_EQ(t.sampleMipmapped(3.5f, 1.0f, 0.0f), 200.0f);
  EXPECT_FLOAT_EQ(t.sampleMipmapped(0.5f, 1.0f, 2.0f), 100.0f);
  // Half way between levels 0 and 1 at x = 2.5: level 0 gives 200, level 1 gives 150.
  EXPECT_FLOAT_EQ(t.sampleMipmapped(2.5f, 1.0f, 0.5f), 175.0f);
  EXPECT_FLOAT_EQ(t.sampleMipmapped(2.5f, 1.0f, 0.3f), 200.0f);
  EXPECT_FLOAT_EQ(t.sampleMipmapped(2.5f, 1.0f, 0.7f), 150.0f);
}

}  // namespace
// ---- scenes from files (issue 15, item 4) ----

namespace {

/// FNV-1a over every byte that defines a scene's appearance and geometry.
std::uint64_t sceneDigest(const Scene& scene) {
  std::uint64_t h = 1469598103934665603ull;
  const auto add = [&h](const void* data, size_t n) {
    const auto* b = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  };
  for (const Quad& q : scene.quads()) {
    add(q.origin_W.data(), sizeof(double) * 3);
    add(q.axis_u_W.data(), sizeof(double) * 3);
    add(q.axis_v_W.data(), sizeof(double) * 3);
    add(&q.size_u_m, sizeof(double));
    add(&q.size_v_m, sizeof(double));
    add(&q.texture, sizeof(int));
    add(&q.texels_per_m, sizeof(double));
  }
  for (const auto& t : scene.textures()) add(t->level(0).texels.data(), t->level(0).texels.size());
  for (const Landmark& l : scene.landmarks()) add(l.p_W.data(), sizeof(double) * 3);
  for (const SceneBox& b : scene.collisionBoxes()) {
    add(b.T_W_box.translation().data(), sizeof(double) * 3);
    add(b.half_extents_m.data(), sizeof(double) * 3);
  }
  return h;
}

}  // namespace

TEST(Scene, ShippedRoomFileIsTheDefaultRoomByteForByte) {
  const SceneOptions file =
      loadSceneOptions(std::string(QUADVIO_SOURCE_DIR) + "/config/scenes/room.yaml");
  const Scene a = makeIndoorRoom(SceneOptions{});
  const Scene b = makeIndoorRoom(file);
  ASSERT_EQ(a.quads().size(), b.quads().size());
  ASSERT_EQ(a.landmarks().size(), b.landmarks().size());
  const std::uint64_t da = sceneDigest(a);
  std::printf("[ figures  ] default room: %zu quads, %zu landmarks, %zu boxes, digest %016llx\n",
              a.quads().size(), a.landmarks().size(), a.boxes().size(),
              static_cast<unsigned long long>(da));
  EXPECT_EQ(da, sceneDigest(b));
}

TEST(Scene, HallHasPillarsClutterAndCornersEverywhere) {
  const SceneOptions o =
      loadSceneOptions(std::string(QUADVIO_SOURCE_DIR) + "/config/scenes/hall.yaml");
  const Scene hall = makeIndoorRoom(o);
  ASSERT_TRUE(hall.roomBoundsW().has_value());
  const Vec3 size = hall.roomBoundsW()->second - hall.roomBoundsW()->first;
  EXPECT_EQ(size, Vec3(30, 20, 8));
  int pillars = 0;
  for (const SceneBox& b : hall.boxes()) {
    if (b.name.rfind("pillar", 0) != 0) continue;
    ++pillars;
    EXPECT_NEAR(b.T_W_box.translation().z() + b.half_extents_m.z(), 8.0, 1e-12) << b.name;
  }
  EXPECT_EQ(pillars, 9);
  EXPECT_EQ(hall.boxes().size(), 9u + 40u);
  std::printf("[ figures  ] hall: %zu quads, %zu landmarks, %zu boxes\n", hall.quads().size(),
              hall.landmarks().size(), hall.boxes().size());
  EXPECT_GT(hall.landmarks().size(), 10000u);
  // Along the loop's legs, facing forward at 1.5 m: a textured view with corners in every
  // quadrant, and the far wall's distance within the feature camera's 20 m.
  const Renderer r(hall, bookLeftCamera());
  const std::vector<std::pair<Vec3, double>> views = {{Vec3(0, -3.5, 1.5), 0.0},
                                                      {Vec3(18, -3.5, 1.5), M_PI / 2},
                                                      {Vec3(18, 3.5, 1.5), M_PI},
                                                      {Vec3(0, 3.5, 1.5), -M_PI / 2}};
  for (const auto& [p, yaw] : views) {
    DepthImage depth;
    const GrayImage img = r.render(forwardCamera(p, yaw), &depth);
    const cv::Mat m(img.height, img.width, CV_8UC1, const_cast<std::uint8_t*>(img.pixels->data()));
    int hit = 0;
    for (float z : depth.z_m) hit += std::isfinite(z) ? 1 : 0;
    EXPECT_EQ(hit, img.width * img.height);  // closed hall: every pixel sees a surface
    for (int q = 0; q < 4; ++q) {
      const cv::Rect rect((q % 2) * img.width / 2, (q / 2) * img.height / 2, img.width / 2,
                          img.height / 2);
      std::vector<cv::Point2f> corners;
      cv::goodFeaturesToTrack(m(rect), corners, 150, 0.01, 8.0);
      EXPECT_GE(corners.size(), 30u) << "view at " << p.transpose() << " quadrant " << q;
    }
  }
}

TEST(Scene, HandPlacedBoxesMustFit) {
  SceneOptions o;
  o.fixed_boxes.push_back({"out", Eigen::Vector2d(4.9, 0.0), Vec3(0.5, 0.5, 1.0), 0.0});
  EXPECT_THROW(makeIndoorRoom(o), Error);
  o.fixed_boxes = {{"tall", Eigen::Vector2d(4.0, 0.0), Vec3(0.5, 0.5, 3.5), 0.0}};
  EXPECT_THROW(makeIndoorRoom(o), Error);
  o.fixed_boxes = {{"ok", Eigen::Vector2d(4.0, 0.0), Vec3(0.5, 0.5, 3.0), 0.3}};
  const Scene s = makeIndoorRoom(o);
  EXPECT_EQ(s.boxes().front().name, "ok");
  EXPECT_EQ(s.boxes().size(), 9u);  // and the 8 random ones, clear of it
  const SceneBox& f = s.boxes().front();
  for (size_t i = 1; i < s.boxes().size(); ++i) {
    const SceneBox& b = s.boxes()[i];
    const double gap = (b.T_W_box.translation() - f.T_W_box.translation()).head<2>().norm() -
                       b.half_extents_m.head<2>().norm() - f.half_extents_m.head<2>().norm();
    EXPECT_GT(gap, 0.0) << b.name;
  }
}

}  // namespace quadvio::sim
