// The landing pad's geometry (§6.1.3.1): the normalised DLT on opencv-doc's graf1/graf3 against
// their ground-truth homography, the (6.1) decomposition against known poses and IPPE, the
// parallelism test (6.2)-(6.3), the position covariance against Monte Carlo, the shipped
// configuration, and bad input. The detector on rendered frames is in test_down_camera_sim.cpp.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>

#include "book_cameras.hpp"
#include "pad_monte_carlo.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/frontend/landing_pad.hpp"
#include "test_util.hpp"

using namespace quadvio;
using namespace quadvio::frontend;

namespace {

calib::PinholeRadtan bookCamera() {  // K of (5.19) at 640 x 480 (config/sensors/book.yaml)
  return test::bookDownCamera();
}

Eigen::Vector2d apply(const Eigen::Matrix3d& H, const Eigen::Vector2d& p) {
  const Eigen::Vector3d q = H * p.homogeneous();
  return q.head<2>() / q.z();
}

// A camera at height h over the pad, tilted, looking down (z_C = -z_P for a level camera).
SE3 cameraOverPad(double h, const Vec3& tilt, double yaw, const Vec3& offset = Vec3::Zero()) {
  const Mat3 R_P_C =
      (expSO3(Vec3(0, 0, yaw)) * expSO3(tilt) * Quat(Eigen::AngleAxisd(M_PI, Vec3::UnitX())))
          .toRotationMatrix();
  return SE3(R_P_C, Vec3(0, 0, h) + offset);  // T_P_C
}

GrayImage gray(int w, int h, std::vector<std::uint8_t> px) {
  GrayImage g;
  g.width = w;
  g.height = h;
  g.pixels = std::make_shared<const std::vector<std::uint8_t>>(std::move(px));
  return g;
}

TEST(HomographyDlt, ExactOnSyntheticCorrespondences) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::Matrix3d H;
  H << 0.9, 0.1, 20.0, -0.05, 1.1, -7.0, 2e-4, -1e-4, 1.0;
  for (int n : {4, 25}) {
    std::vector<Eigen::Vector2d> src, dst;
    for (int i = 0; i < n; ++i) {
      src.emplace_back(300 * u(rng) + 320, 200 * u(rng) + 240);
      dst.push_back(apply(H, src.back()));
    }
    const std::optional<Eigen::Matrix3d> est = homographyDlt(src, dst);
    ASSERT_TRUE(est.has_value()) << n;
    for (const Eigen::Vector2d& p : src) EXPECT_LT((apply(*est, p) - apply(H, p)).norm(), 1e-8);
  }
}

TEST(HomographyDlt, RejectsDegenerateInput) {
  const std::vector<Eigen::Vector2d> line = {{0, 0}, {1, 1}, {2, 2}, {3, 3}};
  const std::vector<Eigen::Vector2d> sq = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  EXPECT_FALSE(homographyDlt(line, sq).has_value());
  EXPECT_FALSE(homographyDlt(sq, line).has_value());
  EXPECT_FALSE(homographyDlt({{0, 0}, {1, 0}, {1, 1}}, {{0, 0}, {1, 0}, {1, 1}}).has_value());
  EXPECT_FALSE(homographyDlt(sq, {{0, 0}, {1, 0}, {1, 1}}).has_value());
}

