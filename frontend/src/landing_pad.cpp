#include "quadvio/frontend/landing_pad.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::frontend {

namespace {

const char* poseMethodName(PadPoseMethod m) {
  return m == PadPoseMethod::kIppe ? "ippe" : "homography";
}

cv::Mat asMat(const GrayImage& img) {
  return cv::Mat(img.height, img.width, CV_8UC1,
                 const_cast<std::uint8_t*>(img.pixels->data()));  // read only below
}

bool usable(const GrayImage& img) {
  return !img.empty() && img.pixels->size() == static_cast<size_t>(img.width) * img.height;
}

// Signed area of the polygon (shoelace), positive when counter-clockwise in a y-up frame.
double signedArea(const std::array<Eigen::Vector2d, 4>& q) {
  double a = 0.0;
  for (size_t i = 0; i < 4; ++i) {
    const Eigen::Vector2d& p = q[i];
    const Eigen::Vector2d& r = q[(i + 1) % 4];
    a += p.x() * r.y() - r.x() * p.y();
  }
  return 0.5 * a;
}

// The quadrilateral 1-2-4-3 (the rectangle's corners in order round it) is convex and wound with
// sign `sign` (+1 or -1).
bool convexWithWinding(const std::array<Eigen::Vector2d, 4>& c, double sign) {
  const std::array<Eigen::Vector2d, 4> q = {c[0], c[1], c[3], c[2]};
  for (size_t i = 0; i < 4; ++i) {
    const Eigen::Vector2d e1 = q[(i + 1) % 4] - q[i];
    const Eigen::Vector2d e2 = q[(i + 2) % 4] - q[(i + 1) % 4];
    const double cross = e1.x() * e2.y() - e1.y() * e2.x();
    if (!(cross * sign > 0.0)) return false;
  }
  return true;
}

double sinAngle(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const double na = a.norm(), nb = b.norm();
  if (!(na > 0.0 && nb > 0.0)) return 1.0;
  return std::abs(a.x() * b.y() - a.y() * b.x()) / (na * nb);
}

}  // namespace

std::string toString(PadRejection r) {
  switch (r) {
    case PadRejection::kNone:
      return "none";
    case PadRejection::kEmptyImage:
      return "empty_image";
    case PadRejection::kFewCircles:
      return "few_circles";
    case PadRejection::kNoValidLayout:
      return "no_valid_layout";
    case PadRejection::kPoseFailed:
      return "pose_failed";
  }
  return "unknown";
}

PadDetectorOptions PadDetectorOptions::fromConfig(const ConfigNode& n) {
  n.requireOnlyKeys({"circle_centres_m", "circle_radii_m", "min_radius_px", "max_radius_px",
                     "min_contrast", "ellipse_tolerance", "max_candidates", "parallelism_epsilon",
                     "radius_ratio_tolerance", "pose_method", "correct_centroid_bias",
                     "centroid_sigma_px"});
  const PadDetectorOptions d;
  PadDetectorOptions o;
  if (n.has("circle_centres_m")) {
    const Eigen::MatrixXd c = n.getMatrix("circle_centres_m", 4, 2);
    for (int i = 0; i < 4; ++i) o.geometry.centres_P_m[static_cast<size_t>(i)] = c.row(i);
  }
  if (n.has("circle_radii_m")) {
    const std::vector<double> r = n.getDoubleList("circle_radii_m", 4);
    for (size_t i = 0; i < 4; ++i) {
      if (!(r[i] > 0.0) || (i > 0 && !(r[i] > r[i - 1]))) {
        throw ConfigError(n.where("circle_radii_m") +
                          ": expected four positive radii in increasing order (the book's order)");
      }
      o.geometry.radii_m[i] = r[i];
    }
  }
  o.min_radius_px = n.getDoubleOr("min_radius_px", d.min_radius_px, 1.0, 1e4);
  o.max_radius_px = n.getDoubleOr("max_radius_px", d.max_radius_px, o.min_radius_px, 1e4);
  o.min_contrast = n.getDoubleOr("min_contrast", d.min_contrast, 1.0, 255.0);
  o.ellipse_tolerance = n.getDoubleOr("ellipse_tolerance", d.ellipse_tolerance, 1e-3, 1.0);
  o.max_candidates = static_cast<int>(n.getIntOr("max_candidates", d.max_candidates, 4, 40));
  o.parallelism_epsilon = n.getDoubleOr("parallelism_epsilon", d.parallelism_epsilon, 1e-6, 1.0);
  o.radius_ratio_tolerance =
      n.getDoubleOr("radius_ratio_tolerance", d.radius_ratio_tolerance, 1e-3, 1.0);
  if (n.has("pose_method")) {
    o.pose_method = n.getChoice("pose_method", {"homography", "ippe"}) == "ippe"
                        ? PadPoseMethod::kIppe
                        : PadPoseMethod::kHomography;
  }
  o.correct_centroid_bias = n.getBoolOr("correct_centroid_bias", d.correct_centroid_bias);
  o.centroid_sigma_px = n.getDoubleOr("centroid_sigma_px", d.centroid_sigma_px, 1e-4, 100.0);
  return o;
}

