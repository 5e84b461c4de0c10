#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "quadvio/core/error.hpp"
#include "quadvio/frontend/detector.hpp"
#include "test_util.hpp"

using namespace quadvio;

TEST(Detector, QuadrantsSpacingAndBorderOnRealImage) {
  const std::string path =
      quadvio::test::microDataset() + "/mav0/cam0/data/1403715273262142976.png";
  QUADVIO_REQUIRE_DATA(path);
  const cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(img.empty());
  frontend::DetectorOptions o;
  o.max_corners_per_quadrant = 40;
  o.max_features_per_quadrant = 0;  // every candidate
  const auto pts = frontend::detectQuadrantCorners(img, o);
  int per_quadrant[4] = {0, 0, 0, 0};
  for (const auto& p : pts) {
    EXPECT_GE(p.x, o.border_px);
    EXPECT_GE(p.y, o.border_px);
    EXPECT_LE(p.x, img.cols - 1 - o.border_px);
    EXPECT_LE(p.y, img.rows - 1 - o.border_px);
    per_quadrant[(p.x >= img.cols / 2 ? 1 : 0) + (p.y >= img.rows / 2 ? 2 : 0)]++;
  }
  for (int q = 0; q < 4; ++q) {
    EXPECT_GT(per_quadrant[q], 10) << "quadrant " << q;  // the room is textured everywhere
    EXPECT_LE(per_quadrant[q], 40 + 2);                  // a refined corner may cross a seam
  }
  for (size_t i = 0; i < pts.size(); ++i)
    for (size_t j = i + 1; j < pts.size(); ++j)
      EXPECT_GE(cv::norm(pts[i] - pts[j]), o.min_distance_px);
}

TEST(Detector, ExistingFeaturesAreAvoidedAndRunIsDeterministic) {
  cv::Mat img(240, 320, CV_8UC1);
  cv::randu(img, 0, 255);
  cv::GaussianBlur(img, img, cv::Size(5, 5), 1.5);
  frontend::DetectorOptions o;
  const auto a = frontend::detectQuadrantCorners(img, o);
  const auto b = frontend::detectQuadrantCorners(img, o);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i], b[i]);
  ASSERT_GT(a.size(), 20u);
  const std::vector<cv::Point2f> existing(a.begin(), a.begin() + 10);
  for (const auto& p : frontend::detectQuadrantCorners(img, o, existing))
    for (const auto& e : existing) EXPECT_GE(cv::norm(p - e), o.min_distance_px);
}

TEST(Detector, RejectsBadImages) {
  frontend::DetectorOptions o;
  EXPECT_THROW(frontend::detectQuadrantCorners(cv::Mat(), o), Error);
  EXPECT_THROW(frontend::detectQuadrantCorners(cv::Mat(10, 10, CV_32F), o), Error);
  EXPECT_TRUE(frontend::detectQuadrantCorners(cv::Mat(10, 10, CV_8UC1, cv::Scalar(0)), o).empty());
}

TEST(Detector, KeepsTheBestCandidatesUpToTheQuadrantCap) {
  const std::string path =
      quadvio::test::microDataset() + "/mav0/cam0/data/1403715273262142976.png";
  QUADVIO_REQUIRE_DATA(path);
  const cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(img.empty());
  frontend::DetectorOptions all;
  all.max_features_per_quadrant = 0;
  frontend::DetectorOptions capped = all;
  capped.max_features_per_quadrant = 30;
  const auto every = frontend::detectQuadrantCorners(img, all);
  const auto best = frontend::detectQuadrantCorners(img, capped);
  auto quadrant = [&](const cv::Point2f& p) {
    return (p.x >= img.cols / 2 ? 1 : 0) + (p.y >= img.rows / 2 ? 2 : 0);
  };
  int count[4] = {0, 0, 0, 0}, count_all[4] = {0, 0, 0, 0};
  for (const auto& p : best) ++count[quadrant(p)];
  for (const auto& p : every) ++count_all[quadrant(p)];
  for (int q = 0; q < 4; ++q) {
    EXPECT_LE(count[q], 30) << "quadrant " << q;
    EXPECT_EQ(count[q], std::min(30, count_all[q])) << "quadrant " << q;
  }
  // The capped set is the best-first prefix of each quadrant's candidates.
  for (size_t i = 0; i < 10 && i < best.size(); ++i) EXPECT_EQ(best[i], every[i]);
  // Existing features count against the cap: a full quadrant gets nothing new.
  std::vector<cv::Point2f> existing;
  for (const auto& p : best)
    if (quadrant(p) == 0) existing.push_back(p);
  for (const auto& p : frontend::detectQuadrantCorners(img, capped, existing))
    EXPECT_NE(quadrant(p), 0);
}
