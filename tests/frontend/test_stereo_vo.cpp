#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "quadvio/core/error.hpp"
#include "quadvio/frontend/stereo_vo.hpp"

using namespace quadvio;
using namespace quadvio::frontend;

namespace {

// A rig like EuRoC's: 752x480, strong barrel distortion, 11 cm baseline, cameras looking along
// the body's x axis.
calib::StereoRig syntheticRig() {
  calib::StereoRig rig;
  for (calib::PinholeRadtan* c : {&rig.cam0, &rig.cam1}) {
    c->fx = 458.0;
    c->fy = 457.0;
    c->cx = 367.0;
    c->cy = 248.0;
    c->k1 = -0.28;
    c->k2 = 0.07;
    c->p1 = 2e-4;
    c->p2 = 1.8e-5;
    c->width = 752;
    c->height = 480;
  }
  rig.cam1.cx = 379.0;
  rig.cam1.fx = 457.5;
  // C0: z forward = body x, x right = body -y, y down = body -z.
  Mat3 R_B_C0;
  R_B_C0 << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  rig.T_B_C0 =
      SE3(R_B_C0 * expSO3(Vec3(0.01, -0.02, 0.015)).toRotationMatrix(), Vec3(0.05, 0.06, -0.02));
  rig.T_C0_C1 = SE3(expSO3(Vec3(0.002, -0.003, 0.001)), Vec3(0.110, -0.0002, 0.0009));
  return rig;
}

std::vector<Vec3> worldPoints(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> x(2.0, 8.0), y(-3.0, 3.0), z(-2.0, 2.0);
  std::vector<Vec3> p;
  for (int i = 0; i < n; ++i) p.emplace_back(x(rng), y(rng), z(rng));
  return p;
}

SE3 truePose(int k) {
  // 2 cm and about 0.6 deg per frame.
  return SE3(expSO3(Vec3(0.004, -0.006, 0.008) * k), Vec3(0.02 * k, -0.01 * k, 0.005 * k));
}

// Features of the points visible in both cameras at body pose T_W_B, ids = point indices.
FrameTracks observe(const calib::StereoRig& rig, const std::vector<Vec3>& pts, const SE3& T_W_B,
                    Timestamp t_ns) {
  FrameTracks ft;
  ft.t_ns = t_ns;
  const SE3 T_C0_W = (T_W_B * rig.T_B_C0).inverse();
  const SE3 T_C1_W = (T_W_B * rig.T_B_C1()).inverse();
  for (size_t i = 0; i < pts.size(); ++i) {
    const Vec3 p0 = T_C0_W * pts[i], p1 = T_C1_W * pts[i];
    if (p0.z() < 0.5 || p1.z() < 0.5) continue;
    const Eigen::Vector2d u0 = rig.cam0.project(p0), u1 = rig.cam1.project(p1);
    if (!rig.cam0.inImage(u0, 5) || !rig.cam1.inImage(u1, 5)) continue;
    FeatureTrack f;
    f.id = i;
    f.left_px = u0;
    f.right_px = u1;
    ft.features.push_back(f);
  }
  return ft;
}

}  // namespace