std::ostream& operator<<(std::ostream& os, const PadDetectorOptions& o) {
  os << "pad: {circle_centres_m: [";
  for (size_t i = 0; i < 4; ++i) {
    os << (i ? ", " : "") << "[" << o.geometry.centres_P_m[i].x() << ", "
       << o.geometry.centres_P_m[i].y() << "]";
  }
  os << "], circle_radii_m: [";
  for (size_t i = 0; i < 4; ++i) os << (i ? ", " : "") << o.geometry.radii_m[i];
  return os << "], min_radius_px: " << o.min_radius_px << ", max_radius_px: " << o.max_radius_px
            << ", min_contrast: " << o.min_contrast
            << ", ellipse_tolerance: " << o.ellipse_tolerance
            << ", max_candidates: " << o.max_candidates
            << ", parallelism_epsilon: " << o.parallelism_epsilon
            << ", radius_ratio_tolerance: " << o.radius_ratio_tolerance
            << ", pose_method: " << poseMethodName(o.pose_method)
            << ", correct_centroid_bias: " << (o.correct_centroid_bias ? "true" : "false")
            << ", centroid_sigma_px: " << o.centroid_sigma_px << "}";
}

std::optional<Eigen::Matrix3d> homographyDlt(const std::vector<Eigen::Vector2d>& src,
                                             const std::vector<Eigen::Vector2d>& dst) {
  const size_t n = src.size();
  if (n < 4 || dst.size() != n) return std::nullopt;
  // Hartley's normalisation: centroid to the origin, mean distance sqrt(2).
  auto normaliser = [](const std::vector<Eigen::Vector2d>& p) -> std::optional<Eigen::Matrix3d> {
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (const auto& q : p) c += q;
    c /= static_cast<double>(p.size());
    double mean = 0.0;
    for (const auto& q : p) mean += (q - c).norm();
    mean /= static_cast<double>(p.size());
    if (!(mean > 0.0) || !std::isfinite(mean)) return std::nullopt;
    const double s = std::sqrt(2.0) / mean;
    Eigen::Matrix3d T;
    T << s, 0, -s * c.x(), 0, s, -s * c.y(), 0, 0, 1;
    return T;
  };
  const std::optional<Eigen::Matrix3d> Ts = normaliser(src), Td = normaliser(dst);
  if (!Ts || !Td) return std::nullopt;
  Eigen::MatrixXd A(2 * n, 9);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = *Ts * src[i].homogeneous();
    const Eigen::Vector3d q = *Td * dst[i].homogeneous();
    const Eigen::Index r = static_cast<Eigen::Index>(2 * i);
    A.row(r) << 0, 0, 0, -p.x(), -p.y(), -1, q.y() * p.x(), q.y() * p.y(), q.y();
    A.row(r + 1) << p.x(), p.y(), 1, 0, 0, 0, -q.x() * p.x(), -q.x() * p.y(), -q.x();
  }
  if (n == 4) {
    // Four points (the pad, every frame and 16 times more for the covariance): the 8 x 8 system
    // with h33 = 1 (h33 = 0 would put the normalised points' centroid, near the image's,
    // at infinity), checked below like the general case's result.
    const Eigen::Matrix<double, 8, 8> M = A.leftCols<8>();
    const Eigen::FullPivLU<Eigen::Matrix<double, 8, 8>> lu(M);
    if (lu.rank() == 8) {
      const Eigen::Matrix<double, 8, 1> x = lu.solve(Eigen::Matrix<double, 8, 1>(-A.col(8)));
      Eigen::Matrix3d Hn;
      Hn << x(0), x(1), x(2), x(3), x(4), x(5), x(6), x(7), 1.0;
      Eigen::Matrix3d H = Td->inverse() * Hn * *Ts;
      if (H.allFinite() && std::abs(H(2, 2)) > 1e-12 * H.norm())
        return Eigen::Matrix3d(H / H(2, 2));
    }
  }
  // The null vector of A: A^T A (9 x 9) gives it without a wide SVD.
  const Eigen::Matrix<double, 9, 9> AtA = A.transpose() * A;
  const Eigen::JacobiSVD<Eigen::Matrix<double, 9, 9>> svd(AtA, Eigen::ComputeFullV);
  const Eigen::Matrix<double, 9, 1> sv = svd.singularValues();
  if (!(sv(0) > 0.0) || !(sv(7) > 1e-12 * sv(0))) return std::nullopt;  // rank < 8: degenerate
  const Eigen::Matrix<double, 9, 1> h = svd.matrixV().col(8);
  Eigen::Matrix3d Hn;
  Hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  Eigen::Matrix3d H = Td->inverse() * Hn * *Ts;
  const double norm = H.norm();
  if (!(norm > 0.0) || !H.allFinite()) return std::nullopt;
  H /= (std::abs(H(2, 2)) > 1e-12 * norm) ? H(2, 2) : norm;
  return H;
}

