#include "quadvio/frontend/road_detector.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::frontend {

namespace {

constexpr double kDeg = M_PI / 180.0;

/// An edge in the level image with its polarity along n: +1 the mask rises (a band starts),
/// -1 it falls (a band ends).
struct Edge {
  double offset_px;  ///< n . p - n . c: signed distance from the principal point
  Eigen::Vector2d n;
  double weight;
  int polarity;
};

struct Band {
  double lo_px, hi_px;
  Eigen::Vector2d n;
  double weight;
  double centre() const { return 0.5 * (lo_px + hi_px); }
  double width() const { return hi_px - lo_px; }
};

/// Mean of a mask (reduced image) at points along a raw line, shifted by `shift` along its normal;
/// -1 when no point falls inside.
double maskAlong(const cv::Mat& mask, const Eigen::Vector2d& n, double rho, double shift) {
  const Eigen::Vector2d t(-n.y(), n.x());
  const Eigen::Vector2d c(0.5 * (mask.cols - 1), 0.5 * (mask.rows - 1));
  const Eigen::Vector2d foot = c + (rho - n.dot(c)) * n;
  const double half = 0.5 * std::hypot(mask.cols, mask.rows);
  double sum = 0.0;
  int count = 0;
  for (int k = -24; k <= 24; ++k) {
    const Eigen::Vector2d p = foot + (half * k / 24.0) * t + shift * n;
    const int x = static_cast<int>(std::lround(p.x()));
    const int y = static_cast<int>(std::lround(p.y()));
    if (x < 0 || y < 0 || x >= mask.cols || y >= mask.rows) continue;
    sum += mask.at<std::uint8_t>(y, x);
    ++count;
  }
  return count > 0 ? sum / count : -1.0;
}

}  // namespace

RoadDetectorOptions RoadDetectorOptions::fromConfig(const ConfigNode& node) {
  node.requireOnlyKeys({"tau_r", "tau_b", "gaussian_sigma_px", "downsample", "hough_votes",
                        "hough_theta_deg", "max_angle_deg", "parallel_deg", "merge_px",
                        "border_ratio", "barrier_ratio", "ratio_tolerance", "min_omega_px"});
  const RoadDetectorOptions d;
  RoadDetectorOptions o;
  o.tau_r = static_cast<int>(node.getIntOr("tau_r", d.tau_r, 1, 254));
  o.tau_b = static_cast<int>(node.getIntOr("tau_b", d.tau_b, 1, 254));
  o.gaussian_sigma_px = node.getDoubleOr("gaussian_sigma_px", d.gaussian_sigma_px, 0.0, 10.0);
  o.downsample = static_cast<int>(node.getIntOr("downsample", d.downsample, 1, 2));
  o.hough_votes = static_cast<int>(node.getIntOr("hough_votes", d.hough_votes, 5, 10000));
  o.hough_theta_deg = node.getDoubleOr("hough_theta_deg", d.hough_theta_deg, 0.05, 5.0);
  o.max_angle_deg = node.getDoubleOr("max_angle_deg", d.max_angle_deg, 1.0, 89.0);
  o.parallel_deg = node.getDoubleOr("parallel_deg", d.parallel_deg, 0.1, 30.0);
  o.merge_px = node.getDoubleOr("merge_px", d.merge_px, 0.0, 50.0);
  o.border_ratio = node.getDoubleOr("border_ratio", d.border_ratio, 1e-3, 1.0);
  o.barrier_ratio = node.getDoubleOr("barrier_ratio", d.barrier_ratio, 1e-3, 1.0);
  o.ratio_tolerance = node.getDoubleOr("ratio_tolerance", d.ratio_tolerance, 0.01, 0.99);
  o.min_omega_px = node.getDoubleOr("min_omega_px", d.min_omega_px, 1.0, 10000.0);
  return o;
}

RoadDetectorOptions RoadDetectorOptions::loadFile(const std::string& path) {
  return fromConfig(ConfigNode::loadFileSection(path, "road_detector"));
}