// Done-when of issue 17: our homography from matched features maps graf1's corners within 2 px
// of the ground truth H1to3p. OpenCV finds the matches (SIFT, ratio test) and the RANSAC inlier
// set; the homography itself is ours (normalised DLT on the inliers).
TEST(HomographyDlt, Graf1ToGraf3AgainstTheGroundTruth) {
  const std::string dir = test::opencvSamples();
  QUADVIO_REQUIRE_DATA(dir + "/graf1.png");
  const cv::Mat a = cv::imread(dir + "/graf1.png", cv::IMREAD_GRAYSCALE);
  const cv::Mat b = cv::imread(dir + "/graf3.png", cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(a.empty());
  ASSERT_FALSE(b.empty());
  cv::FileStorage fs(dir + "/H1to3p.xml", cv::FileStorage::READ);
  cv::Mat Hcv;
  fs["H13"] >> Hcv;
  ASSERT_EQ(Hcv.rows, 3);
  Eigen::Matrix3d H_true;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) H_true(r, c) = Hcv.at<double>(r, c);
  }
  cv::Ptr<cv::SIFT> sift = cv::SIFT::create(3000);
  std::vector<cv::KeyPoint> ka, kb;
  cv::Mat da, db;
  sift->detectAndCompute(a, cv::noArray(), ka, da);
  sift->detectAndCompute(b, cv::noArray(), kb, db);
  cv::BFMatcher matcher(cv::NORM_L2);
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(da, db, knn, 2);
  std::vector<cv::Point2f> pa, pb;
  for (const auto& m : knn) {
    if (m.size() == 2 && m[0].distance < 0.75f * m[1].distance) {
      pa.push_back(ka[static_cast<size_t>(m[0].queryIdx)].pt);
      pb.push_back(kb[static_cast<size_t>(m[0].trainIdx)].pt);
    }
  }
  ASSERT_GE(pa.size(), 50u);
  std::vector<unsigned char> inlier;
  const cv::Mat Hcv_est = cv::findHomography(pa, pb, cv::RANSAC, 2.0, inlier);
  std::vector<Eigen::Vector2d> src, dst;
  for (size_t i = 0; i < pa.size(); ++i) {
    if (inlier[i]) {
      src.emplace_back(pa[i].x, pa[i].y);
      dst.emplace_back(pb[i].x, pb[i].y);
    }
  }
  ASSERT_GE(src.size(), 40u);
  const std::optional<Eigen::Matrix3d> H = homographyDlt(src, dst);
  ASSERT_TRUE(H.has_value());
  const double w = a.cols - 1.0, h = a.rows - 1.0;
  double worst = 0.0;
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(0, 0), Eigen::Vector2d(w, 0),
                                   Eigen::Vector2d(w, h), Eigen::Vector2d(0, h)}) {
    worst = std::max(worst, (apply(*H, c) - apply(H_true, c)).norm());
  }
  double worst_cv = 0.0;
  Eigen::Matrix3d Hc;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) Hc(r, c) = Hcv_est.at<double>(r, c);
  }
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(0, 0), Eigen::Vector2d(w, 0),
                                   Eigen::Vector2d(w, h), Eigen::Vector2d(0, h)}) {
    worst_cv = std::max(worst_cv, (apply(Hc, c) - apply(H_true, c)).norm());
  }
  std::printf(
      "graf1 -> graf3: %zu inliers, worst corner error %.3f px (cv::findHomography's own: "
      "%.3f px)\n",
      src.size(), worst, worst_cv);
  EXPECT_LT(worst, 2.0);
}

TEST(PoseFromHomography, RecoversKnownPosesAndAgreesWithIppe) {
  const LandingPadDetector det(bookCamera());
  const LandingPadGeometry g;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> t(-0.2, 0.2), y(-M_PI, M_PI), h(0.8, 3.0);
  for (int k = 0; k < 20; ++k) {
    const SE3 T_P_C =
        cameraOverPad(h(rng), Vec3(t(rng), t(rng), 0), y(rng), Vec3(0.3 * t(rng), 0.3 * t(rng), 0));
    const SE3 T_C_P = T_P_C.inverse();
    std::vector<Eigen::Vector2d> pad, img;
    std::array<Eigen::Vector2d, 4> px;
    for (size_t i = 0; i < 4; ++i) {
      const Vec3 p_C = T_C_P * Vec3(g.centres_P_m[i].x(), g.centres_P_m[i].y(), 0);
      pad.push_back(g.centres_P_m[i]);
      img.emplace_back(p_C.x() / p_C.z(), p_C.y() / p_C.z());
      px[i] = bookCamera().project(p_C);
    }
    const std::optional<SE3> est = poseFromHomography(*homographyDlt(pad, img));
    ASSERT_TRUE(est.has_value());
    EXPECT_LT((est->translation() - T_C_P.translation()).norm(), 1e-9);
    EXPECT_LT(logSO3(est->quaternion().conjugate() * T_C_P.quaternion()).norm(), 1e-9);
    for (PadPoseMethod m : {PadPoseMethod::kHomography, PadPoseMethod::kIppe}) {
      const std::optional<SE3> s = det.solvePose(px, m);
      ASSERT_TRUE(s.has_value());
      EXPECT_LT((s->inverse().translation() - T_P_C.translation()).norm(), 1e-6);
    }
  }
  EXPECT_FALSE(poseFromHomography(Eigen::Matrix3d::Zero()).has_value());
}