std::optional<SE3> poseFromHomography(const Eigen::Matrix3d& H) {
  if (!H.allFinite()) return std::nullopt;
  const Vec3 h1 = H.col(0), h2 = H.col(1), h3 = H.col(2);
  const double n1 = h1.norm(), n2 = h2.norm();
  if (!(n1 > 1e-12 && n2 > 1e-12)) return std::nullopt;
  // (6.1) with Z = 0: H = s [r1 r2 T]; 1/s from the unit columns r1, r2 (their mean norm), its
  // sign so that the pad lies in front of the camera (T_z > 0).
  double lambda = 2.0 / (n1 + n2);
  if (h3.z() * lambda < 0.0) lambda = -lambda;
  Mat3 R;
  R.col(0) = lambda * h1;
  R.col(1) = lambda * h2;
  R.col(2) = R.col(0).cross(R.col(1));
  // The nearest rotation (noise makes r1, r2 neither unit nor orthogonal).
  const Eigen::JacobiSVD<Mat3> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 D = Mat3::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  const Mat3 Rn = svd.matrixU() * D * svd.matrixV().transpose();
  const Vec3 T = lambda * h3;
  if (!Rn.allFinite() || !T.allFinite() || !(T.z() > 0.0)) return std::nullopt;
  return SE3(Rn, T);
}

double parallelismError(const std::array<Eigen::Vector2d, 4>& c) {
  // (6.2)-(6.3): upper 1-2 vs lower 3-4, left 1-3 vs right 2-4.
  return std::max(sinAngle(c[1] - c[0], c[3] - c[2]), sinAngle(c[2] - c[0], c[3] - c[1]));
}

LandingPadDetector::LandingPadDetector(const calib::PinholeRadtan& camera,
                                       PadDetectorOptions options)
    : camera_(camera), options_(options) {
  if (camera_.width <= 0 || camera_.height <= 0) {
    throw Error("LandingPadDetector: the camera needs a positive image size");
  }
}

