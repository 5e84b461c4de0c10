// The downward camera's frontend on rendered frames of the book's downward camera
// (config/sensors/book.yaml: 640 x 480, K of (5.19)) over the room's landing pad, against the
// exact truth: the pad's pose (§6.1.3.1), the flow velocity with and without the rotation
// compensation (§5.3, (6.4)-(6.8)), the prediction when the pad is hidden (§6.1.3.3), bad input.
// Frames carry 2 grey levels of white noise. Full tables: build/tests/pad_flow_tables
// (docs/results/pad_flow.md).
#include <gtest/gtest.h>

#include <random>

#include "pad_fixtures.hpp"
#include "quadvio/frontend/landing_pad.hpp"
#include "quadvio/sim/texture.hpp"

using namespace quadvio;
using namespace quadvio::frontend;

namespace {

LandingPadTrackerOptions shipped() {
  return LandingPadTrackerOptions::loadFile(std::string(QUADVIO_SOURCE_DIR) +
                                            "/config/frontend/down_camera.yaml");
}

double rotErrDeg(const SE3& a, const SE3& b) {
  return logSO3(a.quaternion().conjugate() * b.quaternion()).norm() * 180.0 / M_PI;
}

TEST(PadGeometry, DefaultsAreTheSimulatorsPad) {
  const sim::LandingPadPattern p = sim::defaultLandingPad();
  const LandingPadGeometry g;
  ASSERT_EQ(p.circle_centres_m.size(), 4u);
  const Eigen::Vector2d half(0.5 * p.size_u_m, 0.5 * p.size_v_m);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_LT((p.circle_centres_m[i] - half - g.centres_P_m[i]).norm(), 1e-12) << i;
    EXPECT_EQ(p.circle_radii_m[i], g.radii_m[i]) << i;
  }
  // And the scene's pad frame: circle i's centre in W is T_W_pad * (centre_P, 0).
  const test::PadWorld world(true, 0.4);
  const sim::LandingPadInfo& info = *world.scene.landingPad();
  for (size_t i = 0; i < 4; ++i) {
    const Vec3 c = info.T_W_pad * Vec3(g.centres_P_m[i].x(), g.centres_P_m[i].y(), 0.0);
    EXPECT_LT((c - info.circle_centres_W[i]).norm(), 1e-12) << i;
  }
}

struct PoseStats {
  std::vector<double> pos_cm, att_deg;
  int detected = 0;
};

PoseStats poseStats(const test::PadWorld& world, double h, bool centred, int n) {
  const LandingPadDetector det(world.camera, shipped().pad);
  std::mt19937 rng(static_cast<std::uint32_t>(100 * h) + (centred ? 1u : 0u));
  std::uniform_real_distribution<double> off(-0.1 * h, 0.1 * h), tilt(-5.0, 5.0),
      yaw(-180.0, 180.0), yaw_c(80.0, 100.0);
  const double d2r = M_PI / 180.0;
  PoseStats s;
  for (int k = 0; k < n; ++k) {
    const double dx = off(rng), dy = off(rng), r = tilt(rng) * d2r, p = tilt(rng) * d2r;
    const double y = (centred ? yaw_c(rng) : yaw(rng)) * d2r;
    const SE3 T_W_B = centred ? world.bodyWithPadAt(h, Eigen::Vector2d(319.5, 239.5), r, p, y)
                              : world.bodyOverPad(h, dx, dy, r, p, y);
    const PadObservation obs =
        det.detect(world.render(T_W_B, 2.0, static_cast<std::uint32_t>(k)), 0);
    if (obs.status != VisionStatus::kOk) continue;
    ++s.detected;
    const SE3 truth = world.truthT_P_C(T_W_B);
    s.pos_cm.push_back(100.0 * (obs.T_P_C.translation() - truth.translation()).norm());
    s.att_deg.push_back(rotErrDeg(obs.T_P_C, truth));
    EXPECT_TRUE(obs.p_P_C_cov_m2.allFinite());
  }
  return s;
}

// Done-when of issue 17: at 1.5 m the position error is <= 1 cm median.
TEST(PadPose, RenderedFramesAt1_5mAnd3m) {
  const test::PadWorld world;
  const PoseStats a = poseStats(world, 1.5, false, 20);
  EXPECT_GE(a.detected, 14);  // random yaw and offset: the pad sometimes leaves the view
  EXPECT_LE(test::percentile(a.pos_cm, 0.5), 1.0);
  EXPECT_LE(test::percentile(a.pos_cm, 0.95), 2.0);
  EXPECT_LE(test::percentile(a.att_deg, 0.5), 0.3);
  const PoseStats b = poseStats(world, 3.0, false, 20);
  EXPECT_GE(b.detected, 19);
  EXPECT_LE(test::percentile(b.pos_cm, 0.5), 2.0);
  // Low: at 0.75 m the pad fits the view only when centred and aligned with the image.
  const PoseStats c = poseStats(world, 0.75, true, 10);
  EXPECT_EQ(c.detected, 10);
  EXPECT_LE(test::percentile(c.pos_cm, 0.5), 0.5);
  std::printf(
      "pad pose median error: %.3f cm at 1.5 m (%d/20), %.3f cm at 3 m, %.3f cm at 0.75 m\n",
      test::percentile(a.pos_cm, 0.5), a.detected, test::percentile(b.pos_cm, 0.5),
      test::percentile(c.pos_cm, 0.5));
}

