#include "quadvio/calib/calibration.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <optional>

#include "quadvio/core/error.hpp"

namespace quadvio::calib {

namespace {

using Vec2 = Eigen::Vector2d;
using Intrinsics = Eigen::Matrix<double, kNumIntrinsics, 1>;
constexpr int kSkew = 4, kK3 = 9;

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), f, v);
  return buf;
}

// Pose storage for Ceres: quaternion (x, y, z, w) then translation.
struct PoseBlock {
  std::array<double, 4> q{0, 0, 0, 1};
  std::array<double, 3> t{0, 0, 0};
  static PoseBlock from(const SE3& T) {
    PoseBlock p;
    const Quat& q = T.quaternion();
    p.q = {q.x(), q.y(), q.z(), q.w()};
    p.t = {T.translation().x(), T.translation().y(), T.translation().z()};
    return p;
  }
  SE3 se3() const { return SE3(Quat(q[3], q[0], q[1], q[2]), Vec3(t[0], t[1], t[2])); }
};

// Thin Ceres adapters around projectRadtan (the pure model, equal to PinholeRadtan::project).
// The residual of both: the projection of p_C less the observed corner [px].
template <typename T>
bool cornerResidual(const T* intr, const Eigen::Matrix<T, 3, 1>& p_C, const Vec2& obs, T* r) {
  T px[2];
  projectRadtan(intr, p_C.data(), px);
  r[0] = px[0] - T(obs.x());
  r[1] = px[1] - T(obs.y());
  return true;
}

struct CornerCost {
  CornerCost(const Vec3& P_board, const Vec2& obs) : P_board_(P_board), obs_(obs) {}
  template <typename T>
  bool operator()(const T* intr, const T* q, const T* t, T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q_C_board(q);
    const Eigen::Matrix<T, 3, 1> p =
        q_C_board * P_board_.cast<T>() + Eigen::Map<const Eigen::Matrix<T, 3, 1>>(t);
    return cornerResidual(intr, p, obs_, r);
  }
  static ceres::CostFunction* Create(const Vec3& P_board, const Vec2& obs) {
    return new ceres::AutoDiffCostFunction<CornerCost, 2, kNumIntrinsics, 4, 3>(
        new CornerCost(P_board, obs));
  }
  Vec3 P_board_;
  Vec2 obs_;
};

// Right camera: p_C1 = T_C1_C0 * T_C0_board * P.
struct RightCornerCost {
  RightCornerCost(const Vec3& P_board, const Vec2& obs) : P_board_(P_board), obs_(obs) {}
  template <typename T>
  bool operator()(const T* intr, const T* q, const T* t, const T* q_rig, const T* t_rig,
                  T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q_C0_board(q), q_C1_C0(q_rig);
    const Eigen::Matrix<T, 3, 1> p_C0 =
        q_C0_board * P_board_.cast<T>() + Eigen::Map<const Eigen::Matrix<T, 3, 1>>(t);
    const Eigen::Matrix<T, 3, 1> p_C1 =
        q_C1_C0 * p_C0 + Eigen::Map<const Eigen::Matrix<T, 3, 1>>(t_rig);
    return cornerResidual(intr, p_C1, obs_, r);
  }
  static ceres::CostFunction* Create(const Vec3& P_board, const Vec2& obs) {
    return new ceres::AutoDiffCostFunction<RightCornerCost, 2, kNumIntrinsics, 4, 3, 4, 3>(
        new RightCornerCost(P_board, obs));
  }
  Vec3 P_board_;
  Vec2 obs_;
};

std::vector<int> fixedIntrinsics(const CalibrationOptions& o) {
  std::vector<int> fixed;
  if (!o.estimate_skew) fixed.push_back(kSkew);
  if (o.model == DistortionModel::Radtan4) fixed.push_back(kK3);
  return fixed;
}

void setIntrinsicsBlock(ceres::Problem& problem, double* intr, const CalibrationOptions& o) {
  const std::vector<int> fixed = fixedIntrinsics(o);
  if (!fixed.empty()) problem.SetManifold(intr, new ceres::SubsetManifold(kNumIntrinsics, fixed));
}