std::vector<CircleCandidate> LandingPadDetector::findCircleCandidates(
    const GrayImage& image) const {
  std::vector<CircleCandidate> out;
  if (!usable(image)) return out;
  const cv::Mat gray = asMat(image);
  double lo = 0.0, hi = 0.0;
  cv::minMaxLoc(gray, &lo, &hi);
  if (hi - lo < options_.min_contrast) return out;  // black, saturated or flat
  cv::Mat dark;
  cv::threshold(gray, dark, 0, 255, cv::THRESH_BINARY_INV | cv::THRESH_OTSU);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(dark, contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
  const double min_r = options_.min_radius_px, max_r = options_.max_radius_px;
  for (const std::vector<cv::Point>& contour : contours) {
    if (contour.size() < 8) continue;
    const double area = cv::contourArea(contour);
    const double r_eq = std::sqrt(area / M_PI);
    if (!(r_eq >= min_r && r_eq <= max_r)) continue;
    // Cheap first test, before the ellipse fit: an ellipse of axis ratio >= 0.3 has
    // 4 pi area / perimeter^2 >= 0.61, and a pixel outline's length is at most ~10 % longer than
    // the curve's; long thin blobs and ragged regions go here (a square, 0.79, goes below).
    const double perimeter = cv::arcLength(contour, true);
    if (!(4.0 * M_PI * area >= 0.5 * perimeter * perimeter)) continue;
    const cv::RotatedRect e = cv::fitEllipse(contour);
    const double a = 0.5 * std::max(e.size.width, e.size.height);
    const double b = 0.5 * std::min(e.size.width, e.size.height);
    if (!(b > 1.0) || b < 0.3 * a || !std::isfinite(a)) continue;
    // Outline test: every contour point on the fitted ellipse within the tolerance.
    const double th = e.angle * M_PI / 180.0;
    const double ct = std::cos(th), st = std::sin(th);
    const double ax = 0.5 * e.size.width, ay = 0.5 * e.size.height;
    const double tol = std::max(options_.ellipse_tolerance, 1.0 / b);
    auto radial = [&](double x, double y) {
      const double dx = x - e.center.x, dy = y - e.center.y;
      const double u = (ct * dx + st * dy) / ax, v = (-st * dx + ct * dy) / ay;
      return std::sqrt(u * u + v * v);
    };
    bool ok = true;
    for (const cv::Point& p : contour) {
      if (std::abs(radial(p.x, p.y) - 1.0) > tol) {
        ok = false;
        break;
      }
    }
    if (!ok) continue;
    // Sub-pixel centroid and area with the anti-aliased edge: each pixel weighted by how dark it
    // is between the circle's level and the background's (a ring round the ellipse).
    const int margin = 3;
    const cv::Rect box = cv::Rect(static_cast<int>(std::floor(e.center.x - 1.6 * a)) - margin,
                                  static_cast<int>(std::floor(e.center.y - 1.6 * a)) - margin,
                                  static_cast<int>(std::ceil(3.2 * a)) + 2 * margin,
                                  static_cast<int>(std::ceil(3.2 * a)) + 2 * margin);
    const cv::Rect inner_box = cv::Rect(static_cast<int>(std::floor(e.center.x - a)) - margin,
                                        static_cast<int>(std::floor(e.center.y - a)) - margin,
                                        static_cast<int>(std::ceil(2 * a)) + 2 * margin,
                                        static_cast<int>(std::ceil(2 * a)) + 2 * margin);
    if (inner_box.x < 0 || inner_box.y < 0 || inner_box.x + inner_box.width > gray.cols ||
        inner_box.y + inner_box.height > gray.rows) {
      continue;  // cut by the image's edge: its centroid would be biased
    }
    const cv::Rect roi = box & cv::Rect(0, 0, gray.cols, gray.rows);
    double fg_sum = 0.0, bg_sum = 0.0;
    int fg_n = 0, bg_n = 0;
    for (int y = roi.y; y < roi.y + roi.height; ++y) {
      const std::uint8_t* row = gray.ptr<std::uint8_t>(y);
      for (int x = roi.x; x < roi.x + roi.width; ++x) {
        const double r = radial(x, y);
        if (r < 0.6) {
          fg_sum += row[x];
          ++fg_n;
        } else if (r > 1.25 && r < 1.5) {
          bg_sum += row[x];
          ++bg_n;
        }
      }
    }
    if (fg_n == 0 || bg_n == 0) continue;
    const double fg = fg_sum / fg_n, bg = bg_sum / bg_n;
    if (bg - fg < options_.min_contrast) continue;  // not a dark blob on a light ground
    double sw = 0.0, sx = 0.0, sy = 0.0;
    for (int y = inner_box.y; y < inner_box.y + inner_box.height; ++y) {
      const std::uint8_t* row = gray.ptr<std::uint8_t>(y);
      for (int x = inner_box.x; x < inner_box.x + inner_box.width; ++x) {
        if (radial(x, y) > 1.0 + 2.0 / b) continue;
        const double w = std::clamp((bg - row[x]) / (bg - fg), 0.0, 1.0);
        sw += w;
        sx += w * x;
        sy += w * y;
      }
    }
    if (!(sw > 0.0)) continue;
    CircleCandidate c;
    c.centroid_px = Eigen::Vector2d(sx / sw, sy / sw);
    c.radius_px = std::sqrt(sw / M_PI);
    if (c.centroid_px.allFinite()) out.push_back(c);
  }
  std::sort(out.begin(), out.end(), [](const CircleCandidate& a, const CircleCandidate& b) {
    return a.radius_px > b.radius_px;
  });
  // A blob and the contour of its hole (RETR_LIST) can give the same candidate twice.
  std::vector<CircleCandidate> unique;
  for (const CircleCandidate& c : out) {
    bool dup = false;
    for (const CircleCandidate& u : unique) {
      if ((u.centroid_px - c.centroid_px).norm() < 0.5 * u.radius_px) dup = true;
    }
    if (!dup) unique.push_back(c);
  }
  if (static_cast<int>(unique.size()) > options_.max_candidates) {
    unique.resize(static_cast<size_t>(options_.max_candidates));
  }
  return unique;
}

std::optional<SE3> LandingPadDetector::solvePose(const std::array<Eigen::Vector2d, 4>& c,
                                                 PadPoseMethod method) const {
  std::vector<Eigen::Vector2d> pad(4), img(4);
  for (size_t i = 0; i < 4; ++i) {
    const std::optional<Vec3> b = camera_.unproject(c[i]);
    if (!c[i].allFinite() || !b || !(b->z() > 0.0)) return std::nullopt;
    img[i] = Eigen::Vector2d(b->x() / b->z(), b->y() / b->z());
    pad[i] = options_.geometry.centres_P_m[i];
  }
  if (method == PadPoseMethod::kHomography) {
    const std::optional<Eigen::Matrix3d> H = homographyDlt(pad, img);
    if (!H) return std::nullopt;
    return poseFromHomography(*H);
  }
  std::vector<cv::Point3d> obj(4);
  std::vector<cv::Point2d> pts(4);
  for (size_t i = 0; i < 4; ++i) {
    obj[i] = cv::Point3d(pad[i].x(), pad[i].y(), 0.0);
    pts[i] = cv::Point2d(img[i].x(), img[i].y());
  }
  cv::Mat rvec, tvec;
  try {
    if (!cv::solvePnP(obj, pts, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec, tvec, false,
                      cv::SOLVEPNP_IPPE)) {
      return std::nullopt;
    }
  } catch (const cv::Exception&) {
    return std::nullopt;
  }
  const Vec3 r(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2));
  const Vec3 t(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  if (!r.allFinite() || !t.allFinite() || !(t.z() > 0.0)) return std::nullopt;
  return SE3(expSO3(r), t);
}

Eigen::Vector2d LandingPadDetector::ellipseCentrePx(const SE3& T_C_P, int i) const {
  const Eigen::Vector2d& c = options_.geometry.centres_P_m[static_cast<size_t>(i)];
  const double r = options_.geometry.radii_m[static_cast<size_t>(i)];
  // The circle as a conic of the pad plane, mapped by G = [r1 r2 T] (pad plane -> normalised
  // image): C_img = G^-T C_pad G^-1; the ellipse's centre is the pole of the line at infinity.
  Eigen::Matrix3d C;
  C << 1, 0, -c.x(), 0, 1, -c.y(), -c.x(), -c.y(), c.squaredNorm() - r * r;
  const Mat3 R = T_C_P.rotationMatrix();
  Eigen::Matrix3d G;
  G.col(0) = R.col(0);
  G.col(1) = R.col(1);
  G.col(2) = T_C_P.translation();
  const Eigen::Matrix3d Gi = G.inverse();
  const Eigen::Matrix3d Ci = Gi.transpose() * C * Gi;
  const Eigen::Vector2d centre = -Ci.topLeftCorner<2, 2>().inverse() * Ci.topRightCorner<2, 1>();
  return camera_.project(Vec3(centre.x(), centre.y(), 1.0));
}

PadObservation LandingPadDetector::poseFromCentroids(
    const std::array<Eigen::Vector2d, 4>& centroids_px, Timestamp t_ns, bool correct_bias) const {
  PadObservation obs;
  obs.t_ns = t_ns;
  obs.centroids_px = centroids_px;
  const PadPoseMethod method = options_.pose_method;
  std::optional<SE3> T_C_P = solvePose(centroids_px, method);
  if (!T_C_P) return obs;
  std::array<Eigen::Vector2d, 4> used = centroids_px;
  if (correct_bias) {
    // The measured centroid is the image ellipse's centre: subtract its predicted offset from
    // the projected circle centre and solve again (one step; the offset varies slowly with pose).
    for (size_t i = 0; i < 4; ++i) {
      const Vec3 p_C = *T_C_P * Vec3(options_.geometry.centres_P_m[i].x(),
                                     options_.geometry.centres_P_m[i].y(), 0.0);
      const Eigen::Vector2d off =
          ellipseCentrePx(*T_C_P, static_cast<int>(i)) - camera_.project(p_C);
      if (off.allFinite()) used[i] = centroids_px[i] - off;
    }
    const std::optional<SE3> refined = solvePose(used, method);
    if (refined) T_C_P = refined;
  }
  const SE3 T_P_C = T_C_P->inverse();
  // First-order covariance of p_P_C from independent centroid noise (sigma per coordinate):
  // central differences of the pose through the same solver.
  Eigen::Matrix<double, 3, 8> J = Eigen::Matrix<double, 3, 8>::Zero();
  const double h = 1e-3;
  for (int k = 0; k < 8; ++k) {
    std::array<Eigen::Vector2d, 4> plus = used, minus = used;
    plus[static_cast<size_t>(k / 2)](k % 2) += h;
    minus[static_cast<size_t>(k / 2)](k % 2) -= h;
    const std::optional<SE3> a = solvePose(plus, method), b = solvePose(minus, method);
    if (!a || !b) return obs;
    J.col(k) = (a->inverse().translation() - b->inverse().translation()) / (2.0 * h);
  }
  const double s2 = options_.centroid_sigma_px * options_.centroid_sigma_px;
  const Eigen::Matrix3d cov = s2 * J * J.transpose();
  if (!cov.allFinite() || !T_P_C.translation().allFinite()) return obs;
  obs.status = VisionStatus::kOk;
  obs.T_P_C = T_P_C;
  obs.p_P_C_cov_m2 = cov;
  return obs;
}

PadObservation LandingPadDetector::detect(const GrayImage& image, Timestamp t_ns) const {
  PadObservation lost;
  lost.t_ns = t_ns;
  if (!usable(image) || image.width != camera_.width || image.height != camera_.height) {
    last_rejection_ = PadRejection::kEmptyImage;
    return lost;
  }
  const std::vector<CircleCandidate> cand = findCircleCandidates(image);
  if (cand.size() < 4) {
    last_rejection_ = PadRejection::kFewCircles;
    return lost;
  }
  const LandingPadGeometry& g = options_.geometry;
  const double mean_R = std::accumulate(g.radii_m.begin(), g.radii_m.end(), 0.0) / 4.0;
  // The pad's winding seen in the image: the camera looks at the pad's visible side (z_P towards
  // it), so (u, v) -> (x, y) reverses orientation.
  const double pad_sign =
      signedArea({g.centres_P_m[0], g.centres_P_m[1], g.centres_P_m[3], g.centres_P_m[2]}) > 0.0
          ? -1.0
          : 1.0;
  double best = std::numeric_limits<double>::infinity();
  std::array<Eigen::Vector2d, 4> best_c{};
  const size_t n = cand.size();
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      for (size_t k = j + 1; k < n; ++k) {
        for (size_t l = k + 1; l < n; ++l) {
          // Largest first in `cand`: reversed, the book's order 1 (smallest) .. 4 (largest).
          const std::array<const CircleCandidate*, 4> q = {&cand[l], &cand[k], &cand[j], &cand[i]};
          double mean_r = 0.0;
          for (const CircleCandidate* c : q) mean_r += 0.25 * c->radius_px;
          double ratio_err = 0.0;
          for (size_t m = 0; m < 4; ++m) {
            ratio_err = std::max(
                ratio_err, std::abs((q[m]->radius_px / mean_r) / (g.radii_m[m] / mean_R) - 1.0));
          }
          if (ratio_err > options_.radius_ratio_tolerance) continue;
          const std::array<Eigen::Vector2d, 4> c = {q[0]->centroid_px, q[1]->centroid_px,
                                                    q[2]->centroid_px, q[3]->centroid_px};
          if (!convexWithWinding(c, pad_sign)) continue;
          const double par = parallelismError(c);
          if (par >= options_.parallelism_epsilon) continue;
          const double score =
              par / options_.parallelism_epsilon + ratio_err / options_.radius_ratio_tolerance;
          if (score < best) {
            best = score;
            best_c = c;
          }
        }
      }
    }
  }
  if (!std::isfinite(best)) {
    last_rejection_ = PadRejection::kNoValidLayout;
    return lost;
  }
  PadObservation obs = poseFromCentroids(best_c, t_ns, options_.correct_centroid_bias);
  obs.centroids_px = best_c;
  last_rejection_ =
      obs.status == VisionStatus::kOk ? PadRejection::kNone : PadRejection::kPoseFailed;
  return obs;
}

