#include "quadvio/frontend/optical_flow.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/frontend/detector.hpp"

namespace quadvio::frontend {

OpticalFlowOptions OpticalFlowOptions::fromConfig(const ConfigNode& n) {
  n.requireOnlyKeys({"zone_width_fraction",   "zone_height_fraction", "max_features",
                     "quality_level",         "min_distance_px",      "block_size",
                     "min_corner_eigenvalue", "lk_window_px",         "lk_pyramid_levels",
                     "lk_max_iterations",     "lk_epsilon_px",        "lk_min_eigenvalue",
                     "lk_max_residual",       "outlier_mad_factor",   "outlier_floor_px",
                     "outlier_max_px",        "min_inliers",          "min_inliers_ok",
                     "min_fit_eigenvalue",    "flow_noise_floor_px",  "compensate_rotation"});
  const OpticalFlowOptions d;
  OpticalFlowOptions o;
  o.zone_width_fraction = n.getDoubleOr("zone_width_fraction", d.zone_width_fraction, 0.05, 1.0);
  o.zone_height_fraction = n.getDoubleOr("zone_height_fraction", d.zone_height_fraction, 0.05, 1.0);
  o.max_features = static_cast<int>(n.getIntOr("max_features", d.max_features, 3, 10000));
  o.quality_level = n.getDoubleOr("quality_level", d.quality_level, 1e-6, 1.0);
  o.min_distance_px = n.getDoubleOr("min_distance_px", d.min_distance_px, 0.0, 1000.0);
  o.block_size = static_cast<int>(n.getIntOr("block_size", d.block_size, 3, 31));
  o.min_corner_eigenvalue =
      n.getDoubleOr("min_corner_eigenvalue", d.min_corner_eigenvalue, 0.0, 1e6);
  o.lk_window_px = static_cast<int>(n.getIntOr("lk_window_px", d.lk_window_px, 5, 101));
  o.lk_pyramid_levels =
      static_cast<int>(n.getIntOr("lk_pyramid_levels", d.lk_pyramid_levels, 0, 8));
  o.lk_max_iterations =
      static_cast<int>(n.getIntOr("lk_max_iterations", d.lk_max_iterations, 1, 1000));
  o.lk_epsilon_px = n.getDoubleOr("lk_epsilon_px", d.lk_epsilon_px, 1e-6, 10.0);
  o.lk_min_eigenvalue = n.getDoubleOr("lk_min_eigenvalue", d.lk_min_eigenvalue, 0.0, 1.0);
  o.lk_max_residual = n.getDoubleOr("lk_max_residual", d.lk_max_residual, 0.1, 255.0);
  o.outlier_mad_factor = n.getDoubleOr("outlier_mad_factor", d.outlier_mad_factor, 0.5, 100.0);
  o.outlier_floor_px = n.getDoubleOr("outlier_floor_px", d.outlier_floor_px, 1e-3, 100.0);
  o.outlier_max_px = n.getDoubleOr("outlier_max_px", d.outlier_max_px, o.outlier_floor_px, 1000.0);
  o.min_inliers = static_cast<int>(n.getIntOr("min_inliers", d.min_inliers, 3, 100000));
  o.min_inliers_ok =
      static_cast<int>(n.getIntOr("min_inliers_ok", d.min_inliers_ok, o.min_inliers, 100000));
  o.min_fit_eigenvalue = n.getDoubleOr("min_fit_eigenvalue", d.min_fit_eigenvalue, 0.0, 10.0);
  o.flow_noise_floor_px = n.getDoubleOr("flow_noise_floor_px", d.flow_noise_floor_px, 1e-4, 100.0);
  o.compensate_rotation = n.getBoolOr("compensate_rotation", d.compensate_rotation);
  return o;
}

std::ostream& operator<<(std::ostream& os, const OpticalFlowOptions& o) {
  return os << "flow: {zone_width_fraction: " << o.zone_width_fraction
            << ", zone_height_fraction: " << o.zone_height_fraction
            << ", max_features: " << o.max_features << ", quality_level: " << o.quality_level
            << ", min_distance_px: " << o.min_distance_px << ", block_size: " << o.block_size
            << ", min_corner_eigenvalue: " << o.min_corner_eigenvalue
            << ", lk_window_px: " << o.lk_window_px
            << ", lk_pyramid_levels: " << o.lk_pyramid_levels
            << ", lk_max_iterations: " << o.lk_max_iterations
            << ", lk_epsilon_px: " << o.lk_epsilon_px
            << ", lk_min_eigenvalue: " << o.lk_min_eigenvalue
            << ", lk_max_residual: " << o.lk_max_residual
            << ", outlier_mad_factor: " << o.outlier_mad_factor
            << ", outlier_floor_px: " << o.outlier_floor_px
            << ", outlier_max_px: " << o.outlier_max_px << ", min_inliers: " << o.min_inliers
            << ", min_inliers_ok: " << o.min_inliers_ok
            << ", min_fit_eigenvalue: " << o.min_fit_eigenvalue
            << ", flow_noise_floor_px: " << o.flow_noise_floor_px
            << ", compensate_rotation: " << (o.compensate_rotation ? "true" : "false") << "}";
}

struct OpticalFlowVelocity::State {
  GrayImage image;  // keeps the previous pixels alive (the pyramid may refer to them)
  std::vector<cv::Mat> pyramid;
  std::vector<cv::Point2f> features;
  Timestamp t_ns = 0;
  bool valid = false;
};

namespace {

cv::Mat asMat(const GrayImage& img) {
  return cv::Mat(img.height, img.width, CV_8UC1,
                 const_cast<std::uint8_t*>(img.pixels->data()));  // read only below
}

// (5.42) with f = 1 and the depth of a plane point, 1/Z = m^T b / d: the translational flow of
// the normalised point x per unit pseudo-speed (V / d), a 2 x 3 Jacobian.
Eigen::Matrix<double, 2, 3> translationalRows(const Eigen::Vector2d& x, const Vec3& m_C) {
  const double inv_z_times_d = m_C.dot(Vec3(x.x(), x.y(), 1.0));
  Eigen::Matrix<double, 2, 3> A;
  A << -1.0, 0.0, x.x(), 0.0, -1.0, x.y();
  return inv_z_times_d * A;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const size_t k = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

}  // namespace

OpticalFlowVelocity::OpticalFlowVelocity(const calib::PinholeRadtan& camera, const SE3& T_B_C,
                                         OpticalFlowOptions options)
    : camera_(camera), T_B_C_(T_B_C), options_(options), state_(std::make_shared<State>()) {
  if (camera_.width <= 0 || camera_.height <= 0) {
    throw Error("OpticalFlowVelocity: the camera needs a positive image size");
  }
}

void OpticalFlowVelocity::reset() {
  *state_ = State();
  model_ = FlowModel();
  last_features_px_.clear();
}

Eigen::Vector2d OpticalFlowVelocity::predictPixel(const Eigen::Vector2d& px) const {
  if (!model_.valid) return px;
  const std::optional<Vec3> b = camera_.unproject(px);
  if (!b || b->z() <= 0.0) return px;
  // Rotation first (exact), then the translational flow (5.42) over dt at the derotated point.
  const Vec3 br = expSO3(-model_.dt_s * model_.omega_C_rad_s) * (*b / b->z());
  if (br.z() <= 1e-9) return px;
  Eigen::Vector2d x(br.x() / br.z(), br.y() / br.z());
  const Eigen::Vector2d x0 = x;
  for (int it = 0; it < 2; ++it) {  // mid-point rule, as in the fit
    const Eigen::Vector2d mid = 0.5 * (x0 + x);
    x = x0 +
        model_.dt_s * translationalRows(mid, model_.plane_normal_C) * model_.pseudo_speed_C_1_s;
  }
  const Eigen::Vector2d out = camera_.project(Vec3(x.x(), x.y(), 1.0));
  return out.allFinite() ? out : px;
}

FlowMeasurement OpticalFlowVelocity::process(const GrayImage& image, Timestamp t_ns,
                                             const FlowInput& input) {
  FlowMeasurement out;
  out.t_ns = t_ns;
  model_.valid = false;
  last_features_px_.clear();
  if (image.empty() || image.pixels->size() != static_cast<size_t>(image.width) * image.height ||
      image.width != camera_.width || image.height != camera_.height) {
    reset();
    return out;
  }
  const OpticalFlowOptions& o = options_;
  const cv::Mat cur = asMat(image);
  const cv::Size win(o.lk_window_px, o.lk_window_px);
  std::vector<cv::Mat> pyramid;
  cv::buildOpticalFlowPyramid(cur, pyramid, win, o.lk_pyramid_levels, false);

  const Vec3 m_C = [&] {
    if (input.plane_normal_C && input.plane_normal_C->allFinite() &&
        input.plane_normal_C->norm() > 0.5 && input.plane_normal_C->z() > 0.1) {
      return Vec3(input.plane_normal_C->normalized());
    }
    return Vec3(Vec3::UnitZ());
  }();
  const bool compensate =
      o.compensate_rotation && input.omega_B_rad_s.has_value() && input.omega_B_rad_s->allFinite();
  const Vec3 omega_C =
      compensate ? Vec3(T_B_C_.quaternion().conjugate() * *input.omega_B_rad_s) : Vec3::Zero();

  State& s = *state_;
  std::vector<cv::Point2f> kept;  // features for the next frame, in this image
  const bool have_prev = s.valid && t_ns > s.t_ns && !s.features.empty();
  if (have_prev) {
    const double dt_s = static_cast<double>(t_ns - s.t_ns) * 1e-9;
    out.dt_ns = t_ns - s.t_ns;
    out.rotation_compensated = compensate;
    // Initial guesses: the features moved by the rotation alone (the LK search then only looks
    // for the translational part).
    const Quat q_C2_C1 = expSO3(-dt_s * omega_C);
    std::vector<cv::Point2f> guess(s.features.size());
    std::vector<Eigen::Vector2d> x1r(s.features.size());  // derotated, normalised
    std::vector<char> usable(s.features.size(), 0);
    for (size_t i = 0; i < s.features.size(); ++i) {
      guess[i] = s.features[i];
      const std::optional<Vec3> b =
          camera_.unproject(Eigen::Vector2d(s.features[i].x, s.features[i].y));
      if (!b || b->z() <= 0.0) continue;
      const Vec3 br = q_C2_C1 * (*b / b->z());
      if (br.z() <= 1e-6) continue;
      x1r[i] = Eigen::Vector2d(br.x() / br.z(), br.y() / br.z());
      const Eigen::Vector2d g = camera_.project(Vec3(x1r[i].x(), x1r[i].y(), 1.0));
      if (!g.allFinite()) continue;
      guess[i] = cv::Point2f(static_cast<float>(g.x()), static_cast<float>(g.y()));
      usable[i] = 1;
    }
    std::vector<unsigned char> status;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(s.pyramid, pyramid, s.features, guess, status, err, win,
                             o.lk_pyramid_levels,
                             cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                              o.lk_max_iterations, o.lk_epsilon_px),
                             cv::OPTFLOW_USE_INITIAL_FLOW, o.lk_min_eigenvalue);

    // The flow vectors (normalised coordinates): derotated previous point -> tracked point.
    std::vector<Eigen::Vector2d> x2s, x1s;
    std::vector<cv::Point2f> tracked_px;
    for (size_t i = 0; i < s.features.size(); ++i) {
      // status: OpenCV's §5.3.1 test (minEigThreshold) and convergence; err: patch residual.
      if (!status[i] || !usable[i] || !(err[i] <= o.lk_max_residual)) continue;
      const cv::Point2f& p = guess[i];
      if (!(p.x >= 0.0f && p.y >= 0.0f && p.x <= image.width - 1.0f &&
            p.y <= image.height - 1.0f)) {
        continue;
      }
      if (structureMinEigenvalue(cur, p, 3) < o.min_corner_eigenvalue) continue;
      const std::optional<Vec3> b = camera_.unproject(Eigen::Vector2d(p.x, p.y));
      if (!b || b->z() <= 0.0) continue;
      x2s.emplace_back(b->x() / b->z(), b->y() / b->z());
      x1s.push_back(x1r[i]);
      tracked_px.push_back(p);
    }
    out.features = static_cast<int>(x2s.size());
    const size_t n = x2s.size();
    const double f_px = std::sqrt(camera_.fx * camera_.fy);
    std::vector<char> inlier(n, 1);
    Vec3 v = Vec3::Zero();
    Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero();
    int n_in = 0;
    double rss = 0.0;
    if (n >= 3) {
      std::vector<Eigen::Matrix<double, 2, 3>> J(n);
      std::vector<Eigen::Vector2d> d(n);
      for (size_t i = 0; i < n; ++i) {
        J[i] = dt_s * translationalRows(0.5 * (x1s[i] + x2s[i]), m_C);
        d[i] = x2s[i] - x1s[i];
      }
      // Robust start: median flow as a pure lateral translation.
      {
        std::vector<double> ex(n), ey(n);
        for (size_t i = 0; i < n; ++i) {
          ex[i] = d[i].x() / J[i](0, 0);
          ey[i] = d[i].y() / J[i](1, 1);
        }
        v = Vec3(median(ex), median(ey), 0.0);
      }
      for (int iter = 0; iter < 4; ++iter) {
        std::vector<double> e(n);
        for (size_t i = 0; i < n; ++i) e[i] = f_px * (d[i] - J[i] * v).norm();
        const double thr =
            std::min(std::max(o.outlier_mad_factor * 1.4826 * median(e), o.outlier_floor_px),
                     o.outlier_max_px);
        Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
        Vec3 g = Vec3::Zero();
        n_in = 0;
        for (size_t i = 0; i < n; ++i) {
          inlier[i] = e[i] <= thr ? 1 : 0;
          if (!inlier[i]) continue;
          H += J[i].transpose() * J[i];
          g += J[i].transpose() * d[i];
          ++n_in;
        }
        if (n_in < 3) break;
        const Eigen::LDLT<Eigen::Matrix3d> ldlt(H);
        const Vec3 v_new = ldlt.solve(g);
        if (!v_new.allFinite()) break;
        v = v_new;
        JtJ = H;
      }
      rss = 0.0;
      for (size_t i = 0; i < n; ++i) {
        if (inlier[i]) rss += (d[i] - J[i] * v).squaredNorm();
      }
    }
    out.inliers = n_in;
    // §5.3.1's test on the fit: the normal matrix of the pseudo-speed fit, per feature and per
    // unit time (dimensionless), must not be near-singular.
    double lambda_min = 0.0;
    if (n_in >= 3 && dt_s > 0.0) {
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(JtJ / (dt_s * dt_s * n_in));
      lambda_min = std::max(0.0, es.eigenvalues()(0));
    }
    out.min_eigenvalue = lambda_min;
    const bool solved = n_in >= 3 && v.allFinite() && lambda_min > 1e-12;
    if (solved && n_in >= o.min_inliers) {
      const double floor = o.flow_noise_floor_px / f_px;
      const double sigma2 =
          std::max(n_in > 2 ? rss / std::max(1, 2 * n_in - 3) : 0.0, floor * floor);
      const Eigen::Matrix3d cov = sigma2 * JtJ.inverse();
      out.status = (n_in >= o.min_inliers_ok && lambda_min >= o.min_fit_eigenvalue)
                       ? VisionStatus::kOk
                       : VisionStatus::kDegraded;
      out.pseudo_speed_C_1_s = v;
      out.pseudo_speed_cov = cov.allFinite() ? cov : Eigen::Matrix3d::Identity();
      if (input.distance_m && std::isfinite(*input.distance_m) && *input.distance_m > 0.0) {
        out.depth_m = *input.distance_m;
        out.v_C_m_s = v * *input.distance_m;
      }
      model_.valid = true;
      model_.dt_s = dt_s;
      model_.pseudo_speed_C_1_s = v;
      model_.omega_C_rad_s = omega_C;
      model_.plane_normal_C = m_C;
    } else {
      out.status = VisionStatus::kLost;
    }
    // Inliers first in the list for plots; inliers are kept as the next frame's features.
    for (size_t i = 0; i < n; ++i) {
      if (inlier[i]) last_features_px_.emplace_back(tracked_px[i].x, tracked_px[i].y);
    }
    for (size_t i = 0; i < n; ++i) {
      if (!inlier[i]) last_features_px_.emplace_back(tracked_px[i].x, tracked_px[i].y);
    }
    for (size_t i = 0; i < n; ++i) {
      if (inlier[i]) kept.push_back(tracked_px[i]);
    }
  }