ceres::Solver::Options solverOptions(const CalibrationOptions& o) {
  ceres::Solver::Options s;
  s.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  s.linear_solver_type = ceres::DENSE_SCHUR;
  s.max_num_iterations = o.max_iterations;
  s.function_tolerance = 1e-12;
  s.gradient_tolerance = 1e-12;
  s.parameter_tolerance = 1e-12;
  s.num_threads = 1;
  s.logging_type = ceres::SILENT;
  return s;
}

std::optional<Mat3> homography(const std::vector<Vec3>& board, const std::vector<Vec2>& px) {
  std::vector<cv::Point2d> src, dst;
  for (size_t i = 0; i < board.size(); ++i) {
    src.emplace_back(board[i].x(), board[i].y());
    dst.emplace_back(px[i].x(), px[i].y());
  }
  cv::Mat H;
  try {
    H = cv::findHomography(src, dst, 0);
  } catch (const cv::Exception&) {
    return std::nullopt;  // degenerate input; the caller names the view
  }
  if (H.empty()) return std::nullopt;
  Mat3 h;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) h(r, c) = H.at<double>(r, c);
  if (!h.allFinite()) return std::nullopt;
  return h;
}

bool plausible(const Mat3& K, int w, int h) {
  return K.allFinite() && K(0, 0) > 0 && K(1, 1) > 0 && K(0, 0) / K(1, 1) < 5.0 &&
         K(1, 1) / K(0, 0) < 5.0 && K(0, 2) > 0 && K(0, 2) < w && K(1, 2) > 0 && K(1, 2) < h;
}

}  // namespace

// Zhang's closed form: B = K^-T K^-1 from v12^T b = 0, (v11 - v22)^T b = 0 per homography
// (Zhang 2000, §3.1 and appendix B), on pixels normalised to about [-1, 1] for conditioning.
std::optional<Mat3> zhangClosedForm(const std::vector<Mat3>& Hs, int w, int h, bool skew) {
  if (Hs.size() < 2 || w <= 0 || h <= 0) return std::nullopt;
  const double s = 2.0 / (w + h);
  Mat3 N;
  N << s, 0, -s * w / 2.0, 0, s, -s * h / 2.0, 0, 0, 1;
  const int n = static_cast<int>(Hs.size());
  Eigen::MatrixXd V(2 * n + (skew ? 0 : 1), 6);
  for (int k = 0; k < n; ++k) {
    const Mat3 H = N * Hs[k];
    auto v = [&](int i, int j) {
      Eigen::Matrix<double, 1, 6> r;
      r << H(0, i) * H(0, j), H(0, i) * H(1, j) + H(1, i) * H(0, j), H(1, i) * H(1, j),
          H(2, i) * H(0, j) + H(0, i) * H(2, j), H(2, i) * H(1, j) + H(1, i) * H(2, j),
          H(2, i) * H(2, j);
      return r;
    };
    V.row(2 * k) = v(0, 1).normalized();
    V.row(2 * k + 1) = (v(0, 0) - v(1, 1)).normalized();
  }
  if (!skew) V.row(2 * n) << 0, 10.0, 0, 0, 0, 0;  // B12 = 0 <=> zero skew
  if (!V.allFinite()) return std::nullopt;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(V, Eigen::ComputeFullV);
  Eigen::Matrix<double, 6, 1> b = svd.matrixV().col(5);
  if (b(0) < 0) b = -b;
  const double B11 = b(0), B12 = b(1), B22 = b(2), B13 = b(3), B23 = b(4), B33 = b(5);
  const double den = B11 * B22 - B12 * B12;
  if (!(den > 0) || !(B11 > 0)) return std::nullopt;
  const double v0 = (B12 * B13 - B11 * B23) / den;
  const double lambda = B33 - (B13 * B13 + v0 * (B12 * B13 - B11 * B23)) / B11;
  if (!(lambda / B11 > 0)) return std::nullopt;
  const double alpha = std::sqrt(lambda / B11);
  const double beta = std::sqrt(lambda * B11 / den);
  const double gamma = skew ? -B12 * alpha * alpha * beta / lambda : 0.0;
  const double u0 = gamma * v0 / beta - B13 * alpha * alpha / lambda;
  Mat3 Kn;
  Kn << alpha, gamma, u0, 0, beta, v0, 0, 0, 1;
  Mat3 K = N.inverse() * Kn;
  K /= K(2, 2);
  if (!plausible(K, w, h)) return std::nullopt;
  return K;
}