LandingPadTrackerOptions LandingPadTrackerOptions::fromConfig(const ConfigNode& n) {
  n.requireOnlyKeys({"flow", "pad", "tracker"});
  LandingPadTrackerOptions o;
  if (n.has("flow")) o.flow = OpticalFlowOptions::fromConfig(n.child("flow"));
  if (n.has("pad")) o.pad = PadDetectorOptions::fromConfig(n.child("pad"));
  if (n.has("tracker")) {
    const ConfigNode t = n.child("tracker");
    t.requireOnlyKeys({"max_prediction_s"});
    o.max_prediction_s = t.getDoubleOr("max_prediction_s", o.max_prediction_s, 0.0, 60.0);
  }
  return o;
}

LandingPadTrackerOptions LandingPadTrackerOptions::loadFile(const std::string& path) {
  return fromConfig(ConfigNode::loadFileSection(path, "down_camera"));
}

std::ostream& operator<<(std::ostream& os, const LandingPadTrackerOptions& o) {
  return os << "down_camera:\n  " << o.flow << "\n  " << o.pad
            << "\n  tracker: {max_prediction_s: " << o.max_prediction_s << "}";
}

LandingPadTracker::LandingPadTracker(const calib::PinholeRadtan& camera, const SE3& T_B_C,
                                     LandingPadTrackerOptions options)
    : options_(options), detector_(camera, options.pad), flow_(camera, T_B_C, options.flow) {}