  // Features for the next frame: the kept ones inside the tracking zone, topped up with new
  // Shi-Tomasi corners of this image in the zone.
  const Eigen::Vector2d centre =
      (input.zone_centre_px && input.zone_centre_px->allFinite())
          ? *input.zone_centre_px
          : Eigen::Vector2d(0.5 * (image.width - 1), 0.5 * (image.height - 1));
  const int border = o.lk_window_px / 2 + 1;
  const double half_w = 0.5 * o.zone_width_fraction * image.width;
  const double half_h = 0.5 * o.zone_height_fraction * image.height;
  const int x0 =
      std::clamp(static_cast<int>(std::floor(centre.x() - half_w)), border, image.width - border);
  const int x1 =
      std::clamp(static_cast<int>(std::ceil(centre.x() + half_w)), border, image.width - border);
  const int y0 =
      std::clamp(static_cast<int>(std::floor(centre.y() - half_h)), border, image.height - border);
  const int y1 =
      std::clamp(static_cast<int>(std::ceil(centre.y() + half_h)), border, image.height - border);
  std::vector<cv::Point2f> next;
  for (const cv::Point2f& p : kept) {
    if (p.x >= x0 && p.x < x1 && p.y >= y0 && p.y < y1) next.push_back(p);
  }
  // Detection runs on the pyramid's half-resolution level (a quarter of the cost; LK then tracks
  // the points at full resolution), and only when fewer than half the features are left.
  if (static_cast<int>(next.size()) < o.max_features / 2 && x1 - x0 > 16 && y1 - y0 > 16) {
    const bool half = pyramid.size() > 1;
    const int sc = half ? 2 : 1;
    const cv::Mat& level = half ? pyramid[1] : pyramid[0];
    const cv::Rect zone = cv::Rect(x0 / sc, y0 / sc, (x1 - x0) / sc, (y1 - y0) / sc) &
                          cv::Rect(0, 0, level.cols, level.rows);
    cv::Mat mask(zone.size(), CV_8UC1, cv::Scalar(255));
    const int r = std::max(1, static_cast<int>(std::lround(o.min_distance_px / sc)));
    for (const cv::Point2f& p : next) {
      cv::circle(mask, cv::Point(cvRound(p.x / sc) - zone.x, cvRound(p.y / sc) - zone.y), r,
                 cv::Scalar(0), -1);
    }
    std::vector<cv::Point2f> corners;
    cv::goodFeaturesToTrack(level(zone), corners, o.max_features - static_cast<int>(next.size()),
                            o.quality_level, o.min_distance_px / sc, mask, o.block_size, false);
    for (cv::Point2f c : corners) {
      // pyrDown's level-1 pixel i is centred on full-resolution pixel 2 i.
      c.x = static_cast<float>(sc) * (c.x + static_cast<float>(zone.x));
      c.y = static_cast<float>(sc) * (c.y + static_cast<float>(zone.y));
      if (structureMinEigenvalue(cur, c, 3) >= o.min_corner_eigenvalue) next.push_back(c);
    }
  }
  s.image = image;
  s.pyramid = std::move(pyramid);
  s.features = std::move(next);
  s.t_ns = t_ns;
  s.valid = true;
  if (!out.pseudo_speed_C_1_s.allFinite()) {  // belt and braces: never pass a NaN on
    out = FlowMeasurement();
    out.t_ns = t_ns;
    model_.valid = false;
  }
  return out;
}

std::optional<Vec3> meanBodyRate(const std::vector<ImuSample>& imu, Timestamp t0_ns,
                                 Timestamp t1_ns) {
  Vec3 sum = Vec3::Zero();
  int n = 0;
  for (const ImuSample& s : imu) {
    if (s.t_ns > t0_ns && s.t_ns <= t1_ns && s.gyro_rad_s.allFinite()) {
      sum += s.gyro_rad_s;
      ++n;
    }
  }
  if (n == 0) return std::nullopt;
  return Vec3(sum / n);
}

}  // namespace quadvio::frontend