RoadDetector::RoadDetector(const calib::PinholeRadtan& camera, const RoadDetectorOptions& options)
    : camera_(camera), options_(options) {
  if (camera_.width <= 0 || camera_.height <= 0 || !(camera_.fx > 0.0)) {
    throw Error("RoadDetector: the camera needs a positive size and focal length");
  }
  if (options_.downsample != 1 && options_.downsample != 2) {
    throw Error("RoadDetector: downsample must be 1 or 2");
  }
}

Mat3 RoadDetector::levelRotation(const Mat3& R_W_B, const Mat3& R_B_C) {
  const double yaw = std::atan2(R_W_B(1, 0), R_W_B(0, 0));
  const Mat3 R_W_L = Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix() * R_B_C;
  return R_W_L.transpose() * (R_W_B * R_B_C);
}

RoadObservation RoadDetector::detect(Timestamp t_ns, const RgbImage& image,
                                     const std::optional<Mat3>& R_L_C) {
  RoadObservation obs;
  obs.t_ns = t_ns;
  obs.levelled = R_L_C.has_value();
  obs.f_px = camera_.fx;
  if (R_L_C) obs.R_L_C = *R_L_C;
  lines_.clear();
  const int w = camera_.width, h = camera_.height;
  if (image.empty() || image.width != w || image.height != h ||
      image.pixels->size() != 3 * static_cast<size_t>(w) * h) {
    obs.problem = RoadProblem::kNoImage;
    return obs;
  }
  // §6.3.3.1: segmentation in RGB. A pixel is red when R exceeds both other channels by tau_r,
  // blue when B exceeds both by tau_b; at 1/downsample of the resolution (2x2 means).
  const int s = options_.downsample;
  const int rw = w / s, rh = h / s;
  cv::Mat red(rh, rw, CV_8U), blue(rh, rw, CV_8U);
  const std::uint8_t* px = image.pixels->data();
  const size_t stride = 3 * static_cast<size_t>(w);
  for (int y = 0; y < rh; ++y) {
    std::uint8_t* rr = red.ptr<std::uint8_t>(y);
    std::uint8_t* br = blue.ptr<std::uint8_t>(y);
    for (int x = 0; x < rw; ++x) {
      int R = 0, G = 0, B = 0;
      for (int dy = 0; dy < s; ++dy) {
        const std::uint8_t* p = px + (static_cast<size_t>(s * y + dy)) * stride + 3 * s * x;
        for (int dx = 0; dx < s; ++dx, p += 3) {
          R += p[0];
          G += p[1];
          B += p[2];
        }
      }
      const int n = s * s;
      rr[x] = R - std::max(G, B) > options_.tau_r * n ? 255 : 0;
      br[x] = B - std::max(R, G) > options_.tau_b * n ? 255 : 0;
    }
  }
  // Gaussian filtering of the masks, then their edges and the Hough transform.
  if (options_.gaussian_sigma_px > 0.0) {
    const double sigma = options_.gaussian_sigma_px / s;
    const int k = 2 * static_cast<int>(std::ceil(3.0 * sigma)) + 1;
    cv::GaussianBlur(red, red, cv::Size(k, k), sigma);
    cv::GaussianBlur(blue, blue, cv::Size(k, k), sigma);
  }
  const Eigen::Vector2d c(camera_.cx, camera_.cy);
  const double f = camera_.fx;
  const double max_angle = options_.max_angle_deg * kDeg;
  std::vector<Edge> edges[2];  // [0] red, [1] blue
  double best_votes = 0.0;
  Eigen::Vector2d n_best = Eigen::Vector2d::Zero();
  for (int colour = 0; colour < 2; ++colour) {
    const cv::Mat& mask = colour == 0 ? red : blue;
    cv::Mat edge_img;
    cv::Canny(mask, edge_img, 60, 120);
    std::vector<cv::Vec3f> hough;
    cv::HoughLines(edge_img, hough, 1.0, options_.hough_theta_deg * kDeg, options_.hough_votes);
    for (const cv::Vec3f& l : hough) {
      // Reduced image: x cos(theta) + y sin(theta) = rho; its pixel (x, y) is the mean of the
      // full-resolution pixels s x .. s x + s - 1, centred at s x + (s - 1) / 2.
      Eigen::Vector2d n_r(std::cos(l[1]), std::sin(l[1]));
      double rho_r = l[0];
      const int polarity_raw = [&] {
        const double up = maskAlong(mask, n_r, rho_r, 2.0),
                     down = maskAlong(mask, n_r, rho_r, -2.0);
        if (up < 0.0 || down < 0.0) return 0;
        return up > down + 40.0 ? 1 : (down > up + 40.0 ? -1 : 0);
      }();
      if (polarity_raw == 0) continue;
      const double rho_full = s * rho_r + 0.5 * (s - 1) * (n_r.x() + n_r.y());
      // Two points of the line in the real image, moved to the level camera.
      const Eigen::Vector2d t(-n_r.y(), n_r.x());
      const Eigen::Vector2d foot = c + (rho_full - n_r.dot(c)) * n_r;
      Eigen::Vector2d q[2];
      bool ok = true;
      for (int k = 0; k < 2; ++k) {
        const Eigen::Vector2d p = foot + (k == 0 ? -200.0 : 200.0) * t;
        const std::optional<Vec3> b = camera_.unproject(p);
        if (!b) {
          ok = false;
          break;
        }
        const Vec3 bl = R_L_C ? Vec3(*R_L_C * *b) : *b;
        if (!(bl.z() > 1e-6)) {
          ok = false;
          break;
        }
        q[k] = c + f * Eigen::Vector2d(bl.x() / bl.z(), bl.y() / bl.z());
      }
      if (!ok) continue;
      const Eigen::Vector2d tl = (q[1] - q[0]).normalized();
      Eigen::Vector2d n(tl.y(), -tl.x());
      // The same side as the raw normal, so that the polarity keeps its meaning.
      if (n.dot(n_r) < 0.0) n = -n;
      int polarity = polarity_raw;
      // Orient n towards the image's +x (the road's left-to-right when |angle| < 90 deg).
      if (n.x() < 0.0) {
        n = -n;
        polarity = -polarity;
      }
      const double angle = std::atan2(n.y(), n.x());
      if (std::abs(angle) > max_angle) continue;
      const double rho = n.dot(q[0]);
      RoadLine rl;
      rl.n = n;
      rl.rho_px = rho;
      rl.votes = static_cast<int>(l[2]);
      rl.red = colour == 0;
      lines_.push_back(rl);
      edges[colour].push_back({rho - n.dot(c), n, static_cast<double>(l[2]), polarity});
      if (l[2] > best_votes) {
        best_votes = l[2];
        n_best = n;
      }
    }
  }
  if (best_votes <= 0.0) {
    obs.problem = RoadProblem::kNoRoad;
    return obs;
  }
  // The road's lines are parallel to the strongest one; nearby lines are one edge.
  const double cos_parallel = std::cos(options_.parallel_deg * kDeg);
  std::vector<Band> bands[2];
  for (int colour = 0; colour < 2; ++colour) {
    std::vector<Edge> kept;
    for (const Edge& e : edges[colour]) {
      if (e.n.dot(n_best) >= cos_parallel) kept.push_back(e);
    }
    std::sort(kept.begin(), kept.end(),
              [](const Edge& a, const Edge& b) { return a.offset_px < b.offset_px; });
    std::vector<Edge> merged;
    for (const Edge& e : kept) {
      if (!merged.empty() && merged.back().polarity == e.polarity &&
          e.offset_px - merged.back().offset_px <= options_.merge_px) {
        Edge& m = merged.back();
        const double wsum = m.weight + e.weight;
        m.offset_px = (m.offset_px * m.weight + e.offset_px * e.weight) / wsum;
        m.n = (m.n * m.weight + e.n * e.weight).normalized();
        m.weight = wsum;
        continue;
      }
      merged.push_back(e);
    }
    // A band: a rising edge followed by a falling one.
    for (size_t i = 0; i + 1 < merged.size(); ++i) {
      if (merged[i].polarity > 0 && merged[i + 1].polarity < 0) {
        bands[colour].push_back({merged[i].offset_px, merged[i + 1].offset_px,
                                 (merged[i].n + merged[i + 1].n).normalized(),
                                 std::min(merged[i].weight, merged[i + 1].weight)});
        ++i;
      }
    }
  }
  std::vector<Band>& reds = bands[0];
  std::vector<Band>& blues = bands[1];
  if (reds.empty()) {
    obs.problem = blues.empty() ? RoadProblem::kNoRoad : RoadProblem::kInconsistent;
    return obs;
  }
  // The barrier: the strongest blue band; the borders: the red bands nearest to it on each side.
  const Band* barrier = nullptr;
  for (const Band& b : blues) {
    if (!barrier || b.weight > barrier->weight) barrier = &b;
  }
  const Band* left = nullptr;
  const Band* right = nullptr;
  if (barrier) {
    for (const Band& r : reds) {
      if (r.centre() < barrier->centre()) {
        if (!left || r.centre() > left->centre()) left = &r;
      } else if (!right || r.centre() < right->centre()) {
        right = &r;
      }
    }
  } else if (reds.size() >= 2) {
    // No barrier: the two strongest red bands, in order.
    std::vector<const Band*> by_weight;
    for (const Band& r : reds) by_weight.push_back(&r);
    std::sort(by_weight.begin(), by_weight.end(),
              [](const Band* a, const Band* b) { return a->weight > b->weight; });
    left = by_weight[0];
    right = by_weight[1];
    if (left->centre() > right->centre()) std::swap(left, right);
  }
  obs.borders_seen = (left ? 1 : 0) + (right ? 1 : 0);
  obs.barrier_seen = barrier != nullptr;
  if (obs.borders_seen == 0) {
    obs.problem = RoadProblem::kInconsistent;
    return obs;
  }
  // (6.109)-(6.111), and the fallbacks on half the road: the barrier lies half way between the
  // borders' centre lines.
  double omega = 0.0, centre = 0.0;
  if (left && right) {
    omega = right->centre() - left->centre();
    centre = barrier ? barrier->centre() : 0.5 * (left->centre() + right->centre());
    obs.problem = barrier ? RoadProblem::kNone : RoadProblem::kNoBarrier;
  } else if (barrier) {
    const Band* one = left ? left : right;
    omega = 2.0 * std::abs(barrier->centre() - one->centre());
    centre = barrier->centre();
    obs.problem = RoadProblem::kOneBorder;
  } else {
    obs.problem = RoadProblem::kOneBorder;  // one red band and nothing else: no scale
    return obs;
  }
  // Consistency with the road's layout: widths in proportion to omega, the barrier half way.
  const auto widthOk = [&](const Band* b, double ratio) {
    if (!b) return true;
    const double expected = ratio * omega;
    return std::abs(b->width() - expected) <= options_.ratio_tolerance * expected;
  };
  const bool layout_ok =
      omega >= options_.min_omega_px && widthOk(left, options_.border_ratio) &&
      widthOk(right, options_.border_ratio) && widthOk(barrier, options_.barrier_ratio) &&
      (!(left && right && barrier) ||
       std::abs(barrier->centre() - 0.5 * (left->centre() + right->centre())) < 0.1 * omega);
  if (!layout_ok) {
    obs.problem = RoadProblem::kInconsistent;
    obs.borders_seen = 0;
    obs.barrier_seen = false;
    return obs;
  }
  if (left) {
    obs.x_l1_px = left->lo_px;
    obs.x_l2_px = left->hi_px;
  }
  if (right) {
    obs.x_r1_px = right->lo_px;
    obs.x_r2_px = right->hi_px;
  }
  if (barrier) {
    obs.x_min_px = barrier->lo_px;
    obs.x_max_px = barrier->hi_px;
  }
  // The road's direction: the mean normal of the bands used, weighted by their votes.
  Eigen::Vector2d n_road = Eigen::Vector2d::Zero();
  for (const Band* b : {left, right, barrier}) {
    if (b) n_road += b->weight * b->n;
  }
  n_road.normalize();
  obs.omega_px = omega;
  obs.inv_omega_1_px = 1.0 / omega;
  obs.varsigma_px = -centre;
  obs.road_angle_rad = std::atan2(n_road.y(), n_road.x());
  obs.status = obs.problem == RoadProblem::kNone ? VisionStatus::kOk : VisionStatus::kDegraded;
  return obs;
}

}  // namespace quadvio::frontend