TEST(Parallelism, ZeroForARectangleAndTheSineOfTheAngleOtherwise) {
  // Image order 1 upper left, 2 upper right, 3 lower left, 4 lower right.
  EXPECT_NEAR(parallelismError({Eigen::Vector2d(0, 0), Eigen::Vector2d(4, 0), Eigen::Vector2d(0, 3),
                                Eigen::Vector2d(4, 3)}),
              0.0, 1e-15);
  // Rotated by any angle, still parallel (the printed slopes (6.2) would be infinite at 90 deg).
  const Eigen::Rotation2Dd r(M_PI / 2);
  EXPECT_NEAR(parallelismError({r * Eigen::Vector2d(0, 0), r * Eigen::Vector2d(4, 0),
                                r * Eigen::Vector2d(0, 3), r * Eigen::Vector2d(4, 3)}),
              0.0, 1e-12);
  // Lower side turned by 0.1 rad: the upper and lower sides are 0.1 rad apart; the left and
  // right ones only 0.02 / 3.4 rad.
  const Eigen::Vector2d d(std::cos(0.1), std::sin(0.1));
  EXPECT_NEAR(parallelismError({Eigen::Vector2d(0, 0), Eigen::Vector2d(4, 0), Eigen::Vector2d(0, 3),
                                Eigen::Vector2d(0, 3) + 4 * d}),
              std::sin(0.1), 1e-12);
}

// The ellipse-centre offset: zero for a fronto-parallel pad, growing with the tilt; with the
// exact ellipse centres as input, the bias-corrected pose is near exact and the uncorrected one
// is not.
TEST(CentroidBias, CorrectionRemovesThePerspectiveOffset) {
  const LandingPadDetector det(bookCamera());
  const LandingPadGeometry g;
  const SE3 level = cameraOverPad(1.0, Vec3::Zero(), 0.3);
  for (int i = 0; i < 4; ++i) {
    const Vec3 p = level.inverse() * Vec3(g.centres_P_m[static_cast<size_t>(i)].x(),
                                          g.centres_P_m[static_cast<size_t>(i)].y(), 0);
    EXPECT_LT((det.ellipseCentrePx(level.inverse(), i) - bookCamera().project(p)).norm(), 1e-9);
  }
  const SE3 T_P_C = cameraOverPad(0.8, Vec3(0.35, -0.2, 0), 0.4);
  const SE3 T_C_P = T_P_C.inverse();
  std::array<Eigen::Vector2d, 4> c;
  double offset = 0.0;
  for (size_t i = 0; i < 4; ++i) {
    c[i] = det.ellipseCentrePx(T_C_P, static_cast<int>(i));
    const Vec3 p = T_C_P * Vec3(g.centres_P_m[i].x(), g.centres_P_m[i].y(), 0);
    offset = std::max(offset, (c[i] - bookCamera().project(p)).norm());
  }
  EXPECT_GT(offset, 0.3);  // px, at 25 deg of tilt and 0.8 m
  const PadObservation with = det.poseFromCentroids(c, 0, true);
  const PadObservation without = det.poseFromCentroids(c, 0, false);
  ASSERT_EQ(with.status, VisionStatus::kOk);
  ASSERT_EQ(without.status, VisionStatus::kOk);
  const double e_with = (with.T_P_C.translation() - T_P_C.translation()).norm();
  const double e_without = (without.T_P_C.translation() - T_P_C.translation()).norm();
  std::printf("bias %.3f px: position error %.4f mm corrected, %.4f mm not\n", offset, 1e3 * e_with,
              1e3 * e_without);
  EXPECT_LT(e_with, 0.1 * e_without);
  EXPECT_LT(e_with, 2e-4);
}

