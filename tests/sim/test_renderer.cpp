// Renderer: corners where the camera model puts them, depth equal to an independent ray cast,
// determinism, distortion as PinholeRadtan::project applies it, and enough corners for the
// book's tracker in every quadrant.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "book_cameras.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/sim/renderer.hpp"
#include "quadvio/sim/scene.hpp"
#include "quadvio/sim/sensors.hpp"

namespace quadvio::sim {
namespace {

calib::StereoRig bookRig() {
  return test::bookStereoRig();
}

/// Camera looking along +x_W (image x = -y_W, image y = -z_W) at p_W, then rotated in its own
/// frame by rotationFromRollPitchYaw(roll, pitch, yaw): roll about x_C tilts (negative looks
/// down), pitch about y_C pans, yaw about z_C turns the image.
SE3 forwardCamera(const Vec3& p_W, double roll = 0.0, double pitch = 0.0, double yaw = 0.0) {
  Mat3 R_W_C;
  R_W_C.col(0) = -Vec3::UnitY();
  R_W_C.col(1) = -Vec3::UnitZ();
  R_W_C.col(2) = Vec3::UnitX();
  return SE3(R_W_C * rotationFromRollPitchYaw(roll, pitch, yaw), p_W);
}

cv::Mat toMat(const GrayImage& img) {
  return cv::Mat(img.height, img.width, CV_8UC1, const_cast<std::uint8_t*>(img.pixels->data()))
      .clone();
}

struct CornerStats {
  int detected = 0;
  double max_px = 0.0;
  double mean_px = 0.0;
  double max_to_pinhole_px = 0.0;  ///< distance to the distortion-free projection
};

/// A box with a 9 x 7 chessboard (8 x 6 inner corners) on its -x face, seen by `cam` from
/// T_W_C: detected corners vs PinholeRadtan::project of the 3-D corners.
CornerStats chessboardCorners(const calib::PinholeRadtan& cam, const SE3& T_W_C, const Vec3& box_W,
                              double square_m) {
  Scene scene;
  const TexturedSurface board = makeChessboard(9, 7, square_m, 0.5 * square_m, 400.0);
  SceneBox box;
  box.name = "target";
  box.T_W_box = SE3(Quat::Identity(), box_W);
  box.half_extents_m = Vec3(0.1, 0.5 * board.size_u_m, 0.5 * board.size_v_m);
  scene.addBoxWithFace(box, 1, board);
  RenderOptions options;
  options.background = 90;
  const Renderer renderer(scene, cam, options);
  const cv::Mat img = toMat(renderer.render(T_W_C));

  std::vector<cv::Point2f> found;
  const bool ok =
      cv::findChessboardCorners(img, cv::Size(8, 6), found, cv::CALIB_CB_ADAPTIVE_THRESH);
  EXPECT_TRUE(ok) << "chessboard not found";
  CornerStats stats;
  if (!ok) {
    return stats;
  }
  cv::cornerSubPix(img, found, cv::Size(5, 5), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
  calib::PinholeRadtan pinhole = cam;
  pinhole.k1 = pinhole.k2 = pinhole.p1 = pinhole.p2 = pinhole.k3 = 0.0;
  const SE3 T_C_W = T_W_C.inverse();
  std::vector<Eigen::Vector2d> expected, undistorted;
  for (const Landmark& l : scene.landmarks()) {
    expected.push_back(cam.project(T_C_W * l.p_W));
    undistorted.push_back(pinhole.project(T_C_W * l.p_W));
  }
  EXPECT_EQ(expected.size(), 48u);
  double sum = 0.0;
  for (const auto& f : found) {
    const Eigen::Vector2d p(f.x, f.y);
    size_t best = 0;
    for (size_t i = 1; i < expected.size(); ++i) {
      if ((expected[i] - p).norm() < (expected[best] - p).norm()) {
        best = i;
      }
    }
    const double e = (expected[best] - p).norm();
    stats.max_px = std::max(stats.max_px, e);
    stats.max_to_pinhole_px = std::max(stats.max_to_pinhole_px, (undistorted[best] - p).norm());
    sum += e;
  }
  stats.detected = static_cast<int>(found.size());
  stats.mean_px = sum / std::max<size_t>(1, found.size());
  return stats;
}

TEST(Renderer, ChessboardCornersMatchProjectedCornersWithoutDistortion) {
  const calib::PinholeRadtan cam = bookRig().cam0;
  // Board 1.4 m ahead, seen obliquely.
  const CornerStats s = chessboardCorners(cam, forwardCamera(Vec3(0.0, 0.0, 1.2), 0.05, -0.1, 0.2),
                                          Vec3(1.5, 0.0, 1.2), 0.06);
  std::printf("chessboard, no distortion: %d corners, mean %.4f px, max %.4f px\n", s.detected,
              s.mean_px, s.max_px);
  EXPECT_EQ(s.detected, 48);
  EXPECT_LT(s.max_px, 0.5);
}

TEST(Renderer, DistortionIsTheCameraModels) {
  calib::PinholeRadtan cam = bookRig().cam0;
  cam.k1 = -0.28;
  cam.k2 = 0.09;
  cam.p1 = 0.0015;
  cam.p2 = -0.001;
  // Board near the image's lower-left corner, where distortion moves pixels by several pixels.
  const CornerStats s =
      chessboardCorners(cam, forwardCamera(Vec3(0.0, 0.0, 1.2)), Vec3(1.5, 0.31, 1.018), 0.04);
  std::printf(
      "chessboard, distorted: %d corners, mean %.4f px, max %.4f px, %.2f px from pinhole\n",
      s.detected, s.mean_px, s.max_px, s.max_to_pinhole_px);
  EXPECT_EQ(s.detected, 48);
  EXPECT_LT(s.max_px, 0.5);
  // The test would pass without distortion only if distortion did not matter here.
  EXPECT_GT(s.max_to_pinhole_px, 3.0);
}

TEST(Renderer, SilhouetteJunctionMatchesProjectedVertex) {
  // Two uniform light squares on a dark background touching at one vertex: an X-junction made
  // of anti-aliased silhouette edges only (an X-junction, because cornerSubPix is biased inwards
  // on the L-corner of a single square by a few tenths of a pixel).
  Scene scene;
  TexturedSurface square;
  square.texture = std::make_shared<Texture>(1, 1, std::vector<std::uint8_t>{220});
  square.size_u_m = square.size_v_m = 0.3;
  square.texels_per_m = 1.0;
  Mat3 R_W_S;  // u along -y_W, v along +z_W: visible towards -x_W
  R_W_S.col(0) = -Vec3::UnitY();
  R_W_S.col(1) = Vec3::UnitZ();
  R_W_S.col(2) = -Vec3::UnitX();
  const Vec3 vertex_W(1.5, 0.0, 1.2);
  scene.addSurface(SE3(R_W_S, vertex_W), square, false, false);
  scene.addSurface(SE3(R_W_S, Vec3(1.5, 0.3, 0.9)), square, false, false);
  RenderOptions options;
  options.background = 40;
  const calib::PinholeRadtan cam = bookRig().cam0;
  double max_px = 0.0;
  for (const SE3& T_W_C : {forwardCamera(Vec3(0.0, 0.03, 1.23), 0.0, 0.05, 0.3),
                           forwardCamera(Vec3(0.1, -0.2, 1.1), 0.1, -0.1, -0.5),
                           forwardCamera(Vec3(0.3, 0.1, 1.3), -0.05, 0.02, 1.1)}) {
    const cv::Mat img = toMat(Renderer(scene, cam, options).render(T_W_C));
    const Eigen::Vector2d expected = cam.project(T_W_C.inverse() * vertex_W);
    std::vector<cv::Point2f> found = {cv::Point2f(static_cast<float>(expected.x() + 1.2),
                                                  static_cast<float>(expected.y() - 0.9))};
    cv::cornerSubPix(img, found, cv::Size(5, 5), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
    max_px = std::max(max_px, (Eigen::Vector2d(found[0].x, found[0].y) - expected).norm());
  }
  std::printf("silhouette X-junction: max %.4f px from the projected vertex (3 poses)\n", max_px);
  EXPECT_LT(max_px, 0.5);
}

/// Independent reference: the room as six planes, boxes by the slab method, in double.
double referenceDepth(const Scene& scene, const SE3& T_W_C, const Vec3& bearing_C, bool* on_pad) {
  *on_pad = false;
  const Vec3 o = T_W_C.translation();
  const Vec3 d = T_W_C.rotationMatrix() * bearing_C;  // z_C component 1: t is the depth
  double best = std::numeric_limits<double>::infinity();
  const auto room = scene.roomBoundsW();
  if (room) {
    for (int a = 0; a < 3; ++a) {
      if (d[a] > 0) best = std::min(best, (room->second[a] - o[a]) / d[a]);
      if (d[a] < 0) best = std::min(best, (room->first[a] - o[a]) / d[a]);
    }
  }
  if (scene.landingPad() && d.z() < 0.0) {
    // The pad: a 0.8 x 0.6 m rectangle kDecalOffsetM above the floor.
    const SE3& T_W_pad = scene.landingPad()->T_W_pad;
    const double t = (T_W_pad.translation().z() - o.z()) / d.z();
    const Vec3 p = T_W_pad.inverse() * (o + t * d);
    if (std::abs(p.x()) <= 0.4 && std::abs(p.y()) <= 0.3 && t < best) {
      best = t;
      *on_pad = true;
    }
  }
  for (const SceneBox& b : scene.boxes()) {
    const SE3 T_box_W = b.T_W_box.inverse();
    const Vec3 ob = T_box_W * o;
    const Vec3 db = T_box_W.rotationMatrix() * d;
    double t_in = -std::numeric_limits<double>::infinity();
    double t_out = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
      const double t1 = (-b.half_extents_m[a] - ob[a]) / db[a];
      const double t2 = (b.half_extents_m[a] - ob[a]) / db[a];
      t_in = std::max(t_in, std::min(t1, t2));
      t_out = std::min(t_out, std::max(t1, t2));
    }
    if (t_in <= t_out && t_in > 0.0) {
      best = std::min(best, t_in);
    }
  }
  return best;
}

TEST(Renderer, DepthMatchesIndependentRayPlaneIntersection) {
  SceneOptions options;
  options.seed = 7;
  options.landing_pad = true;  // a decal 0.2 mm above the floor
  const Scene scene = makeIndoorRoom(options);
  const calib::PinholeRadtan cam = bookRig().cam0;
  const Renderer renderer(scene, cam);
  const std::vector<SE3> poses = {
      forwardCamera(Vec3(0.0, 0.0, 1.5)),
      forwardCamera(Vec3(-1.0, -2.0, 0.8), 0.1, 2.2, 0.3),   // turned towards boxes
      forwardCamera(Vec3(1.0, -1.0, 2.0), -1.0, -0.7, 0.0),  // down at the floor
      forwardCamera(Vec3(0.0, 0.0, 0.6), -1.5, 0.0, 0.0),    // nearly straight down at the pad
      forwardCamera(Vec3(2.0, 0.5, 1.0), -0.3, 1.4, 0.2),
  };
  double max_err_m = 0.0;
  int compared = 0;
  int pad_pixels = 0;
  for (const SE3& T_W_C : poses) {
    DepthImage depth;
    renderer.render(T_W_C, &depth);
    for (int v = 0; v < cam.height; v += 5) {
      for (int u = 0; u < cam.width; u += 5) {
        const auto b = cam.unproject(Eigen::Vector2d(u, v));
        ASSERT_TRUE(b.has_value());
        bool on_pad = false;
        const double ref = referenceDepth(scene, T_W_C, *b, &on_pad);
        pad_pixels += on_pad ? 1 : 0;
        const float z = depth.at(u, v);
        ASSERT_TRUE(std::isfinite(ref));
        ASSERT_TRUE(std::isfinite(z)) << "no depth at " << u << "," << v;
        max_err_m = std::max(max_err_m, std::abs(z - ref));
        ++compared;
      }
    }
  }
  std::printf("depth vs independent ray cast: %d pixels (%d on the pad), max error %.4f mm\n",
              compared, pad_pixels, 1e3 * max_err_m);
  EXPECT_LT(max_err_m, 1e-3);
  EXPECT_GT(pad_pixels, 100);
}

TEST(Renderer, DepthAgreesWithSceneIntersect) {
  const Scene scene = makeIndoorRoom(SceneOptions{});
  const calib::PinholeRadtan cam = bookRig().cam0;
  const Renderer renderer(scene, cam);
  const SE3 T_W_C = forwardCamera(Vec3(0.5, -1.0, 1.0), 0.0, 0.2, 2.5);
  DepthImage depth;
  renderer.render(T_W_C, &depth);
  double max_err_m = 0.0;
  for (int v = 0; v < cam.height; v += 11) {
    for (int u = 0; u < cam.width; u += 11) {
      const Vec3 b = *cam.unproject(Eigen::Vector2d(u, v));
      const auto hit = scene.intersect(T_W_C.translation(), T_W_C.rotationMatrix() * b);
      ASSERT_TRUE(hit.has_value());
      max_err_m = std::max(max_err_m, std::abs(depth.at(u, v) - hit->range_m / b.norm()));
    }
  }
  EXPECT_LT(max_err_m, 1e-3);
}

TEST(Renderer, RenderingIsDeterministic) {
  SceneOptions options;
  options.seed = 3;
  const Scene a = makeIndoorRoom(options);
  const Scene b = makeIndoorRoom(options);
  options.seed = 4;
  const Scene c = makeIndoorRoom(options);
  const calib::PinholeRadtan cam = bookRig().cam0;
  const SE3 T_W_C = forwardCamera(Vec3(0.2, -0.5, 1.4), 0.05, 0.1, 0.3);
  const Renderer ra(a, cam), rb(b, cam), rc(c, cam);
  const GrayImage ia1 = ra.render(T_W_C);
  const GrayImage ia2 = ra.render(T_W_C);
  const GrayImage ib = rb.render(T_W_C);
  const GrayImage ic = rc.render(T_W_C);
  EXPECT_EQ(*ia1.pixels, *ia2.pixels);
  EXPECT_EQ(*ia1.pixels, *ib.pixels);
  EXPECT_NE(*ia1.pixels, *ic.pixels);
}

TEST(Renderer, BookRigSeesCornersInEveryQuadrant) {
  const Scene scene = makeIndoorRoom(SceneOptions{});
  calib::StereoRig rig = bookRig();
  // Body x forward, z up; the left camera looks along x_B.
  Mat3 R_B_C;
  R_B_C.col(0) = -Vec3::UnitY();
  R_B_C.col(1) = -Vec3::UnitZ();
  R_B_C.col(2) = Vec3::UnitX();
  rig.T_B_C0 = SE3(R_B_C, Vec3::Zero());
  const StereoRenderer renderer(scene, rig);
  const std::vector<SE3> poses = {
      SE3(Quat::Identity(), Vec3(0.0, 0.0, 1.5)),                                  // hover
      SE3(Quat(Eigen::AngleAxisd(-1.5708, Vec3::UnitZ())), Vec3(1.5, -1.5, 0.5)),  // square
      SE3(Quat(Eigen::AngleAxisd(3.1416, Vec3::UnitZ())), Vec3(0.0, 0.0, 1.5)),    // back wall
  };
  int fewest = std::numeric_limits<int>::max();
  for (const SE3& T_W_B : poses) {
    const StereoFrame frame = renderer.render(0, T_W_B);
    for (const GrayImage* img : {&frame.left, &frame.right}) {
      const cv::Mat m = toMat(*img);
      const int hw = m.cols / 2, hh = m.rows / 2;
      for (int q = 0; q < 4; ++q) {
        const cv::Rect r((q % 2) * hw, (q / 2) * hh, hw, hh);
        std::vector<cv::Point2f> corners;
        cv::goodFeaturesToTrack(m(r), corners, 150, 0.01, 10.0);
        fewest = std::min(fewest, static_cast<int>(corners.size()));
        EXPECT_GE(corners.size(), 60u) << "quadrant " << q;
      }
    }
  }
  std::printf("fewest Shi-Tomasi corners in a quadrant (cap 150, 10 px apart): %d\n", fewest);
}

TEST(Renderer, StereoPairUsesTheRigExtrinsics) {
  // A point seen by both cameras lands where each camera's model projects it.
  SceneOptions options;
  options.num_boxes = 0;
  const Scene scene = makeIndoorRoom(options);
  const calib::StereoRig rig = bookRig();
  const StereoRenderer stereo(scene, rig);
  const SE3 T_W_C0 = forwardCamera(Vec3(0.0, 0.0, 1.5));
  const StereoFrame f = stereo.render(5, T_W_C0);  // T_B_C0 = identity: B = C0
  EXPECT_EQ(f.t_ns, 5);
  const GrayImage r = stereo.right().render(T_W_C0 * rig.T_C0_C1);
  EXPECT_EQ(*f.right.pixels, *r.pixels);
  EXPECT_NE(*f.left.pixels, *f.right.pixels);
}

TEST(Renderer, TwoThreadsRenderTheSameBytes) {
  const Scene scene = makeIndoorRoom(SceneOptions{});
  const calib::StereoRig rig = bookRig();
  const StereoRenderer one(scene, rig, RenderOptions{}, 1);
  const StereoRenderer two(scene, rig, RenderOptions{}, 2);
  EXPECT_EQ(two.threads(), 2);
  for (const Vec3& p : {Vec3(0.0, 0.0, 1.5), Vec3(1.0, -2.0, 0.5)}) {
    const SE3 T_W_B = forwardCamera(p);
    const StereoFrame a = one.render(7, T_W_B);
    const StereoFrame b = two.render(7, T_W_B);
    EXPECT_EQ(b.t_ns, 7);
    EXPECT_EQ(*a.left.pixels, *b.left.pixels);
    EXPECT_EQ(*a.right.pixels, *b.right.pixels);
    EXPECT_NE(*b.left.pixels, *b.right.pixels);
  }
  EXPECT_THROW(StereoRenderer(scene, rig, RenderOptions{}, 3), Error);
  EXPECT_THROW(StereoRenderer(scene, rig, RenderOptions{}, 0), Error);
}

TEST(Renderer, RejectsBadInput) {
  const Scene scene;
  calib::PinholeRadtan cam;
  EXPECT_THROW(Renderer(scene, cam), Error);
  cam = bookRig().cam0;
  RenderOptions o;
  o.z_near_m = 0.0;
  EXPECT_THROW(Renderer(scene, cam, o), Error);
  // An empty scene renders the background and no depth.
  DepthImage depth;
  const GrayImage img = Renderer(scene, cam).render(SE3(), &depth);
  EXPECT_TRUE(std::all_of(img.pixels->begin(), img.pixels->end(), [](auto p) { return p == 0; }));
  EXPECT_TRUE(std::isnan(depth.at(10, 10)));
}

}  // namespace
}  // namespace quadvio::sim

namespace quadvio::sim {

// The downward camera of the sensor suite (issue 4: 640 x 480, K of (5.19), looking down).
TEST(DownCamera, IntrinsicsAndMountingFromTheSensorSuite) {
  const SensorSuiteParams s =
      loadSensorSuite(std::string(QUADVIO_SOURCE_DIR) + "/config/sensors/book.yaml");
  const DownCameraSimParams& d = s.down_camera;
  EXPECT_FALSE(d.enabled);  // off by default (docs/sim.md)
  EXPECT_EQ(d.rate_hz, 15.0);
  EXPECT_EQ(d.camera.width, 640);
  EXPECT_EQ(d.camera.height, 480);
  // (5.19)
  EXPECT_EQ(d.camera.fx, 615.33303);
  EXPECT_EQ(d.camera.fy, 614.07367);
  EXPECT_EQ(d.camera.cx, 377.68498);
  EXPECT_EQ(d.camera.cy, 289.88436);
  EXPECT_EQ(d.camera.k1, 0.0);
  // Optical axis down the body's z, image right along the body's right (-y_B), image down
  // towards the body's back (-x_B).
  const Mat3 R = d.T_B_C.rotationMatrix();
  EXPECT_LT((R.col(2) - Vec3(0, 0, -1)).norm(), 1e-12);
  EXPECT_LT((R.col(0) - Vec3(0, -1, 0)).norm(), 1e-12);
  EXPECT_LT((R.col(1) - Vec3(-1, 0, 0)).norm(), 1e-12);
  const AslCameraCalibration a = aslCalibration(d);
  EXPECT_EQ(a.width, 640);
  EXPECT_EQ(a.intrinsics, (std::vector<double>{615.33303, 614.07367, 377.68498, 289.88436}));
}

// Colour (§6.3.3.1 needs it): a gray scene renders to R = G = B equal to the gray render, byte
// for byte; over the road, the projected borders are red, the barrier blue, the lanes gray, and
// the gray beside the colour image is its luminance.
TEST(DownCamera, ColourImageOfTheRoad) {
  const SensorSuiteParams s =
      loadSensorSuite(std::string(QUADVIO_SOURCE_DIR) + "/config/sensors/book.yaml");
  const DownCameraSimParams& d = s.down_camera;
  {
    const Scene scene = makeIndoorRoom(SceneOptions{});
    const Renderer renderer(scene, d.camera);
    const SE3 T_W_C = SE3(expSO3(Vec3(0.05, -0.03, 0.4)), Vec3(0.3, -0.5, 1.4)) * d.T_B_C;
    GrayImage gray_of_rgb;
    const RgbImage rgb = renderer.renderRgb(T_W_C, &gray_of_rgb);
    const GrayImage gray = renderer.render(T_W_C);
    ASSERT_EQ(rgb.width, 640);
    ASSERT_EQ(rgb.pixels->size(), 3u * 640u * 480u);
    EXPECT_EQ(*gray_of_rgb.pixels, *gray.pixels);
    for (size_t i = 0; i < gray.pixels->size(); ++i) {
      ASSERT_EQ((*rgb.pixels)[3 * i], (*gray.pixels)[i]);
      ASSERT_EQ((*rgb.pixels)[3 * i + 1], (*gray.pixels)[i]);
      ASSERT_EQ((*rgb.pixels)[3 * i + 2], (*gray.pixels)[i]);
    }
  }
  SceneOptions o;
  o.road = true;
  o.road_origin_W = Eigen::Vector2d(-0.8, -2.0);
  const Scene scene = makeIndoorRoom(o);
  const Renderer renderer(scene, d.camera);
  const RoadInfo& road = *scene.road();
  // Body over the barrier, heading along the road (+y_W), 2.3 m up.
  const SE3 T_W_B(expSO3(Vec3(0, 0, M_PI / 2)), Vec3(0.0, 0.5, 2.3));
  const SE3 T_W_C = T_W_B * d.T_B_C;
  const SE3 T_C_W = T_W_C.inverse();
  GrayImage gray;
  const RgbImage rgb = renderer.renderRgb(T_W_C, &gray);
  const auto px = [&](double x_road_m, double y_road_m) {
    const Eigen::Vector2d p =
        d.camera.project(T_C_W * (road.T_W_road * Vec3(x_road_m, y_road_m, 0.0)));
    EXPECT_TRUE(d.camera.inImage(p, 2)) << p.transpose();
    const size_t i = static_cast<size_t>(std::lround(p.y())) * 640 + std::lround(p.x());
    return std::array<int, 4>{(*rgb.pixels)[3 * i], (*rgb.pixels)[3 * i + 1],
                              (*rgb.pixels)[3 * i + 2], (*gray.pixels)[i]};
  };
  const RoadPattern& rp = road.pattern;
  for (double y : {2.0, 2.5, 3.0}) {
    for (double x : {0.5 * rp.border_m, rp.width_m - 0.5 * rp.border_m}) {
      const auto c = px(x, y);
      EXPECT_GT(c[0], 170) << "border red at " << x << ", " << y;
      EXPECT_LT(c[1], 50);
      EXPECT_LT(c[2], 50);
    }
    const auto b = px(0.5 * rp.width_m, y);
    EXPECT_LT(b[0], 50) << "barrier blue at " << y;
    EXPECT_GT(b[2], 170);
    const auto l = px(0.25 * rp.width_m, y);
    EXPECT_EQ(l[0], l[1]) << "lane gray at " << y;
    EXPECT_EQ(l[1], l[2]);
    for (const auto& c : {px(0.5 * rp.border_m, y), b, l}) {
      EXPECT_NEAR(c[3], 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2], 1.0);
    }
  }
}

TEST(DownCamera, ProjectsKnownFloorPointsAndSeesThePad) {
  const SensorSuiteParams s =
      loadSensorSuite(std::string(QUADVIO_SOURCE_DIR) + "/config/sensors/book.yaml");
  const DownCameraSimParams& d = s.down_camera;
  SceneOptions o;
  o.landing_pad = true;
  o.landing_pad_centre_W = Eigen::Vector2d(0.2, -0.1);
  const Scene scene = makeIndoorRoom(o);
  const Renderer renderer(scene, d.camera);
  // Level body at 1.5 m over the pad, yawed.
  const SE3 T_W_B(expSO3(Vec3(0, 0, 0.3)), Vec3(0.2, -0.1, 1.5));
  const SE3 T_W_C = T_W_B * d.T_B_C;
  const SE3 T_C_W = T_W_C.inverse();
  DepthImage depth;
  const GrayImage img = renderer.render(T_W_C, &depth);
  ASSERT_EQ(img.width, 640);
  ASSERT_EQ(img.height, 480);
  // The floor point straight under the camera is at the principal point, at the camera's height.
  const Vec3 nadir_W(T_W_C.translation().x(), T_W_C.translation().y(), 0.0);
  const Eigen::Vector2d nadir_px = d.camera.project(T_C_W * nadir_W);
  EXPECT_NEAR(nadir_px.x(), d.camera.cx, 1e-9);
  EXPECT_NEAR(nadir_px.y(), d.camera.cy, 1e-9);
  // Known floor points (away from the pad): the ray through their pixel ends on them.
  const double h = T_W_C.translation().z();
  for (const Eigen::Vector2d& px : {Eigen::Vector2d(40, 30), Eigen::Vector2d(600, 450),
                                    Eigen::Vector2d(620, 20), Eigen::Vector2d(10, 470)}) {
    const Vec3 b = *d.camera.unproject(px);
    const Vec3 dir_W = T_W_C.quaternion() * b;
    const Vec3 p_W = T_W_C.translation() - (h / dir_W.z()) * dir_W;  // on z = 0
    EXPECT_NEAR(p_W.z(), 0.0, 1e-12);
    EXPECT_LT((d.camera.project(T_C_W * p_W) - px).norm(), 1e-9);
    const float z = depth.at(static_cast<int>(px.x()), static_cast<int>(px.y()));
    EXPECT_NEAR(z, (T_C_W * p_W).z(), 1e-4);
  }
  // A point ahead of the body is in the upper half of the image, one to its right on the right.
  const Eigen::Vector2d ahead = d.camera.project(T_C_W * (T_W_B * Vec3(0.3, 0, -1.2)));
  const Eigen::Vector2d right = d.camera.project(T_C_W * (T_W_B * Vec3(0, -0.3, -1.2)));
  EXPECT_LT(ahead.y(), d.camera.cy - 100);
  EXPECT_GT(right.x(), d.camera.cx + 100);
  // The pad's dark circles: intensity-weighted centroids match the projected centres (a circle
  // parallel to the image plane images as a circle about its centre's projection).
  const LandingPadInfo& pad = *scene.landingPad();
  double worst = 0.0;
  for (size_t i = 0; i < pad.circle_centres_W.size(); ++i) {
    const Eigen::Vector2d c = d.camera.project(T_C_W * pad.circle_centres_W[i]);
    ASSERT_TRUE(d.camera.inImage(c, 60)) << c.transpose();
    const double r_px = pad.circle_radii_m[i] * d.camera.fx / (T_C_W * pad.circle_centres_W[i]).z();
    const int win = static_cast<int>(std::ceil(r_px * 1.35));
    double sw = 0, su = 0, sv = 0;
    for (int v = static_cast<int>(c.y()) - win; v <= static_cast<int>(c.y()) + win; ++v) {
      for (int u = static_cast<int>(c.x()) - win; u <= static_cast<int>(c.x()) + win; ++u) {
        const double w = std::max(0.0, 200.0 - img.at(u, v));  // dark is heavy
        sw += w;
        su += w * u;
        sv += w * v;
      }
    }
    ASSERT_GT(sw, 0.0);
    worst = std::max(worst, (Eigen::Vector2d(su / sw, sv / sw) - c).norm());
  }
  std::printf("[ figures  ] downward camera, pad circles: centroid vs projection max %.3f px\n",
              worst);
  EXPECT_LT(worst, 0.5);
}

}  // namespace quadvio::sim
