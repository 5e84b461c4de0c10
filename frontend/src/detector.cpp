#include "quadvio/frontend/detector.hpp"

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::frontend {

DetectorOptions DetectorOptions::fromConfig(const ConfigNode& n) {
  n.requireOnlyKeys({"max_corners_per_quadrant", "quality_level", "min_distance_px", "block_size",
                     "border_px", "min_eigen_value", "max_features_per_quadrant"});
  const DetectorOptions d;
  DetectorOptions o;
  o.max_corners_per_quadrant = static_cast<int>(
      n.getIntOr("max_corners_per_quadrant", d.max_corners_per_quadrant, 1, 10000));
  o.quality_level = n.getDoubleOr("quality_level", d.quality_level, 1e-6, 1.0);
  o.min_distance_px = n.getDoubleOr("min_distance_px", d.min_distance_px, 0.0, 1000.0);
  o.block_size = static_cast<int>(n.getIntOr("block_size", d.block_size, 3, 31));
  o.border_px = static_cast<int>(n.getIntOr("border_px", d.border_px, 0, 1000));
  o.min_eigen_value = n.getDoubleOr("min_eigen_value", d.min_eigen_value, 0.0, 1e6);
  o.max_features_per_quadrant = static_cast<int>(
      n.getIntOr("max_features_per_quadrant", d.max_features_per_quadrant, 0, 100000));
  return o;
}

std::ostream& operator<<(std::ostream& os, const DetectorOptions& o) {
  return os << "detector: {max_corners_per_quadrant: " << o.max_corners_per_quadrant
            << ", quality_level: " << o.quality_level << ", min_distance_px: " << o.min_distance_px
            << ", block_size: " << o.block_size << ", border_px: " << o.border_px
            << ", min_eigen_value: " << o.min_eigen_value
            << ", max_features_per_quadrant: " << o.max_features_per_quadrant << "}";
}

double structureMinEigenvalue(const cv::Mat& gray, const cv::Point2f& p, int r) {
  const int cx = cvRound(p.x), cy = cvRound(p.y);
  if (cx - r - 1 < 0 || cy - r - 1 < 0 || cx + r + 1 >= gray.cols || cy + r + 1 >= gray.rows) {
    return 0.0;
  }
  double sxx = 0, syy = 0, sxy = 0;
  for (int y = cy - r; y <= cy + r; ++y) {
    const std::uint8_t* row = gray.ptr<std::uint8_t>(y);
    const std::uint8_t* up = gray.ptr<std::uint8_t>(y - 1);
    const std::uint8_t* down = gray.ptr<std::uint8_t>(y + 1);
    for (int x = cx - r; x <= cx + r; ++x) {
      const double gx = 0.5 * (row[x + 1] - row[x - 1]);
      const double gy = 0.5 * (down[x] - up[x]);
      sxx += gx * gx;
      syy += gy * gy;
      sxy += gx * gy;
    }
  }
  const double n = (2.0 * r + 1) * (2.0 * r + 1);
  sxx /= n;
  syy /= n;
  sxy /= n;
  // Smaller root of the 2x2 symmetric eigenproblem.
  return 0.5 * (sxx + syy - std::sqrt((sxx - syy) * (sxx - syy) + 4.0 * sxy * sxy));
}

std::vector<cv::Point2f> detectQuadrantCorners(const cv::Mat& gray, const DetectorOptions& o,
                                               const std::vector<cv::Point2f>& existing) {
  if (gray.empty() || gray.type() != CV_8UC1) {
    throw Error("detectQuadrantCorners: expected a non-empty 8-bit single-channel image");
  }
  const int b = o.border_px;
  if (gray.cols <= 2 * b || gray.rows <= 2 * b) return {};
  const int hw = gray.cols / 2, hh = gray.rows / 2;
  auto quadrantOf = [&](const cv::Point2f& p) { return (p.x >= hw ? 1 : 0) + (p.y >= hh ? 2 : 0); };
  const cv::Rect quadrants[4] = {{0, 0, hw, hh},
                                 {hw, 0, gray.cols - hw, hh},
                                 {0, hh, hw, gray.rows - hh},
                                 {hw, hh, gray.cols - hw, gray.rows - hh}};
  // How many new features each quadrant may take (§7.1.4.1 detects per quadrant; a quadrant that
  // is already full is not searched).
  int room[4];
  int existing_in[4] = {0, 0, 0, 0};
  for (const auto& p : existing) ++existing_in[quadrantOf(p)];
  bool any_room = false;
  for (int q = 0; q < 4; ++q) {
    room[q] = o.max_features_per_quadrant > 0 ? o.max_features_per_quadrant - existing_in[q]
                                              : o.max_corners_per_quadrant;
    any_room = any_room || room[q] > 0;
  }
  if (!any_room) return {};
  // Mask out the border and a disc around every existing feature.
  cv::Mat mask(gray.size(), CV_8UC1, cv::Scalar(0));
  mask(cv::Rect(b, b, gray.cols - 2 * b, gray.rows - 2 * b)).setTo(255);
  for (const auto& p : existing) {
    cv::circle(mask, cv::Point(cvRound(p.x), cvRound(p.y)), static_cast<int>(o.min_distance_px),
               cv::Scalar(0), cv::FILLED);
  }
  // Up to max_corners_per_quadrant candidates per quadrant that has room, best first.
  std::vector<cv::Point2f> all;
  std::vector<int> quadrant_of_candidate;
  for (int q = 0; q < 4; ++q) {
    if (room[q] <= 0) continue;
    std::vector<cv::Point2f> corners;
    cv::goodFeaturesToTrack(gray(quadrants[q]), corners, o.max_corners_per_quadrant,
                            o.quality_level, o.min_distance_px, mask(quadrants[q]), o.block_size);
    for (auto& c : corners) {
      all.emplace_back(c.x + static_cast<float>(quadrants[q].x),
                       c.y + static_cast<float>(quadrants[q].y));
      quadrant_of_candidate.push_back(q);
    }
  }
  // Sub-pixel refinement first; a corner that the refinement drags further than 1.5 px is not a
  // clean corner, so it keeps its integer position rather than wander onto a neighbour.
  if (!all.empty()) {
    std::vector<cv::Point2f> refined = all;
    cv::cornerSubPix(gray, refined, cv::Size(5, 5), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 20, 0.01));
    for (size_t i = 0; i < all.size(); ++i) {
      if (cv::norm(refined[i] - all[i]) <= 1.5) all[i] = refined[i];
    }
  }
  // Then enforce the promises: inside the border, and min_distance from every kept feature and
  // every existing one, also across quadrant seams, and no more than each quadrant's room (the
  // candidates come best first: the best are kept; deterministic).
  std::vector<cv::Point2f> kept;
  const double d2 = o.min_distance_px * o.min_distance_px;
  auto tooClose = [&](const cv::Point2f& p, const std::vector<cv::Point2f>& others) {
    for (const auto& k : others) {
      const double dx = p.x - k.x, dy = p.y - k.y;
      if (dx * dx + dy * dy < d2) return true;
    }
    return false;
  };
  for (size_t i = 0; i < all.size(); ++i) {
    const cv::Point2f& p = all[i];
    int& left = room[quadrant_of_candidate[i]];
    if (left <= 0) continue;
    if (o.min_eigen_value > 0.0 && structureMinEigenvalue(gray, p, 3) < o.min_eigen_value) continue;
    if (p.x < b || p.y < b || p.x > gray.cols - 1 - b || p.y > gray.rows - 1 - b) continue;
    if (tooClose(p, kept) || tooClose(p, existing)) continue;
    kept.push_back(p);
    --left;
  }
  return kept;
}

}  // namespace quadvio::frontend