namespace {

// Fallback when Zhang's B is not positive definite (few or weakly tilted views): principal point
// at the image centre, zero skew, fx and fy from the orthogonality and equal norm of r1, r2
// (the initialisation OpenCV uses).
std::optional<Mat3> centredIntrinsics(const std::vector<Mat3>& Hs, int w, int h) {
  Mat3 A = Mat3::Identity();
  A(0, 2) = (w - 1) / 2.0;
  A(1, 2) = (h - 1) / 2.0;
  const Mat3 Ai = A.inverse();
  Eigen::MatrixXd M(2 * Hs.size(), 2);
  Eigen::VectorXd rhs(2 * Hs.size());
  for (size_t k = 0; k < Hs.size(); ++k) {
    const Mat3 H = Ai * Hs[k];
    const Vec3 hh = H.col(0).normalized(), vv = H.col(1).normalized();
    const Vec3 d1 = ((H.col(0) + H.col(1)) * 0.5).normalized();
    const Vec3 d2 = ((H.col(0) - H.col(1)) * 0.5).normalized();
    M.row(2 * k) << hh(0) * vv(0), hh(1) * vv(1);
    rhs(2 * k) = -hh(2) * vv(2);
    M.row(2 * k + 1) << d1(0) * d2(0), d1(1) * d2(1);
    rhs(2 * k + 1) = -d1(2) * d2(2);
  }
  const Eigen::Vector2d f = M.jacobiSvd(Eigen::ComputeThinU | Eigen::ComputeThinV).solve(rhs);
  Mat3 K = A;
  K(0, 0) = std::sqrt(std::abs(1.0 / f(0)));
  K(1, 1) = std::sqrt(std::abs(1.0 / f(1)));
  if (!plausible(K, w, h)) return std::nullopt;
  return K;
}

SE3 poseFromHomography(const Mat3& K, const Mat3& H) {
  const Mat3 M = K.inverse() * H;
  double lambda = 1.0 / M.col(0).norm();
  if ((lambda * M.col(2)).z() < 0) lambda = -lambda;  // board in front of the camera
  Mat3 R;
  R.col(0) = lambda * M.col(0);
  R.col(1) = lambda * M.col(1);
  R.col(2) = R.col(0).cross(R.col(1));
  const Eigen::JacobiSVD<Mat3> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 Rn = svd.matrixU() * svd.matrixV().transpose();
  if (Rn.determinant() < 0) Rn = -Rn;
  return SE3(Rn, lambda * M.col(2));
}

double tiltDeg(const Mat3& R_C_board) {
  return std::acos(std::min(1.0, std::abs(R_C_board(2, 2)))) * 180.0 / M_PI;
}

// Sum of squared errors of one view (pixels^2), via the analytic model.
double viewSse(const PinholeRadtan& cam, const SE3& T_C_board, const std::vector<Vec3>& board,
               const std::vector<Vec2>& px) {
  double s = 0.0;
  for (size_t i = 0; i < board.size(); ++i) {
    const Vec3 p = T_C_board * board[i];
    s += p.z() > 0 ? (cam.project(p) - px[i]).squaredNorm() : 1e12;
  }
  return s;
}

std::string joinNames(const std::vector<std::string>& names) {
  std::string s;
  for (size_t i = 0; i < names.size(); ++i) s += (i ? ", " : "") + names[i];
  return s;
}

// The initial camera and board poses of the usable views; marks the others with a reason.
Mat3 initialise(const BoardSpec& board, const std::vector<ViewObservation>& views, int w, int h,
                const CalibrationOptions& o, std::vector<ViewResult>& results,
                std::vector<Mat3>& Hs) {
  const std::vector<Vec3> P = board.corners();
  std::vector<Mat3> good_H;
  Hs.assign(views.size(), Mat3::Zero());
  for (size_t i = 0; i < views.size(); ++i) {
    ViewResult& r = results[i];
    if (static_cast<int>(views[i].corners.size()) != board.size()) {
      r.reason = "has " + std::to_string(views[i].corners.size()) + " corners, the board " +
                 std::to_string(board.size());
      continue;
    }
    const bool finite = std::all_of(views[i].corners.begin(), views[i].corners.end(),
                                    [](const Vec2& p) { return p.allFinite(); });
    if (!finite) {
      r.reason = "non-finite corner coordinates";
      continue;
    }
    const auto H = homography(P, views[i].corners);
    if (!H) {
      r.reason = "degenerate corners (no homography)";
      continue;
    }
    Hs[i] = *H;
    // Tilt with a nominal camera: for a board parallel to the image, K^-1 H keeps r3 = z
    // whatever the focal length, so this is a fair test of Zhang's degenerate case.
    Mat3 Knom = Mat3::Identity();
    Knom(0, 0) = Knom(1, 1) = 0.5 * (w + h);
    Knom(0, 2) = w / 2.0;
    Knom(1, 2) = h / 2.0;
    r.tilt_deg = tiltDeg(poseFromHomography(Knom, *H).rotationMatrix());
    r.used = true;
    good_H.push_back(*H);
  }
  std::vector<std::string> used_names, all_names;
  double max_tilt = 0.0;
  for (size_t i = 0; i < views.size(); ++i) {
    all_names.push_back(views[i].name);
    if (results[i].used) {
      used_names.push_back(views[i].name);
      max_tilt = std::max(max_tilt, results[i].tilt_deg);
    }
  }
  if (static_cast<int>(good_H.size()) < o.min_views) {
    std::string why;
    for (size_t i = 0; i < views.size(); ++i) {
      if (!results[i].used) why += "\n  " + views[i].name + ": " + results[i].reason;
    }
    throw Error("calibration needs at least " + std::to_string(o.min_views) +
                " usable views, got " + std::to_string(good_H.size()) +
                (used_names.empty() ? "" : " (" + joinNames(used_names) + ")") + why);
  }
  if (max_tilt < o.min_tilt_deg) {
    throw Error("all " + std::to_string(good_H.size()) + " views are nearly fronto-parallel " +
                "(largest board tilt " + fmt("%.1f", max_tilt) + " deg < " +
                fmt("%.1f", o.min_tilt_deg) +
                " deg): the focal length cannot be determined; tilt the board 20-45 deg. Views: " +
                joinNames(used_names));
  }
  auto K = zhangClosedForm(good_H, w, h, o.estimate_skew);
  if (!K) K = centredIntrinsics(good_H, w, h);
  if (!K) {
    throw Error("closed-form initialisation failed on views " + joinNames(used_names) +
                " (no plausible focal length)");
  }
  for (size_t i = 0; i < views.size(); ++i) {
    if (results[i].used) results[i].T_C_board = poseFromHomography(*K, Hs[i]);
  }
  return *K;
}

// Per-view pose refinement with the intrinsics held: a good start for the joint solve.
void refinePose(const std::vector<Vec3>& P, const std::vector<Vec2>& px, Intrinsics& intr,
                PoseBlock& pose, const CalibrationOptions& o) {
  ceres::Problem problem;
  for (size_t k = 0; k < P.size(); ++k) {
    problem.AddResidualBlock(CornerCost::Create(P[k], px[k]), nullptr, intr.data(), pose.q.data(),
                             pose.t.data());
  }
  problem.SetParameterBlockConstant(intr.data());
  problem.SetManifold(pose.q.data(), new ceres::EigenQuaternionManifold);
  ceres::Solver::Options s = solverOptions(o);
  s.linear_solver_type = ceres::DENSE_QR;
  ceres::Solver::Summary summary;
  ceres::Solve(s, &problem, &summary);
}

int freeIntrinsics(const CalibrationOptions& o) {
  return kNumIntrinsics - static_cast<int>(fixedIntrinsics(o).size());
}

// Rejects the views above the threshold (keeping at least min_views); true if any was.
bool rejectOutliers(std::vector<ViewResult>& results, const CalibrationOptions& o) {
  std::vector<double> rms;
  for (const auto& r : results)
    if (r.used) rms.push_back(r.rms_px);
  if (rms.empty()) return false;
  std::vector<double> sorted = rms;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  const double thr = std::max(o.outlier_factor * median, o.outlier_min_rms_px);
  // Worst first, so that the minimum number of views survives.
  std::vector<size_t> order;
  for (size_t i = 0; i < results.size(); ++i)
    if (results[i].used && results[i].rms_px > thr) order.push_back(i);
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return results[a].rms_px > results[b].rms_px; });
  int used = static_cast<int>(rms.size());
  bool any = false;
  for (size_t i : order) {
    if (used <= o.min_views) break;
    results[i].used = false;
    results[i].reason = "outlier: RMS " + fmt("%.3f", results[i].rms_px) + " px > " +
                        fmt("%.3f", thr) + " px (max(" + fmt("%.1f", o.outlier_factor) +
                        " x median " + fmt("%.3f", median) + ", " +
                        fmt("%.2f", o.outlier_min_rms_px) + "))";
    --used;
    any = true;
  }
  return any;
}