// First-order covariance of the camera's position against Monte Carlo with the same pixel noise,
// for the book's homography path (the default). Not for IPPE: it returns the better of the two
// planar solutions, which for the pad's four points in near-level views are close, so noise
// flips the choice and the spread is not the linearised one (measured here: Monte Carlo /
// first-order variance 0.70 to 1.14 per axis; docs/results/pad_flow.md).
TEST(PadCovariance, FirstOrderMatchesMonteCarlo) {
  PadDetectorOptions o;
  o.centroid_sigma_px = 0.3;
  for (PadPoseMethod m : {PadPoseMethod::kHomography}) {
    PadDetectorOptions om = o;
    om.pose_method = m;
    const LandingPadDetector d(bookCamera(), om);
    const SE3 T_P_C = cameraOverPad(1.5, Vec3(0.06, -0.04, 0), 0.7, Vec3(0.1, -0.05, 0));
    std::array<Eigen::Vector2d, 4> c;
    for (size_t i = 0; i < 4; ++i) c[i] = d.ellipseCentrePx(T_P_C.inverse(), static_cast<int>(i));
    const PadObservation ref = d.poseFromCentroids(c, 0, true);
    ASSERT_EQ(ref.status, VisionStatus::kOk);
    const test::PadPositionSpread mc = test::padPositionSpread(d, c, o.centroid_sigma_px, 3000, 11);
    ASSERT_EQ(mc.not_ok, 0);
    const Eigen::Matrix3d& cov = mc.cov;
    const Vec3& mean = mc.mean;
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(cov(i, i) / ref.p_P_C_cov_m2(i, i), 1.0, 0.12)
          << "method " << static_cast<int>(m) << " axis " << i;
    }
    EXPECT_NEAR(cov.trace() / ref.p_P_C_cov_m2.trace(), 1.0, 0.1);
    EXPECT_LT((mean - T_P_C.translation()).norm(), 3.0 * std::sqrt(ref.p_P_C_cov_m2.trace()));
  }
}

TEST(DownCameraConfig, ShippedFileEqualsTheDefaultsAndKeysAreStrict) {
  const std::string path = std::string(QUADVIO_SOURCE_DIR) + "/config/frontend/down_camera.yaml";
  const LandingPadTrackerOptions file = LandingPadTrackerOptions::loadFile(path);
  std::ostringstream a, b;
  a << file;
  b << LandingPadTrackerOptions();
  EXPECT_EQ(a.str(), b.str());
  // What operator<< prints loads back to the same options.
  const LandingPadTrackerOptions again = LandingPadTrackerOptions::fromConfig(
      ConfigNode::fromString(a.str(), "printed.yaml").child("down_camera"));
  std::ostringstream c;
  c << again;
  EXPECT_EQ(c.str(), a.str());
  EXPECT_THROW(LandingPadTrackerOptions::fromConfig(
                   ConfigNode::fromString("flow: {max_featurs: 3}", "bad.yaml")),
               ConfigError);
  EXPECT_THROW(LandingPadTrackerOptions::fromConfig(
                   ConfigNode::fromString("pad: {pose_method: dlt}", "bad.yaml")),
               ConfigError);
  EXPECT_THROW(LandingPadTrackerOptions::fromConfig(ConfigNode::fromString(
                   "pad: {circle_radii_m: [0.08, 0.07, 0.06, 0.05]}", "bad.yaml")),
               ConfigError);
  EXPECT_THROW(LandingPadTrackerOptions::fromConfig(
                   ConfigNode::fromString("tracker: {max_prediction_s: -1}", "bad.yaml")),
               ConfigError);
  const LandingPadTrackerOptions changed = LandingPadTrackerOptions::fromConfig(
      ConfigNode::fromString("pad: {pose_method: ippe, parallelism_epsilon: 0.05}\n"
                             "flow: {compensate_rotation: false}",
                             "ok.yaml"));
  EXPECT_EQ(changed.pad.pose_method, PadPoseMethod::kIppe);
  EXPECT_EQ(changed.pad.parallelism_epsilon, 0.05);
  EXPECT_FALSE(changed.flow.compensate_rotation);
}

