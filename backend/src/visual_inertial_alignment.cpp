// Visual-inertial alignment for a moving start (VINS-Mono §V with stereo structure;
// docs/backend.md, "Initialisation").
#include "quadvio/backend/visual_inertial_alignment.hpp"

#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <Eigen/Geometry>
#include <Eigen/QR>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include "quadvio/backend/factors/reprojection_factor.hpp"
#include "quadvio/backend/pose_manifold.hpp"
#include "quadvio/calib/rigid_alignment.hpp"
#include "quadvio/calib/triangulation.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {

namespace {

std::string fmt(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::string seconds(Timestamp t_ns) {
  return fmt(toSeconds(t_ns));
}

// One pair (first frame, frame k): the points of frame k mapped into the first frame's C0.
struct PairFit {
  SE3 T_C0first_C0k;
  int inliers = 0;
  double rms_m = 0.0;             // RMS distance of the inliers after the refit
  double spread_m = 0.0;          // RMS distance of the inlier points from their centroid
  std::vector<int> inlier_index;  // into the pair's point lists
};

// Stereo depth error grows with depth^2 (disparity noise): so does the inlier distance.
double inlierThreshold(double threshold_at_1m, double depth_m) {
  return threshold_at_1m * std::max(1.0, depth_m * depth_m);
}

// The calib module's seeded RANSAC over 3-point alignments (the book VO's, (7.10)-(7.17)), with
// the depth-scaled inlier distance, refit twice on the inliers. src: frame k's points, dst: the
// first frame's (same order).
PairFit fitPair(const std::vector<Vec3>& src, const std::vector<Vec3>& dst,
                const VisualInertialAlignmentOptions& o, std::uint32_t seed) {
  PairFit fit;
  if (src.size() < 3) return fit;
  calib::RansacOptions ro;
  ro.max_iterations = o.ransac_iterations;
  ro.seed = seed;
  ro.min_inliers = 3;
  ro.refit_rounds = 2;
  // Residual over the threshold at 1 m: the pair is an inlier when <= 1.
  const calib::RigidResidual residual = [&](const SE3& T, size_t k) {
    return (T * src[k] - dst[k]).norm() / inlierThreshold(o.ransac_threshold_m, dst[k].z());
  };
  const auto r = calib::ransacAlignPointSets(src, dst, residual, 1.0, ro);
  if (!r) return fit;
  const std::vector<int>& best = r->inliers;
  fit.T_C0first_C0k = r->fit.T_c_p;
  fit.inliers = static_cast<int>(best.size());
  fit.inlier_index = best;
  Vec3 centroid = Vec3::Zero();
  double sq = 0.0;
  for (int k : best) {
    const auto ku = static_cast<size_t>(k);
    sq += (fit.T_C0first_C0k * src[ku] - dst[ku]).squaredNorm();
    centroid += dst[ku];
  }
  centroid /= static_cast<double>(best.size());
  double spread = 0.0;
  for (int k : best) spread += (dst[static_cast<size_t>(k)] - centroid).squaredNorm();
  fit.rms_m = std::sqrt(sq / static_cast<double>(best.size()));
  fit.spread_m = std::sqrt(spread / static_cast<double>(best.size()));
  return fit;
}

// The rows of the velocity / gravity system for consecutive frames i, j = i + 1 (B0 frame):
//   v_i dt + g dt^2 / 2 = p_j - p_i - R_i dp_ij,     v_j - v_i - g dt = R_i dv_ij
// (Forster's deltas, gravity-free, in B_i; VINS-Mono §V-B with the scale known). Unknowns: the n
// velocities, then gravity as 3 free coordinates (kFree), as g0 + B w (kTangent, 2) or fixed at
// g0 (kFixed).
enum class GravityMode { kFree, kTangent, kFixed };

struct LinearSolve {
  bool ok = false;
  Eigen::VectorXd x;
  double residual_rms = 0.0;
};

struct PairRows {
  double dt = 0.0;
  Vec3 rhs_p, rhs_v;  // p_j - p_i - R_i dp, R_i dv
  double inv_sigma_p = 1.0, inv_sigma_v = 1.0;
};

LinearSolve solveVelocities(const std::vector<PairRows>& pairs, int n, GravityMode mode,
                            const Vec3& g0, const Eigen::Matrix<double, 3, 2>& B) {
  const int ng = mode == GravityMode::kFree ? 3 : mode == GravityMode::kTangent ? 2 : 0;
  const int cols = 3 * n + ng;
  const int rows = 6 * static_cast<int>(pairs.size());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(rows, cols);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(rows);
  for (size_t k = 0; k < pairs.size(); ++k) {
    const PairRows& pr = pairs[k];
    const int r = 6 * static_cast<int>(k), i = 3 * static_cast<int>(k), j = i + 3;
    const double dt = pr.dt, wp = pr.inv_sigma_p, wv = pr.inv_sigma_v;
    Mat3 Gp = 0.5 * dt * dt * Mat3::Identity(), Gv = -dt * Mat3::Identity();
    Vec3 bp = pr.rhs_p, bv = pr.rhs_v;
    A.block<3, 3>(r, i) = wp * dt * Mat3::Identity();
    A.block<3, 3>(r + 3, j) = wv * Mat3::Identity();
    A.block<3, 3>(r + 3, i) = -wv * Mat3::Identity();
    if (mode == GravityMode::kFree) {
      A.block<3, 3>(r, 3 * n) = wp * Gp;
      A.block<3, 3>(r + 3, 3 * n) = wv * Gv;
    } else {
      bp -= Gp * g0;
      bv -= Gv * g0;
      if (mode == GravityMode::kTangent) {
        A.block<3, 2>(r, 3 * n) = wp * Gp * B;
        A.block<3, 2>(r + 3, 3 * n) = wv * Gv * B;
      }
    }
    b.segment<3>(r) = wp * bp;
    b.segment<3>(r + 3) = wv * bv;
  }
  LinearSolve s;
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
  if (qr.rank() < cols) return s;
  s.x = qr.solve(b);
  if (!s.x.allFinite()) return s;
  s.residual_rms = std::sqrt((A * s.x - b).squaredNorm() / std::max(1, rows));
  s.ok = std::isfinite(s.residual_rms);
  return s;
}

// Two unit vectors spanning the plane orthogonal to g (VINS-Mono's TangentBasis).
Eigen::Matrix<double, 3, 2> tangentBasis(const Vec3& g) {
  const Vec3 a = g.normalized();
  Vec3 tmp = Vec3::UnitZ();
  if (std::abs(a.dot(tmp)) > 0.9) tmp = Vec3::UnitX();
  const Vec3 b = (tmp - a * a.dot(tmp)).normalized();
  Eigen::Matrix<double, 3, 2> B;
  B << b, a.cross(b);
  return B;
}

// Stereo bundle adjustment of the span (VINS-Mono's SfM step, with metric stereo points): poses
// T_B0_Bk (the first fixed) and 3-D points in B0, every left and right pixel a
// ReprojectionFactor (Huber at 2 sigma). The 3-D alignment is its start and outlier filter only:
// stereo depth at 5 m is uncertain to ~0.1 m (book rig), so aligned point clouds alone are off by
// degrees, the reprojections by hundredths of a degree (docs/backend.md, "Initialisation").
struct BundleResult {
  bool ok = false;
  std::string why;
  std::vector<double> rms_px, median_depth_m;
  std::vector<int> observations;
};

BundleResult bundleAdjust(const std::vector<FrameTracks>& frames, const calib::StereoRig& rig,
                          const std::vector<std::map<std::uint64_t, Vec3>>& points,
                          const std::vector<std::set<std::uint64_t>>& outliers,
                          const VisualInertialAlignmentOptions& o, std::vector<SE3>* T_B0_B) {
  BundleResult r;
  const size_t n = frames.size();
  PoseManifold manifold;
  ceres::HuberLoss loss(2.0);
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  std::vector<std::array<double, kPoseAmbientSize>> pose(n);
  for (size_t k = 0; k < n; ++k) {
    poseToBlock((*T_B0_B)[k], pose[k].data());
    problem.AddParameterBlock(pose[k].data(), kPoseAmbientSize, &manifold);
  }
  problem.SetParameterBlockConstant(pose[0].data());
  // A point enters when two frames see it; it starts at its first stereo triangulation.
  auto used = [&](size_t k, const FeatureTrack& ft) {
    return ft.left_px.allFinite() && outliers[k].count(ft.id) == 0;
  };
  std::map<std::uint64_t, int> seen;
  for (size_t k = 0; k < n; ++k) {
    for (const auto& ft : frames[k].features) seen[ft.id] += used(k, ft) ? 1 : 0;
  }
  std::map<std::uint64_t, std::array<double, 3>> lm;
  for (size_t k = 0; k < n; ++k) {
    for (const auto& [id, X] : points[k]) {
      if (seen[id] < 2 || lm.count(id) > 0 || outliers[k].count(id) > 0) continue;
      const Vec3 p = (*T_B0_B)[k] * (rig.T_B_C0 * X);
      lm[id] = {p.x(), p.y(), p.z()};
    }
  }
  const Eigen::Matrix2d sqrt_info = reprojectionSqrtInformation(o.pixel_sigma_px);
  const SE3 T_B_C1 = rig.T_B_C1();
  struct Obs {
    size_t frame;
    std::uint64_t id;
    Eigen::Vector2d px;
    bool right;
  };
  std::vector<Obs> obs;
  for (size_t k = 0; k < n; ++k) {
    for (const auto& ft : frames[k].features) {
      const auto it = lm.find(ft.id);
      if (it == lm.end() || !used(k, ft)) continue;
      obs.push_back({k, ft.id, ft.left_px, false});
      problem.AddResidualBlock(
          ReprojectionFactor::Create(rig.cam0, rig.T_B_C0, ft.left_px, sqrt_info), &loss,
          pose[k].data(), it->second.data());
      if (ft.right_px && ft.right_px->allFinite()) {
        obs.push_back({k, ft.id, *ft.right_px, true});
        problem.AddResidualBlock(
            ReprojectionFactor::Create(rig.cam1, T_B_C1, *ft.right_px, sqrt_info), &loss,
            pose[k].data(), it->second.data());
      }
    }
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = 20;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  if (!summary.IsSolutionUsable()) {
    r.why = "stereo bundle adjustment of the span failed (" + summary.message + ")";
    return r;
  }
  r.rms_px.assign(n, 0.0);
  r.observations.assign(n, 0);
  r.median_depth_m.assign(n, 1.0);
  std::vector<std::vector<double>> depth(n);
  for (size_t k = 0; k < n; ++k) (*T_B0_B)[k] = poseFromBlock(pose[k].data());
  for (const Obs& ob : obs) {
    const Vec3 p_B0 = Eigen::Map<const Vec3>(lm[ob.id].data());
    const SE3& T_B_C = ob.right ? T_B_C1 : rig.T_B_C0;
    Eigen::Vector2d e;
    if (!reprojectionResidual(ob.right ? rig.cam1 : rig.cam0, T_B_C, (*T_B0_B)[ob.frame], p_B0,
                              ob.px, &e)) {
      continue;
    }
    r.rms_px[ob.frame] += e.squaredNorm();
    ++r.observations[ob.frame];
    if (!ob.right)
      depth[ob.frame].push_back((T_B_C.inverse() * ((*T_B0_B)[ob.frame].inverse() * p_B0)).z());
  }
  for (size_t k = 0; k < n; ++k) {
    if (r.observations[k] > 0) r.rms_px[k] = std::sqrt(r.rms_px[k] / r.observations[k]);
    auto& d = depth[k];
    if (!d.empty()) {
      std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
      r.median_depth_m[k] = d[d.size() / 2];
    }
  }
  r.ok = true;
  return r;
}

}  // namespace

std::optional<Vec3> triangulateStereoPoint(const calib::StereoRig& rig, const Eigen::Vector2d& left,
                                           const Eigen::Vector2d& right, double min_depth_m,
                                           double max_depth_m, double max_reprojection_error_px) {
  const auto b0 = rig.cam0.unproject(left);
  const auto b1 = rig.cam1.unproject(right);
  if (!b0 || !b1) return std::nullopt;
  calib::ProjectionMatrix P0 = calib::ProjectionMatrix::Zero();
  P0.leftCols<3>().setIdentity();
  const SE3 T_C1_C0 = rig.T_C0_C1.inverse();
  calib::ProjectionMatrix P1;
  P1.leftCols<3>() = T_C1_C0.rotationMatrix();
  P1.col(3) = T_C1_C0.translation();
  const auto X = calib::triangulateLinear(P0, P1, b0->head<2>(), b1->head<2>());
  if (!X) return std::nullopt;
  if (X->z() < min_depth_m || X->z() > max_depth_m) return std::nullopt;
  const Vec3 p_C1 = T_C1_C0 * *X;
  if (p_C1.z() < min_depth_m) return std::nullopt;
  if ((rig.cam0.project(*X) - left).norm() > max_reprojection_error_px ||
      (rig.cam1.project(p_C1) - right).norm() > max_reprojection_error_px) {
    return std::nullopt;
  }
  return X;
}

VisualInertialAlignmentResult alignVisualInertial(const std::vector<FrameTracks>& frames,
                                                  const calib::StereoRig& rig,
                                                  const std::vector<ImuSample>& imu,
                                                  const VisualInertialAlignmentOptions& o) {
  VisualInertialAlignmentResult res;
  auto fail = [&res](const std::string& why) {
    res = VisualInertialAlignmentResult{};
    res.failure = "initialisation: moving start: " + why;
    return res;
  };
  const ImuNoiseParams& nz = o.imu_noise;
  if (!(nz.gyro_noise_density > 0.0 && nz.accel_noise_density > 0.0 && nz.gyro_random_walk > 0.0 &&
        nz.accel_random_walk > 0.0 &&
        std::isfinite(nz.gyro_noise_density + nz.accel_noise_density + nz.gyro_random_walk +
                      nz.accel_random_walk))) {
    return fail("IMU noise densities must be positive (imu.*)");
  }
  if (!(o.gravity_m_s2 > 0.0 && std::isfinite(o.gravity_m_s2))) {
    return fail("gravity " + fmt(o.gravity_m_s2) + " m/s^2 must be positive (imu.gravity_m_s2)");
  }
  if (!(o.pixel_sigma_px > 0.0 && std::isfinite(o.pixel_sigma_px))) {
    return fail("pixel sigma " + fmt(o.pixel_sigma_px) +
                " px must be positive (vision.pixel_sigma_px)");
  }
  const int n = static_cast<int>(frames.size());
  if (n < std::max(2, o.min_frames)) {
    return fail(std::to_string(n) + " frames in the span, need initialisation.moving_min_frames " +
                std::to_string(o.min_frames));
  }
  for (int k = 1; k < n; ++k) {
    if (frames[static_cast<size_t>(k)].t_ns <= frames[static_cast<size_t>(k - 1)].t_ns) {
      return fail("frame times not increasing at " + seconds(frames[static_cast<size_t>(k)].t_ns) +
                  " s");
    }
  }
  const Timestamp t0 = frames.front().t_ns, t1 = frames.back().t_ns;
  const std::string span = "[" + seconds(t0) + ", " + seconds(t1) + "] s";
  if (imu.empty()) return fail("no IMU samples for the span " + span);
  if (imu.front().t_ns > t0 || imu.back().t_ns < t1) {
    return fail("IMU covers [" + seconds(imu.front().t_ns) + ", " + seconds(imu.back().t_ns) +
                "] s, not the span " + span + " (initialisation.moving_window_s)");
  }
  {
    // Samples over the span: increasing, finite, no gap (the preintegration would bridge it).
    auto it = std::lower_bound(imu.begin(), imu.end(), t0,
                               [](const ImuSample& s, Timestamp t) { return s.t_ns < t; });
    if (it != imu.begin()) --it;
    for (; it != imu.end() && it->t_ns <= t1; ++it) {
      if (!it->gyro_rad_s.allFinite() || !it->accel_m_s2.allFinite()) {
        return fail("non-finite IMU sample at " + seconds(it->t_ns) + " s");
      }
      const auto next = it + 1;
      if (next == imu.end()) break;
      if (next->t_ns <= it->t_ns) return fail("IMU times not increasing at " + seconds(next->t_ns));
      const double gap_s = toSeconds(next->t_ns - it->t_ns);
      if (gap_s > o.max_imu_gap_s) {
        return fail("IMU gap of " + fmt(gap_s) + " s at " + seconds(it->t_ns) + " s, above " +
                    fmt(o.max_imu_gap_s) + " s: the IMU does not cover the span " + span);
      }
    }
  }

  // 1. Stereo points per frame (in that frame's C0), each frame aligned to the first.
  std::vector<std::map<std::uint64_t, Vec3>> points(static_cast<size_t>(n));
  res.frames.resize(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    const FrameTracks& f = frames[static_cast<size_t>(k)];
    for (const auto& ft : f.features) {
      if (!ft.right_px || !ft.left_px.allFinite() || !ft.right_px->allFinite()) continue;
      const auto X = triangulateStereoPoint(rig, ft.left_px, *ft.right_px, o.min_depth_m,
                                            o.max_depth_m, o.max_reprojection_error_px);
      if (X) points[static_cast<size_t>(k)][ft.id] = *X;
    }
    AlignedFrame& af = res.frames[static_cast<size_t>(k)];
    af.t_ns = f.t_ns;
    af.stereo_features = static_cast<int>(points[static_cast<size_t>(k)].size());
    if (af.stereo_features < o.min_stereo_features) {
      return fail("frame at " + seconds(f.t_ns) + " s has " + std::to_string(af.stereo_features) +
                  " stereo features, need initialisation.moving_min_features " +
                  std::to_string(o.min_stereo_features));
    }
  }
  const SE3 T_C0_B = rig.T_B_C0.inverse();
  std::vector<SE3> T_B0_B(static_cast<size_t>(n));
  std::vector<std::set<std::uint64_t>> outliers(static_cast<size_t>(n));
  res.frames[0].inliers = res.frames[0].stereo_features;
  for (int k = 1; k < n; ++k) {
    std::vector<Vec3> src, dst;
    std::vector<std::uint64_t> ids;
    for (const auto& [id, X] : points[static_cast<size_t>(k)]) {
      const auto it = points[0].find(id);
      if (it == points[0].end()) continue;
      src.push_back(X);
      dst.push_back(it->second);
      ids.push_back(id);
    }
    AlignedFrame& af = res.frames[static_cast<size_t>(k)];
    const PairFit fit = fitPair(src, dst, o, o.ransac_seed + static_cast<std::uint32_t>(k));
    if (fit.inliers < o.min_inliers) {
      return fail("frame at " + seconds(af.t_ns) + " s: " + std::to_string(fit.inliers) +
                  " RANSAC inliers of " + std::to_string(src.size()) +
                  " stereo features shared with the first frame, need "
                  "initialisation.moving_min_inliers " +
                  std::to_string(o.min_inliers));
    }
    af.inliers = fit.inliers;
    af.alignment_rms_m = fit.rms_m;
    T_B0_B[static_cast<size_t>(k)] = rig.T_B_C0 * fit.T_C0first_C0k * T_C0_B;
    std::set<std::uint64_t>& out = outliers[static_cast<size_t>(k)];
    out.insert(ids.begin(), ids.end());
    for (int i : fit.inlier_index) out.erase(ids[static_cast<size_t>(i)]);
  }
  // 1b. The stereo bundle adjustment of the span, started from the alignments.
  BundleResult ba;
  try {
    ba = bundleAdjust(frames, rig, points, outliers, o, &T_B0_B);
  } catch (const Error& e) {
    return fail(std::string("stereo bundle adjustment of the span failed: ") + e.what());
  }
  if (!ba.ok) return fail(ba.why);
  std::vector<double> sigma_p(static_cast<size_t>(n), 0.0), sigma_rot(static_cast<size_t>(n), 0.0);
  const double baseline_m = std::max(rig.baselineM(), 1e-3);
  double px_sq = 0.0;
  int px_n = 0;
  for (int k = 0; k < n; ++k) {
    const auto ku = static_cast<size_t>(k);
    res.frames[ku].reprojection_rms_px = ba.rms_px[ku];
    px_sq += ba.rms_px[ku] * ba.rms_px[ku] * ba.observations[ku];
    px_n += ba.observations[ku];
    // Weights of the linear solve (the first frame is the reference): from N stereo points at a
    // median depth z, the rotation is good to ~sigma_px / (f sqrt(N)) rad, the position to the
    // stereo depth error z^2 sqrt(2) sigma_px / (f b) over sqrt(N) (measured: 1-3 cm at 5 m).
    if (k == 0) continue;
    const double sq_n = std::sqrt(std::max(1.0, 0.5 * ba.observations[ku]));
    const double z = ba.median_depth_m[ku];
    sigma_rot[ku] = o.pixel_sigma_px / (rig.cam0.fx * sq_n);
    sigma_p[ku] = z * z * std::sqrt(2.0) * o.pixel_sigma_px / (rig.cam0.fx * baseline_m * sq_n);
  }
  res.reprojection_rms_px = px_n > 0 ? std::sqrt(px_sq / px_n) : 0.0;

  // 2. Gyro bias from each frame's rotation against the first (VINS-Mono §V-A uses consecutive
  // frames; against the first the bias acts over up to the whole span, so the same rotation
  // noise gives a finer bias): with dR(b + d) ~= dR Exp(J d) [F(44)],
  // J d ~= log(dR_0k^T R_0^T R_k) in least squares; re-preintegrated and repeated.
  PreintegrationOptions po;
  po.method = o.integration;
  po.gravity_W = gravityW(o.gravity_m_s2);
  std::vector<ImuPreintegration> from_first, pre;
  auto preintegrate = [&](const ImuBias& b, bool consecutive) {
    std::vector<ImuPreintegration> out;
    for (int k = 1; k < n; ++k) {
      const Timestamp ta = frames[static_cast<size_t>(consecutive ? k - 1 : 0)].t_ns;
      out.push_back(
          ImuPreintegration::between(imu, ta, frames[static_cast<size_t>(k)].t_ns, nz, b, po));
    }
    return out;
  };
  auto rotationResidual = [&](int k) {  // k >= 1
    const Quat& qk = T_B0_B[static_cast<size_t>(k)].quaternion();
    return logSO3(from_first[static_cast<size_t>(k - 1)].deltaR().conjugate() * qk);
  };
  ImuBias bias;
  try {
    // Three passes: the second removes the linearisation error of the first, the third checks.
    for (int pass = 0; pass < 3; ++pass) {
      from_first = preintegrate(bias, false);
      Mat3 A = Mat3::Zero();
      Vec3 b = Vec3::Zero();
      for (int k = 1; k < n; ++k) {
        const Mat3& J = from_first[static_cast<size_t>(k - 1)].dR_dbg();
        A += J.transpose() * J;
        b += J.transpose() * rotationResidual(k);
      }
      const Vec3 d = A.ldlt().solve(b);
      if (!d.allFinite()) return fail("gyro bias system singular (no rotation data)");
      bias.gyro_rad_s += d;
    }
    from_first = preintegrate(bias, false);
    pre = preintegrate(bias, true);
  } catch (const Error& e) {
    return fail(std::string("preintegration failed: ") + e.what());
  }
  double rot_sq = 0.0;
  for (int k = 1; k < n; ++k) rot_sq += rotationResidual(k).squaredNorm();
  res.rotation_residual_rms_rad = std::sqrt(rot_sq / (3.0 * (n - 1)));

  // 3. Velocities and gravity in B0, weighted by the fit's and the preintegration's sigmas.
  std::vector<PairRows> rows;
  constexpr double kMinSigmaP = 1e-4, kMinSigmaV = 1e-4;  // keep the noise-free case conditioned
  for (int k = 0; k + 1 < n; ++k) {
    const auto ku = static_cast<size_t>(k);
    const ImuPreintegration& p = pre[ku];
    const Mat3 Ri = T_B0_B[ku].rotationMatrix();
    PairRows pr;
    pr.dt = p.deltaTime_s();
    pr.rhs_p = T_B0_B[ku + 1].translation() - T_B0_B[ku].translation() - Ri * p.deltaP();
    pr.rhs_v = Ri * p.deltaV();
    const Mat9& C = p.covariance();
    const double var_p = sigma_p[ku] * sigma_p[ku] + sigma_p[ku + 1] * sigma_p[ku + 1] +
                         std::pow(p.deltaP().norm() * sigma_rot[ku], 2) +
                         C.block<3, 3>(6, 6).trace() / 3.0 + kMinSigmaP * kMinSigmaP;
    const double var_v = std::pow(p.deltaV().norm() * sigma_rot[ku], 2) +
                         C.block<3, 3>(3, 3).trace() / 3.0 + kMinSigmaV * kMinSigmaV;
    pr.inv_sigma_p = 1.0 / std::sqrt(var_p);
    pr.inv_sigma_v = 1.0 / std::sqrt(var_v);
    rows.push_back(pr);
  }
  const Eigen::Matrix<double, 3, 2> B0 = Eigen::Matrix<double, 3, 2>::Zero();
  LinearSolve s = solveVelocities(rows, n, GravityMode::kFree, Vec3::Zero(), B0);
  if (!s.ok) return fail("velocity / gravity system singular");
  const Vec3 g_free = s.x.tail<3>();
  res.gravity_norm_before_refinement_m_s2 = g_free.norm();
  const double g_err = std::abs(g_free.norm() - o.gravity_m_s2);
  if (g_err > o.max_gravity_error_m_s2) {
    return fail("|g| estimated " + fmt(g_free.norm()) + " m/s^2, | |g| - " + fmt(o.gravity_m_s2) +
                " | = " + fmt(g_err) + " above initialisation.moving_max_gravity_error_m_s2 " +
                fmt(o.max_gravity_error_m_s2));
  }
  // Gravity on its sphere (VINS-Mono's RefineGravity): g = g0 + B w, renormalised, 4 passes.
  Vec3 g = g_free.normalized() * o.gravity_m_s2;
  for (int pass = 0; pass < 4; ++pass) {
    const Eigen::Matrix<double, 3, 2> B = tangentBasis(g);
    s = solveVelocities(rows, n, GravityMode::kTangent, g, B);
    if (!s.ok) return fail("gravity refinement singular");
    g = (g + B * s.x.tail<2>()).normalized() * o.gravity_m_s2;
  }
  s = solveVelocities(rows, n, GravityMode::kFixed, g, B0);
  if (!s.ok) return fail("velocity system singular");
  res.residual_rms = s.residual_rms;

  // 4. W: gravity along -z_W (R_W_B0 maps up in B0 onto +z_W), yaw 0, origin at the first frame.
  Quat q = Quat::FromTwoVectors(-g.normalized(), Vec3::UnitZ());
  const Vec3 rpy = rollPitchYawFromRotation(q.toRotationMatrix());
  res.R_W_B0 = rotationFromRollPitchYaw(rpy.x(), rpy.y(), 0.0);
  const SE3 T_W_B0(res.R_W_B0, Vec3::Zero());
  for (int k = 0; k < n; ++k) {
    AlignedFrame& af = res.frames[static_cast<size_t>(k)];
    af.T_W_B = T_W_B0 * T_B0_B[static_cast<size_t>(k)];
    af.v_W = res.R_W_B0 * s.x.segment<3>(3 * k);
    if (!af.T_W_B.translation().allFinite() || !af.T_W_B.quaternion().coeffs().allFinite() ||
        !af.v_W.allFinite()) {
      return fail("non-finite state at " + seconds(af.t_ns) + " s");
    }
  }
  res.bias.gyro_rad_s = bias.gyro_rad_s;
  res.bias.accel_m_s2 = Vec3::Zero();
  if (!res.bias.gyro_rad_s.allFinite()) return fail("non-finite gyro bias");
  res.ok = true;
  return res;
}

}  // namespace quadvio::backend