Intrinsics intrinsicsFromK(const Mat3& K) {
  Intrinsics v = Intrinsics::Zero();
  v << K(0, 0), K(1, 1), K(0, 2), K(1, 2), K(0, 1), 0, 0, 0, 0, 0;
  return v;
}

}  // namespace

DistortionModel parseDistortionModel(const std::string& name) {
  if (name == "radtan4") return DistortionModel::Radtan4;
  if (name == "radtan5") return DistortionModel::Radtan5;
  throw Error("distortion model '" + name + "': expected radtan4 or radtan5");
}

MonoCalibration calibrateMono(const BoardSpec& board, const std::vector<ViewObservation>& views,
                              int width, int height, const CalibrationOptions& o) {
  if (width <= 0 || height <= 0) throw Error("calibrateMono: empty image size");
  MonoCalibration out;
  out.views.resize(views.size());
  for (size_t i = 0; i < views.size(); ++i) out.views[i].name = views[i].name;
  std::vector<Mat3> Hs;
  const Mat3 K0 = initialise(board, views, width, height, o, out.views, Hs);
  const std::vector<Vec3> P = board.corners();

  Intrinsics intr = intrinsicsFromK(K0);
  std::vector<PoseBlock> poses(views.size());
  for (size_t i = 0; i < views.size(); ++i) {
    if (!out.views[i].used) continue;
    poses[i] = PoseBlock::from(out.views[i].T_C_board);
    refinePose(P, views[i].corners, intr, poses[i], o);
  }

  PinholeRadtan cam;
  cam.width = width;
  cam.height = height;
  for (int round = 0; round < 10; ++round) {
    ceres::Problem problem;
    int n_views = 0;
    for (size_t i = 0; i < views.size(); ++i) {
      if (!out.views[i].used) continue;
      ++n_views;
      for (size_t k = 0; k < P.size(); ++k) {
        problem.AddResidualBlock(CornerCost::Create(P[k], views[i].corners[k]), nullptr,
                                 intr.data(), poses[i].q.data(), poses[i].t.data());
      }
      problem.SetManifold(poses[i].q.data(), new ceres::EigenQuaternionManifold);
    }
    setIntrinsicsBlock(problem, intr.data(), o);
    ceres::Solver::Summary summary;
    ceres::Solve(solverOptions(o), &problem, &summary);
    if (!summary.IsSolutionUsable()) {
      throw Error("calibration solve failed: " + summary.message);
    }
    cam.setIntrinsics(intr);
    double sse = 0.0;
    int n_corners = 0;
    for (size_t i = 0; i < views.size(); ++i) {
      if (!out.views[i].used) continue;
      out.views[i].T_C_board = poses[i].se3();
      const double s = viewSse(cam, out.views[i].T_C_board, P, views[i].corners);
      out.views[i].rms_px = std::sqrt(s / P.size());
      sse += s;
      n_corners += static_cast<int>(P.size());
    }
    out.rms_px = std::sqrt(sse / n_corners);
    out.views_used = n_views;
    if (rejectOutliers(out.views, o)) continue;

    // Standard deviations: sigma^2 (J^T J)^-1 at the solution.
    const int dof = 2 * n_corners - (freeIntrinsics(o) + 6 * n_views);
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    ceres::Covariance cov(co);
    const std::vector<std::pair<const double*, const double*>> blocks = {
        {intr.data(), intr.data()}};
    if (dof > 0 && cov.Compute(blocks, &problem)) {
      Eigen::Matrix<double, kNumIntrinsics, kNumIntrinsics, Eigen::RowMajor> C;
      cov.GetCovarianceBlock(intr.data(), intr.data(), C.data());
      const double sigma2 = sse / dof;
      out.stddev = (C.diagonal() * sigma2).cwiseMax(0.0).cwiseSqrt();
    }
    break;
  }
  out.camera = cam;
  return out;
}