struct SequenceResult {
  std::vector<PadTrackerOutput> out;
  std::vector<SE3> T_W_B;
  double rmse_cm_s = 0.0;  ///< horizontal (x_C, y_C) flow velocity error
};

// 15 Hz frames of `traj`, optionally with circle 4 painted over (light disc) in frames
// [hide_from, hide_to).
SequenceResult runSequence(const test::PadWorld& world, const test::TestTrajectory& traj,
                           int frames, const LandingPadTrackerOptions& options, int hide_from = -1,
                           int hide_to = -1) {
  LandingPadTracker tracker(world.camera, world.T_B_C, options);
  SequenceResult r;
  const double dt = 1.0 / 15.0;
  double ss = 0.0;
  int n = 0;
  for (int k = 0; k < frames; ++k) {
    const SE3 T_W_B = traj.T_W_B(k * dt);
    GrayImage img = world.render(T_W_B, 2.0, static_cast<std::uint32_t>(k + 3));
    if (k >= hide_from && k < hide_to) img = world.hideCircle(img, T_W_B, 3);
    DownwardFrame f;
    f.t_ns = static_cast<Timestamp>(std::llround(k * dt * 1e9));
    f.gray = img;
    std::optional<Vec3> w;
    if (k > 0) w = test::meanRateB(r.T_W_B.back(), T_W_B, dt);
    const PadTrackerOutput out = tracker.process(f, w);
    if (k > 0 && out.flow.v_C_m_s) {
      const Vec3 truth =
          test::meanCameraVelocityC(r.T_W_B.back() * world.T_B_C, T_W_B * world.T_B_C, dt);
      ss += (*out.flow.v_C_m_s - truth).head<2>().squaredNorm();
      ++n;
    }
    EXPECT_TRUE(out.pad.T_P_C.translation().allFinite());
    EXPECT_TRUE(out.flow.pseudo_speed_C_1_s.allFinite());
    r.out.push_back(out);
    r.T_W_B.push_back(T_W_B);
  }
  r.rmse_cm_s = n ? 100.0 * std::sqrt(ss / n) : INFINITY;
  return r;
}

// Done-when of issue 17: the compensation lowers the flow error under roll/pitch motion.
TEST(FlowVelocity, RenderedHoverAndTranslationWithAndWithoutCompensation) {
  const test::PadWorld world;
  test::TestTrajectory traj;
  traj.p0_W = Vec3(-0.15, -0.05, 1.58);
  traj.tilt_amplitude_rad = 3.0 * M_PI / 180.0;
  LandingPadTrackerOptions on = shipped(), off = shipped();
  off.flow.compensate_rotation = false;
  const SequenceResult hover_on = runSequence(world, traj, 20, on);
  const SequenceResult hover_off = runSequence(world, traj, 20, off);
  traj.v_W = Vec3(0.2, 0.1, 0.0);
  const SequenceResult move_on = runSequence(world, traj, 20, on);
  const SequenceResult move_off = runSequence(world, traj, 20, off);
  std::printf("flow RMSE (cm/s): hover %.3f on / %.3f off, translation %.3f on / %.3f off\n",
              hover_on.rmse_cm_s, hover_off.rmse_cm_s, move_on.rmse_cm_s, move_off.rmse_cm_s);
  EXPECT_LT(hover_on.rmse_cm_s, 1.0);
  EXPECT_LT(move_on.rmse_cm_s, 1.0);
  EXPECT_GT(hover_off.rmse_cm_s, 10.0 * hover_on.rmse_cm_s);
  EXPECT_GT(move_off.rmse_cm_s, 10.0 * move_on.rmse_cm_s);
  for (size_t k = 1; k < move_on.out.size(); ++k) {
    EXPECT_EQ(move_on.out[k].flow.status, VisionStatus::kOk) << k;
    EXPECT_EQ(move_on.out[k].pad.status, VisionStatus::kOk) << k;
  }
}