// Bad input: black, saturated, textureless, noise and pad-free frames give kLost (never a NaN
// or a throw).
TEST(PadDetector, BadInputIsLostNeverNaN) {
  const LandingPadDetector det(bookCamera());
  std::mt19937 rng(2);
  std::vector<std::uint8_t> noise(640 * 480);
  for (auto& p : noise) p = static_cast<std::uint8_t>(rng() & 0xff);
  // Pad-free: random light and dark rectangles (squares and strips, no circles).
  cv::Mat rects(480, 640, CV_8UC1, cv::Scalar(128));
  for (int k = 0; k < 60; ++k) {
    const int x = static_cast<int>(rng() % 600), y = static_cast<int>(rng() % 440);
    cv::rectangle(
        rects, cv::Rect(x, y, 10 + static_cast<int>(rng() % 60), 10 + static_cast<int>(rng() % 60)),
        cv::Scalar(static_cast<double>(rng() % 256)), -1);
  }
  const std::vector<GrayImage> frames = {
      GrayImage{},
      gray(640, 480, std::vector<std::uint8_t>(640 * 480, 0)),
      gray(640, 480, std::vector<std::uint8_t>(640 * 480, 255)),
      gray(640, 480, std::vector<std::uint8_t>(640 * 480, 128)),
      gray(640, 480, noise),
      gray(640, 480, std::vector<std::uint8_t>(rects.data, rects.data + 640 * 480)),
      gray(320, 240, std::vector<std::uint8_t>(320 * 240, 128))};
  for (size_t i = 0; i < frames.size(); ++i) {
    const PadObservation obs = det.detect(frames[i], 5);
    EXPECT_EQ(obs.status, VisionStatus::kLost) << i;
    EXPECT_TRUE(obs.T_P_C.translation().allFinite());
    EXPECT_TRUE(obs.p_P_C_cov_m2.allFinite());
    EXPECT_NE(det.lastRejection(), PadRejection::kNone);
  }
}

// Four drawn dark discs of the pad's radii on a light ground, seen straight from above:
// detected, ordered by radius, and the pose matches the geometry; shuffled radii (not the pad's
// layout) are rejected.
TEST(PadDetector, DrawnPadFromAbove) {
  const calib::PinholeRadtan cam = bookCamera();
  const LandingPadDetector det(cam);
  const LandingPadGeometry g;
  const SE3 T_P_C = cameraOverPad(1.2, Vec3::Zero(), 0.2, Vec3(0.02, -0.03, 0));
  auto draw = [&](const std::array<double, 4>& radii) {
    cv::Mat img(480, 640, CV_8UC1, cv::Scalar(60));
    cv::Mat big(480 * 8, 640 * 8, CV_8UC1, cv::Scalar(230));
    cv::Mat small;
    for (size_t i = 0; i < 4; ++i) {
      const Vec3 p = T_P_C.inverse() * Vec3(g.centres_P_m[i].x(), g.centres_P_m[i].y(), 0);
      const Eigen::Vector2d px = cam.project(p);
      const double r = radii[i] * cam.fx / p.z();
      // 8x supersampled: small pixel i is the mean of big pixels 8i .. 8i + 7 (centre 8i + 3.5).
      cv::circle(big, cv::Point(cvRound((8 * px.x() + 3.5) * 16), cvRound((8 * px.y() + 3.5) * 16)),
                 cvRound(r * 8 * 16), cv::Scalar(20), -1, cv::LINE_AA, 4);
    }
    cv::resize(big, small, img.size(), 0, 0, cv::INTER_AREA);
    return gray(640, 480, std::vector<std::uint8_t>(small.data, small.data + 640 * 480));
  };
  const PadObservation obs = det.detect(draw(g.radii_m), 1);
  ASSERT_EQ(obs.status, VisionStatus::kOk) << toString(det.lastRejection());
  EXPECT_LT((obs.T_P_C.translation() - T_P_C.translation()).norm(), 0.005);
  for (size_t i = 0; i < 4; ++i) {
    const Vec3 p = T_P_C.inverse() * Vec3(g.centres_P_m[i].x(), g.centres_P_m[i].y(), 0);
    EXPECT_LT((obs.centroids_px[i] - cam.project(p)).norm(), 0.2) << i;
  }
  // Radii swapped between circles 1 and 4: the radius order no longer matches the layout.
  const PadObservation bad =
      det.detect(draw({g.radii_m[3], g.radii_m[1], g.radii_m[2], g.radii_m[0]}), 1);
  EXPECT_EQ(bad.status, VisionStatus::kLost);
  EXPECT_EQ(det.lastRejection(), PadRejection::kNoValidLayout);
}

}  // namespace