void LandingPadTracker::reset() {
  flow_.reset();
  last_pad_.reset();
  last_detection_t_ns_.reset();
}

PadTrackerOutput LandingPadTracker::process(const DownwardFrame& frame,
                                            const std::optional<Vec3>& omega_B_rad_s,
                                            std::optional<double> altitude_m) {
  PadTrackerOutput out;
  out.pad = detector_.detect(frame.gray, frame.t_ns);
  const bool detected = out.pad.status == VisionStatus::kOk;
  // The flow's zone, depth and plane from the pad of this frame, else the last known one.
  const PadObservation* ref = detected ? &out.pad : (last_pad_ ? &*last_pad_ : nullptr);
  FlowInput in;
  in.omega_B_rad_s = omega_B_rad_s;
  if (ref) {
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    for (const Eigen::Vector2d& c : ref->centroids_px) centre += 0.25 * c;
    in.zone_centre_px = centre;
    const double height = ref->T_P_C.translation().z();
    if (height > 0.0) in.distance_m = height;
    // The ground's normal from the camera towards the plane: -z_P in C.
    in.plane_normal_C = -(ref->T_P_C.quaternion().conjugate() * Vec3::UnitZ());
  } else if (altitude_m && std::isfinite(*altitude_m) && *altitude_m > 0.0) {
    in.distance_m = altitude_m;
  }
  out.flow = flow_.process(frame.gray, frame.t_ns, in);

  if (detected) {
    last_detection_t_ns_ = frame.t_ns;
    last_pad_ = out.pad;
    return out;
  }
  // Time since the last detection (0 if there was none since the reset), also when lost.
  const double since_s =
      last_detection_t_ns_ ? 1e-9 * static_cast<double>(frame.t_ns - *last_detection_t_ns_) : 0.0;
  const bool flow_usable =
      out.flow.status == VisionStatus::kOk || out.flow.status == VisionStatus::kDegraded;
  if (last_pad_ && flow_usable && flow_.lastModel().valid && since_s <= options_.max_prediction_s) {
    // (6.9)-(6.10): each centroid advanced by the flow (the fitted model at that point:
    // translation, divergence and the gyro's rotation), then the pose from the predicted ones.
    std::array<Eigen::Vector2d, 4> predicted;
    for (size_t i = 0; i < 4; ++i) predicted[i] = flow_.predictPixel(last_pad_->centroids_px[i]);
    PadObservation p =
        detector_.poseFromCentroids(predicted, frame.t_ns, options_.pad.correct_centroid_bias);
    if (p.status == VisionStatus::kOk) {
      p.status = VisionStatus::kPredicted;
      p.since_detection_s = since_s;
      out.pad = p;
      last_pad_ = p;
      return out;
    }
  }
  out.pad.since_detection_s = since_s;
  last_pad_.reset();
  return out;
}

}  // namespace quadvio::frontend