TEST(StereoVoMath, TriangulationThroughTheRigIsInTheBodyFrame) {
  const calib::StereoRig rig = syntheticRig();
  const RigProjections P = rigProjections(rig);
  std::mt19937 rng(4);
  int checked = 0;
  for (const Vec3& X_B : worldPoints(200, rng)) {
    const Vec3 p0 = rig.T_B_C0.inverse() * X_B, p1 = rig.T_B_C1().inverse() * X_B;
    // (7.2)-(7.3): P X is the normalised image point up to scale.
    EXPECT_LT(((P.P0 * X_B.homogeneous()).hnormalized() - p0.hnormalized()).norm(), 1e-12);
    EXPECT_LT(((P.P1 * X_B.homogeneous()).hnormalized() - p1.hnormalized()).norm(), 1e-12);
    const Eigen::Vector2d u0 = rig.cam0.project(p0), u1 = rig.cam1.project(p1);
    if (!rig.cam0.inImage(u0) || !rig.cam1.inImage(u1)) continue;
    const auto X = triangulateInBody(rig, P, u0, u1);
    ASSERT_TRUE(X.has_value());
    EXPECT_LT((*X - X_B).norm(), 1e-7 * X_B.norm());
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

class StereoVoSequence : public ::testing::TestWithParam<std::string> {};

TEST_P(StereoVoSequence, FollowsAKnownMotionWithOutliers) {
  const calib::StereoRig rig = syntheticRig();
  std::mt19937 rng(8);
  const auto pts = worldPoints(400, rng);
  StereoVoOptions o;
  o.reference_mode = GetParam();
  StereoVo vo(rig, o, truePose(0));
  std::uniform_real_distribution<double> jump(4.0, 15.0);
  for (int k = 0; k < 25; ++k) {
    FrameTracks ft = observe(rig, pts, truePose(k), 1000 + k * 50'000'000LL);
    // Tracking slips: a tenth of the features land on another pixel in both images at once, a
    // stereo-consistent but wrong 3-D point.
    int slipped = 0;
    for (FeatureTrack& f : ft.features) {
      if (k > 0 && (f.id + static_cast<std::uint64_t>(k)) % 10 == 0) {
        const Eigen::Vector2d d(jump(rng), -jump(rng));
        f.left_px += d;
        *f.right_px += d;
        ++slipped;
      }
    }
    const StereoVoResult r = vo.process(ft);
    ASSERT_EQ(r.measurement.status, VoMeasurement::Status::kOk) << "frame " << k;
    const SE3 err = truePose(k).inverse() * r.measurement.T_W_B;
    EXPECT_LT(err.translation().norm(), 1e-6) << "frame " << k;
    EXPECT_LT(logSO3(err.quaternion()).norm(), 1e-7) << "frame " << k;
    const Vec3 rpy = rollPitchYawFromRotation(truePose(k).rotationMatrix());
    EXPECT_LT((r.rpy_rad - rpy).norm(), 1e-6);
    if (k > 0) {
      EXPECT_TRUE(r.motion_estimated);
      EXPECT_LE(r.measurement.inliers, r.matched - slipped / 2);  // slips are (mostly) rejected
      EXPECT_GT(r.measurement.inliers, r.matched * 0.7);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(ReferenceModes, StereoVoSequence,
                         ::testing::Values("keyframe", "previous_frame"));

TEST(StereoVoRobustness, LostFramesHoldThePoseAndTheMotionIsRecoveredAfterwards) {
  const calib::StereoRig rig = syntheticRig();
  std::mt19937 rng(12);
  const auto pts = worldPoints(300, rng);
  StereoVoOptions o;
  o.reference_mode = "previous_frame";
  StereoVo vo(rig, o, truePose(0));
  ASSERT_EQ(vo.process(observe(rig, pts, truePose(0), 1)).measurement.status,
            VoMeasurement::Status::kOk);
  const SE3 held = vo.pose();
  // No stereo (right image missing upstream), then nothing at all, then too few points.
  FrameTracks no_right = observe(rig, pts, truePose(1), 2);
  for (auto& f : no_right.features) f.right_px.reset();
  FrameTracks few = observe(rig, pts, truePose(3), 4);
  few.features.resize(5);
  FrameTracks nan_px = observe(rig, pts, truePose(3), 5);
  for (auto& f : nan_px.features) f.left_px.x() = std::nan("");
  for (const FrameTracks& bad : {no_right, FrameTracks{3, {}}, few, nan_px}) {
    const StereoVoResult r = vo.process(bad);
    EXPECT_EQ(r.measurement.status, VoMeasurement::Status::kLost);
    EXPECT_EQ(r.measurement.t_ns, bad.t_ns);
    EXPECT_TRUE(r.measurement.T_W_B.matrix() == held.matrix());
    EXPECT_TRUE(r.rpy_rad.allFinite());
  }
  // The reference (frame 0) is kept: the motion over the whole gap is recovered.
  const StereoVoResult r = vo.process(observe(rig, pts, truePose(4), 6));
  EXPECT_EQ(r.measurement.status, VoMeasurement::Status::kOk);
  EXPECT_LT((truePose(4).inverse() * r.measurement.T_W_B).translation().norm(), 1e-6);
}

TEST(StereoVoRobustness, RestartsWhenTheReferenceIdsAreGone) {
  const calib::StereoRig rig = syntheticRig();
  std::mt19937 rng(13);
  const auto pts = worldPoints(300, rng);
  StereoVo vo(rig, StereoVoOptions{});
  vo.process(observe(rig, pts, truePose(0), 1));
  FrameTracks renamed = observe(rig, pts, truePose(1), 2);
  for (auto& f : renamed.features) f.id += 1000;  // the tracker restarted: all ids new
  EXPECT_EQ(vo.process(renamed).measurement.status, VoMeasurement::Status::kLost);
  FrameTracks next = observe(rig, pts, truePose(2), 3);
  for (auto& f : next.features) f.id += 1000;
  const StereoVoResult r = vo.process(next);
  EXPECT_EQ(r.measurement.status, VoMeasurement::Status::kOk);
  // Pose: identity held over the unknown gap, then the true motion from frame 1 to 2.
  const SE3 expected = truePose(1).inverse() * truePose(2);
  EXPECT_LT((expected.inverse() * r.measurement.T_W_B).translation().norm(), 1e-6);
}

TEST(StereoVoRobustness, IsDeterministic) {
  const calib::StereoRig rig = syntheticRig();
  std::mt19937 rng(21);
  const auto pts = worldPoints(300, rng);
  std::normal_distribution<double> noise(0.0, 0.1);  // LK's typical sub-pixel noise
  std::vector<FrameTracks> frames;
  for (int k = 0; k < 8; ++k) {
    FrameTracks ft = observe(rig, pts, truePose(k), k + 1);
    for (auto& f : ft.features) {
      f.left_px += Eigen::Vector2d(noise(rng), noise(rng));
      *f.right_px += Eigen::Vector2d(noise(rng), noise(rng));
    }
    frames.push_back(ft);
  }
  StereoVo a(rig, StereoVoOptions{}), b(rig, StereoVoOptions{});
  for (const FrameTracks& ft : frames) {
    const auto ra = a.process(ft), rb = b.process(ft);
    EXPECT_TRUE(ra.measurement.T_W_B.matrix() == rb.measurement.T_W_B.matrix());
    EXPECT_EQ(ra.measurement.inliers, rb.measurement.inliers);
  }
  // With 0.1 px noise on every pixel, 2 cm per frame at 2-8 m depth, 11 cm baseline: within 2 cm
  // after 7 frames (measured 6.5 mm; see docs/frontend.md for what 0.3 px does).
  EXPECT_LT((truePose(7).inverse() * a.pose()).translation().norm(), 0.02);
  EXPECT_LT(angularDistance(truePose(7).quaternion(), a.pose().quaternion()), 0.2 * M_PI / 180);
}

TEST(StereoVoOptionsTest, RejectsBadOptions) {
  StereoVoOptions o;
  o.reference_mode = "sometimes";
  EXPECT_THROW(StereoVo vo(syntheticRig(), o), Error);
  o = StereoVoOptions{};
  o.min_inliers = 2;
  EXPECT_THROW(StereoVo vo(syntheticRig(), o), Error);
}

namespace {

// Normalised observations of X_B in both cameras of a body at T_Bref_B (the reference is the
// origin), with Gaussian pixel noise.
std::optional<StereoPairObservation> observePair(const calib::StereoRig& rig, const Vec3& X_ref,
                                                 const SE3& T_c_p, double sigma_px,
                                                 std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, sigma_px);
  const SE3 T_C0_B = rig.T_B_C0.inverse(), T_C1_B = rig.T_B_C1().inverse();
  auto obs = [&](const SE3& T_C_B, const Vec3& X, double f, Eigen::Vector2d* x) {
    const Vec3 p = T_C_B * X;
    if (p.z() < 0.5) return false;
    *x = p.head<2>() / p.z() + Eigen::Vector2d(n(rng), n(rng)) / f;
    return true;
  };
  StereoPairObservation o;
  const Vec3 X_cur = T_c_p * X_ref;
  if (!obs(T_C0_B, X_ref, rig.cam0.fx, &o.ref0) || !obs(T_C1_B, X_ref, rig.cam1.fx, &o.ref1) ||
      !obs(T_C0_B, X_cur, rig.cam0.fx, &o.cur0) || !obs(T_C1_B, X_cur, rig.cam1.fx, &o.cur1)) {
    return std::nullopt;
  }
  return o;
}

}  // namespace

TEST(StereoRefinement, NoiseFreeConvergesToTheTruthFromAPerturbedStart) {
  const calib::StereoRig rig = syntheticRig();
  std::mt19937 rng(31);
  const SE3 T_true = truePose(1).inverse();  // X_c = T_c_p X_p
  std::vector<Vec3> X;
  std::vector<StereoPairObservation> obs;
  for (const Vec3& p : worldPoints(150, rng)) {
    if (const auto o = observePair(rig, p, T_true, 0.0, rng)) {
      X.push_back(p);
      obs.push_back(*o);
    }
  }
  ASSERT_GT(X.size(), 50u);
  const SE3 start = SE3(expSO3(Vec3(0.01, -0.008, 0.005)), Vec3(0.03, -0.02, 0.01)) * T_true;
  std::vector<Vec3> X_start = X;
  for (Vec3& p : X_start) p *= 1.02;  // depths off by 2 %
  const auto r =
      refineStereoMotion(start, X_start, obs, rig.T_B_C0.inverse(), rig.T_B_C1().inverse(),
                         rig.cam0.fx, rig.cam1.fx, StereoRefinementOptions{30, 1.0});
  ASSERT_TRUE(r.has_value());
  const SE3 e = T_true.inverse() * r->T_c_p;
  EXPECT_LT(e.translation().norm(), 1e-6);
  EXPECT_LT(logSO3(e.quaternion()).norm(), 1e-7);
  EXPECT_LT(r->rms_px_after, 1e-4);
  EXPECT_GT(r->rms_px_before, 1.0);
}

TEST(StereoRefinement, BeatsTheWeightedSvdOnNoisyStereoPoints) {
  // 0.3 px noise, points 2-8 m, 11 cm baseline: the SVD (7.10)-(7.17) on triangulated points
  // against the reprojection refinement from the SVD's answer, over 20 draws.
  const calib::StereoRig rig = syntheticRig();
  const RigProjections P = rigProjections(rig);
  const SE3 T_C0_B = rig.T_B_C0.inverse(), T_C1_B = rig.T_B_C1().inverse();
  const SE3 T_true = truePose(1).inverse();
  std::vector<double> svd_err, ba_err;
  for (int trial = 0; trial < 20; ++trial) {
    std::mt19937 rng(100 + trial);
    std::vector<Vec3> X_p, X_c, X_ref;
    std::vector<double> w;
    std::vector<StereoPairObservation> obs;
    for (const Vec3& p : worldPoints(120, rng)) {
      const auto o = observePair(rig, p, T_true, 0.3, rng);
      if (!o) continue;
      const auto a = calib::triangulateLinear(P.P0, P.P1, o->ref0, o->ref1);
      const auto b = calib::triangulateLinear(P.P0, P.P1, o->cur0, o->cur1);
      if (!a || !b) continue;
      X_p.push_back(*a);
      X_c.push_back(*b);
      const double zp = (T_C0_B * *a).z(), zc = (T_C0_B * *b).z();
      w.push_back(1.0 / (std::pow(zp, 4) + std::pow(zc, 4)));
      obs.push_back(*o);
    }
    ASSERT_GT(X_p.size(), 40u);
    const auto svd = alignPointSets(X_p, X_c, &w);
    ASSERT_TRUE(svd.has_value());
    const auto ba =
        refineStereoMotion(svd->T_c_p, X_p, obs, T_C0_B, T_C1_B, rig.cam0.fx, rig.cam1.fx);
    ASSERT_TRUE(ba.has_value());
    svd_err.push_back((T_true.inverse() * svd->T_c_p).translation().norm());
    ba_err.push_back((T_true.inverse() * ba->T_c_p).translation().norm());
    EXPECT_LE(ba->rms_px_after, ba->rms_px_before);
  }
  std::sort(svd_err.begin(), svd_err.end());
  std::sort(ba_err.begin(), ba_err.end());
  std::printf(
      "[ figures  ] 0.3 px noise, 20 draws: median translation error SVD %.2f mm, "
      "refined %.2f mm\n",
      svd_err[10] * 1e3, ba_err[10] * 1e3);
  EXPECT_LT(ba_err[10], 0.5 * svd_err[10]);
}

TEST(StereoRefinement, RejectsTooFewPoints) {
  const calib::StereoRig rig = syntheticRig();
  EXPECT_FALSE(refineStereoMotion(SE3(), {Vec3(1, 0, 5), Vec3(0, 1, 5)},
                                  std::vector<StereoPairObservation>(2), rig.T_B_C0.inverse(),
                                  rig.T_B_C1().inverse(), 458.0, 458.0)
                   .has_value());
}