StereoCalibration calibrateStereo(const BoardSpec& board,
                                  const std::vector<StereoViewObservation>& views, int width,
                                  int height, const CalibrationOptions& o) {
  std::vector<ViewObservation> lv, rv;
  for (const auto& v : views) {
    lv.push_back({v.name, v.left});
    rv.push_back({v.name, v.right});
  }
  StereoCalibration out;
  out.left = calibrateMono(board, lv, width, height, o);
  out.right = calibrateMono(board, rv, width, height, o);
  out.views.resize(views.size());
  const std::vector<Vec3> P = board.corners();

  // (5.24)-(5.25) per view, then the median of the rotation vectors and translations.
  std::vector<Vec3> rotvecs, trans;
  for (size_t i = 0; i < views.size(); ++i) {
    ViewResult& r = out.views[i];
    r.name = views[i].name;
    const ViewResult &a = out.left.views[i], &b = out.right.views[i];
    if (!a.used || !b.used) {
      r.reason = !a.used ? "left: " + a.reason : "right: " + b.reason;
      r.rms_px = !a.used ? a.rms_px : b.rms_px;
      r.tilt_deg = !a.used ? a.tilt_deg : b.tilt_deg;
      continue;
    }
    r.used = true;
    r.tilt_deg = a.tilt_deg;
    r.T_C_board = a.T_C_board;
    const Mat3 Rl = a.T_C_board.rotationMatrix(), Rr = b.T_C_board.rotationMatrix();
    const Mat3 R = Rr * Rl.transpose();                                        // (5.24)
    const Vec3 T = b.T_C_board.translation() - R * a.T_C_board.translation();  // (5.25)
    rotvecs.push_back(logSO3(Quat(R)));
    trans.push_back(T);
  }
  if (static_cast<int>(rotvecs.size()) < o.min_views) {
    std::string why;
    for (const auto& r : out.views)
      if (!r.used) why += "\n  " + r.name + ": " + r.reason;
    throw Error("stereo calibration needs at least " + std::to_string(o.min_views) +
                " pairs usable in both cameras, got " + std::to_string(rotvecs.size()) + why);
  }
  auto median3 = [](const std::vector<Vec3>& v) {
    Vec3 m;
    for (int k = 0; k < 3; ++k) {
      std::vector<double> c;
      for (const auto& x : v) c.push_back(x[k]);
      std::nth_element(c.begin(), c.begin() + c.size() / 2, c.end());
      m[k] = c[c.size() / 2];
    }
    return m;
  };
  PoseBlock rig = PoseBlock::from(SE3(expSO3(median3(rotvecs)), median3(trans)));
  Intrinsics intr0 = out.left.camera.intrinsics(), intr1 = out.right.camera.intrinsics();
  std::vector<PoseBlock> poses(views.size());
  for (size_t i = 0; i < views.size(); ++i)
    if (out.views[i].used) poses[i] = PoseBlock::from(out.views[i].T_C_board);

  PinholeRadtan c0 = out.left.camera, c1 = out.right.camera;
  for (int round = 0; round < 10; ++round) {
    ceres::Problem problem;
    int n_views = 0;
    for (size_t i = 0; i < views.size(); ++i) {
      if (!out.views[i].used) continue;
      ++n_views;
      for (size_t k = 0; k < P.size(); ++k) {
        problem.AddResidualBlock(CornerCost::Create(P[k], views[i].left[k]), nullptr, intr0.data(),
                                 poses[i].q.data(), poses[i].t.data());
        problem.AddResidualBlock(RightCornerCost::Create(P[k], views[i].right[k]), nullptr,
                                 intr1.data(), poses[i].q.data(), poses[i].t.data(), rig.q.data(),
                                 rig.t.data());
      }
      problem.SetManifold(poses[i].q.data(), new ceres::EigenQuaternionManifold);
    }
    problem.SetManifold(rig.q.data(), new ceres::EigenQuaternionManifold);
    setIntrinsicsBlock(problem, intr0.data(), o);
    setIntrinsicsBlock(problem, intr1.data(), o);
    ceres::Solver::Summary summary;
    ceres::Solve(solverOptions(o), &problem, &summary);
    if (!summary.IsSolutionUsable()) throw Error("stereo solve failed: " + summary.message);
    c0.setIntrinsics(intr0);
    c1.setIntrinsics(intr1);
    const SE3 T_C1_C0 = rig.se3();
    double sse0 = 0.0, sse1 = 0.0;
    int n = 0;
    for (size_t i = 0; i < views.size(); ++i) {
      if (!out.views[i].used) continue;
      out.views[i].T_C_board = poses[i].se3();
      const double s0 = viewSse(c0, out.views[i].T_C_board, P, views[i].left);
      const double s1 = viewSse(c1, T_C1_C0 * out.views[i].T_C_board, P, views[i].right);
      out.views[i].rms_px = std::sqrt((s0 + s1) / (2.0 * P.size()));
      sse0 += s0;
      sse1 += s1;
      n += static_cast<int>(P.size());
    }
    out.rms_px = std::sqrt((sse0 + sse1) / (2.0 * n));
    out.left_rms_px = std::sqrt(sse0 / n);
    out.right_rms_px = std::sqrt(sse1 / n);
    out.views_used = n_views;
    if (rejectOutliers(out.views, o)) continue;

    const int dof = 4 * n - (2 * freeIntrinsics(o) + 6 + 6 * n_views);
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    ceres::Covariance cov(co);
    const std::vector<std::pair<const double*, const double*>> blocks = {
        {intr0.data(), intr0.data()},
        {intr1.data(), intr1.data()},
        {rig.q.data(), rig.q.data()},
        {rig.t.data(), rig.t.data()}};
    if (dof > 0 && cov.Compute(blocks, &problem)) {
      const double sigma2 = (sse0 + sse1) / dof;
      Eigen::Matrix<double, kNumIntrinsics, kNumIntrinsics, Eigen::RowMajor> C;
      cov.GetCovarianceBlock(intr0.data(), intr0.data(), C.data());
      out.stddev0 = (C.diagonal() * sigma2).cwiseMax(0.0).cwiseSqrt();
      cov.GetCovarianceBlock(intr1.data(), intr1.data(), C.data());
      out.stddev1 = (C.diagonal() * sigma2).cwiseMax(0.0).cwiseSqrt();
      Eigen::Matrix<double, 3, 3, Eigen::RowMajor> C3;
      cov.GetCovarianceBlockInTangentSpace(rig.q.data(), rig.q.data(), C3.data());
      // Ceres' quaternion tangent d rotates by 2|d| (Plus = [cos|d|, sin|d| d/|d|] * q):
      // twice its sigma is the rotation vector's.
      out.stddev_rot_C1_C0_rad = 2.0 * (C3.diagonal() * sigma2).cwiseMax(0.0).cwiseSqrt();
      cov.GetCovarianceBlock(rig.t.data(), rig.t.data(), C3.data());
      out.stddev_t_C1_C0_m = (C3.diagonal() * sigma2).cwiseMax(0.0).cwiseSqrt();
    }
    break;
  }
  out.rig.cam0 = c0;
  out.rig.cam1 = c1;
  out.rig.T_C0_C1 = rig.se3().inverse();
  out.rig.T_B_C0 = SE3::Identity();
  return out;
}

}  // namespace quadvio::calib
