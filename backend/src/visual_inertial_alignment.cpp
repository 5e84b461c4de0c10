// Visual-inertial alignment for a moving start (VINS-Mono §V with stereo structure;
// docs/backend.md, "Initialisation"): the input checks and the sequence of the stages, which are
// in alignment/stereo_span.hpp (1) and alignment/inertial_alignment.hpp (2-4).
#include "quadvio/backend/visual_inertial_alignment.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include "quadvio/backend/alignment/inertial_alignment.hpp"
#include "quadvio/backend/alignment/stereo_span.hpp"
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
    const alignment::PairFit fit =
        alignment::fitPairToFirst(src, dst, o, o.ransac_seed + static_cast<std::uint32_t>(k));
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
  alignment::SpanBundleResult ba;
  try {
    ba = alignment::bundleAdjustSpan(frames, rig, points, outliers, o, &T_B0_B);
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

  // 2. Gyro bias from each frame's rotation against the first (VINS-Mono §V-B.1, Forster eq. 44;
  // alignment::estimateGyroBias), then the consecutive frames' preintegrations with it.
  PreintegrationOptions po;
  po.method = o.integration;
  po.gravity_W = gravityW(o.gravity_m_s2);
  std::vector<Timestamp> frame_t_ns;
  std::vector<Quat> q_B0_B;
  for (int k = 0; k < n; ++k) {
    frame_t_ns.push_back(frames[static_cast<size_t>(k)].t_ns);
    q_B0_B.push_back(T_B0_B[static_cast<size_t>(k)].quaternion());
  }
  const alignment::GyroBiasEstimate gb =
      alignment::estimateGyroBias(frame_t_ns, q_B0_B, imu, nz, po);
  if (!gb.ok) return fail(gb.failure);
  ImuBias bias;
  bias.gyro_rad_s = gb.gyro_rad_s;
  std::vector<ImuPreintegration> pre;
  try {
    pre = alignment::preintegrateFrames(frame_t_ns, imu, nz, bias, po, true);
  } catch (const Error& e) {
    return fail(std::string("preintegration failed: ") + e.what());
  }
  res.rotation_residual_rms_rad = gb.rotation_residual_rms_rad;

  // 3. Velocities and gravity in B0, weighted by the fit's and the preintegration's sigmas
  // (VINS-Mono §V-B.2 with the scale known), then gravity on its sphere (§V-B.3).
  using alignment::GravityMode;
  const std::vector<alignment::VelocityGravityRow> rows =
      alignment::velocityGravityRows(pre, T_B0_B, sigma_p, sigma_rot);
  const Eigen::Matrix<double, 3, 2> B0 = Eigen::Matrix<double, 3, 2>::Zero();
  alignment::LinearSolve s =
      alignment::solveVelocitiesAndGravity(rows, n, GravityMode::kFree, Vec3::Zero(), B0);
  if (!s.ok) return fail("velocity / gravity system singular");
  const Vec3 g_free = s.x.tail<3>();
  res.gravity_norm_before_refinement_m_s2 = g_free.norm();
  const double g_err = std::abs(g_free.norm() - o.gravity_m_s2);
  if (g_err > o.max_gravity_error_m_s2) {
    return fail("|g| estimated " + fmt(g_free.norm()) + " m/s^2, | |g| - " + fmt(o.gravity_m_s2) +
                " | = " + fmt(g_err) + " above initialisation.moving_max_gravity_error_m_s2 " +
                fmt(o.max_gravity_error_m_s2));
  }
  const std::optional<Vec3> g_refined =
      alignment::refineGravityOnSphere(rows, n, g_free, o.gravity_m_s2);
  if (!g_refined) return fail("gravity refinement singular");
  const Vec3 g = *g_refined;
  s = alignment::solveVelocitiesAndGravity(rows, n, GravityMode::kFixed, g, B0);
  if (!s.ok) return fail("velocity system singular");
  res.residual_rms = s.residual_rms;

  // 4. W: gravity along -z_W (R_W_B0 maps up in B0 onto +z_W), yaw 0, origin at the first frame.
  res.R_W_B0 = alignment::gravityAlignedRotation(g);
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