// §6.1.3.3: circle 4 hidden for 10 frames (0.67 s): the centroids are predicted by the flow, the
// position stays within 5 cm, and the detection returns; hidden for 25 frames (1.67 s) with the
// shipped 1 s bound: predicted for 1 s, then lost, then detected again.
TEST(PadPrediction, HiddenPadIsPredictedThenLostThenRecovered) {
  const test::PadWorld world;
  test::TestTrajectory traj;
  traj.p0_W = Vec3(-0.12, -0.05, 1.58);
  traj.v_W = Vec3(0.06, 0.03, 0.0);  // slow enough that the pad stays in view for 34 frames
  traj.tilt_amplitude_rad = 2.0 * M_PI / 180.0;
  const LandingPadTrackerOptions o = shipped();
  ASSERT_EQ(o.max_prediction_s, 1.0);
  {
    const SequenceResult r = runSequence(world, traj, 24, o, 8, 18);
    double worst_cm = 0.0;
    for (int k = 8; k < 18; ++k) {
      const PadObservation& p = r.out[static_cast<size_t>(k)].pad;
      ASSERT_EQ(p.status, VisionStatus::kPredicted) << k;
      EXPECT_NEAR(p.since_detection_s, (k - 7) / 15.0, 1e-6);
      const SE3 truth = world.truthT_P_C(r.T_W_B[static_cast<size_t>(k)]);
      worst_cm = std::max(worst_cm, 100.0 * (p.T_P_C.translation() - truth.translation()).norm());
    }
    std::printf("prediction over 0.67 s: worst position error %.3f cm\n", worst_cm);
    EXPECT_LE(worst_cm, 5.0);
    for (int k = 18; k < 24; ++k) {
      EXPECT_EQ(r.out[static_cast<size_t>(k)].pad.status, VisionStatus::kOk) << k;
    }
  }
  {
    const SequenceResult r = runSequence(world, traj, 34, o, 5, 30);
    for (int k = 5; k < 30; ++k) {
      const PadObservation& p = r.out[static_cast<size_t>(k)].pad;
      const double since = (k - 4) / 15.0;
      EXPECT_EQ(p.status, since <= 1.0 + 1e-9 ? VisionStatus::kPredicted : VisionStatus::kLost)
          << k;
      EXPECT_NEAR(p.since_detection_s, since, 1e-6) << k;
      // The flow keeps measuring, with the ultrasonic-free depth of the predicted pad or none.
      EXPECT_NE(r.out[static_cast<size_t>(k)].flow.status, VisionStatus::kLost) << k;
    }
    for (int k = 30; k < 34; ++k) {
      EXPECT_EQ(r.out[static_cast<size_t>(k)].pad.status, VisionStatus::kOk) << k;
    }
  }
}

GrayImage uniform(std::uint8_t v) {
  GrayImage g;
  g.width = 640;
  g.height = 480;
  g.pixels = std::make_shared<const std::vector<std::uint8_t>>(640 * 480, v);
  return g;
}

// Bad input to the whole frontend: black, saturated and textureless frames between good ones,
// and a floor without the pad: lost or degraded, never NaN, never a throw.
TEST(DownCameraFrontend, BadInputIsLostOrDegradedNeverNaN) {
  const test::PadWorld world;
  const test::PadWorld no_pad(false);
  LandingPadTracker tracker(world.camera, world.T_B_C, shipped());
  test::TestTrajectory traj;
  traj.p0_W = Vec3(-0.1, -0.05, 1.58);
  Timestamp t = 0;
  auto feed = [&](const GrayImage& img) {
    t += 66666667;
    DownwardFrame f;
    f.t_ns = t;
    f.gray = img;
    const PadTrackerOutput out = tracker.process(f, Vec3(0.01, -0.02, 0.0), 1.5);
    EXPECT_TRUE(out.pad.T_P_C.translation().allFinite());
    EXPECT_TRUE(out.pad.p_P_C_cov_m2.allFinite());
    EXPECT_TRUE(out.flow.pseudo_speed_C_1_s.allFinite());
    EXPECT_TRUE(out.flow.pseudo_speed_cov.allFinite());
    if (out.flow.v_C_m_s) {
      EXPECT_TRUE(out.flow.v_C_m_s->allFinite());
    }
    return out;
  };
  const GrayImage good = world.render(traj.T_W_B(0.0), 2.0);
  for (std::uint8_t v : {0, 255, 128}) {
    tracker.reset();
    EXPECT_EQ(feed(good).pad.status, VisionStatus::kOk);
    const PadTrackerOutput bad = feed(uniform(v));
    // The pad may be predicted from the last flow only if the flow measured: it cannot here.
    EXPECT_EQ(bad.pad.status, VisionStatus::kLost) << int(v);
    EXPECT_TRUE(bad.flow.status == VisionStatus::kLost ||
                bad.flow.status == VisionStatus::kDegraded)
        << int(v);
    EXPECT_EQ(feed(uniform(v)).flow.status, VisionStatus::kLost) << int(v);
  }
  tracker.reset();
  for (int k = 0; k < 5; ++k) {
    const PadTrackerOutput out = feed(no_pad.render(traj.T_W_B(k / 15.0), 2.0));
    EXPECT_EQ(out.pad.status, VisionStatus::kLost) << k;
    if (k > 0) {
      // The floor's mosaic still gives flow; its depth comes from the altitude given.
      EXPECT_EQ(out.flow.status, VisionStatus::kOk) << k;
      ASSERT_TRUE(out.flow.v_C_m_s.has_value());
      EXPECT_EQ(out.flow.depth_m, 1.5);
    }
  }
}

}  // namespace
