// The anchor keyframe (window.anchor_min_shared_tracks, docs/backend.md "Marginalisation"): while
// the oldest keyframe still sees the current tracks it stays and the keyframe behind it leaves.
// In a near-hover every landmark stays in view for the whole flight; marginalising the oldest
// keyframe would marginalise them all once per window length and restart the map from the
// current estimate, a random walk of the unobservable x, y and yaw. The anchor keeps the map.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "quadvio/backend/sliding_window.hpp"
#include "quadvio/sim/feature_camera.hpp"
#include "quadvio/sim/replay.hpp"
#include "quadvio/sim/trajectory_spline.hpp"
#include "sliding_window_fixtures.hpp"

namespace quadvio::backend {
namespace {

using namespace test_fixtures;

struct HoverRun {
  double rms_pos_err_m = 0.0;  // after 10 s, relative to the first estimate and its truth
  double final_pos_err_m = 0.0;
  double rms_vel_err_m_s = 0.0;
  int marginalisations = 0;
  int anchor_marginalisations = 0;
};

HoverRun runHover(int anchor_min_shared_tracks, std::uint64_t seed, double amplitude) {
  const SimSetup setup = makeSimSetup();
  const auto poses = makeTrajectory(0.6, 60.0, amplitude);
  SlidingWindowOptions o = shippedOptions();
  o.window.anchor_min_shared_tracks = anchor_min_shared_tracks;
  o.solver.covariance = false;
  WindowFlight f(setup, poses, seed,
                 setup.featureCamera(setup.sensors.camera.pixel_noise_px, 150, seed + 100), o);
  std::optional<SE3> T_est0, T_true0;
  Timestamp last_t = -1;
  double sum_sq = 0.0, sum_sq_v = 0.0;
  int n = 0;
  HoverRun r;
  while (!f.replay.done()) {
    f.replay.step(&f.feeder);
    if (!f.est.initialised()) continue;
    StateEstimate e;
    const sim::TrueState* truth = newFrameTruth(f.est, f.feeder, &last_t, &e);
    if (truth == nullptr) continue;
    if (!T_est0) {
      T_est0 = e.T_W_B;
      T_true0 = truth->T_W_B;
    }
    // Both relative to their first pose, in the estimator's W (the same yaw at the start).
    const Vec3 err = T_est0->quaternion() * ((T_est0->inverse() * e.T_W_B).translation() -
                                             (T_true0->inverse() * truth->T_W_B).translation());
    const Vec3 v_err =
        e.v_W_m_s - T_est0->quaternion() * (T_true0->quaternion().inverse() * truth->v_W_m_s);
    r.final_pos_err_m = err.norm();
    if (toSeconds(e.t_ns) < 10.0) continue;
    sum_sq += err.squaredNorm();
    sum_sq_v += v_err.squaredNorm();
    ++n;
  }
  r.rms_pos_err_m = n > 0 ? std::sqrt(sum_sq / n) : 1e9;
  r.rms_vel_err_m_s = n > 0 ? std::sqrt(sum_sq_v / n) : 1e9;
  r.marginalisations = f.est.stats().num_marginalisations;
  r.anchor_marginalisations = f.est.stats().num_anchor_marginalisations;
  std::printf(
      "[sliding window] hover, anchor_min_shared_tracks %d, seed %d: %d marginalisations (%d "
      "behind the anchor), position error rms %.2f mm (final %.2f mm), velocity rms %.2f mm/s\n",
      anchor_min_shared_tracks, static_cast<int>(seed), r.marginalisations,
      r.anchor_marginalisations, 1e3 * r.rms_pos_err_m, 1e3 * r.final_pos_err_m,
      1e3 * r.rms_vel_err_m_s);
  return r;
}

// Half of a tenth of makeTrajectory's excursion (+-2.5 cm, +-2 cm, +-1 cm, +-0.9 deg of yaw) for
// 60 s: every frame sees nearly the same landmarks. With the anchor the start keyframe stays the
// whole flight; with the oldest out the map restarts every window length.
TEST(SlidingWindowAnchor, AnAnchorKeyframeHoldsTheHoverWhereTheOldestOutDrifts) {
  double sum_anchor = 0.0, sum_oldest = 0.0;
  for (std::uint64_t seed : {3u, 4u, 5u}) {
    const HoverRun anchor = runHover(40, seed, 0.05);
    const HoverRun oldest = runHover(0, seed, 0.05);
    EXPECT_GT(anchor.anchor_marginalisations, 0.9 * anchor.marginalisations);
    EXPECT_EQ(oldest.anchor_marginalisations, 0);
    EXPECT_LT(anchor.rms_pos_err_m, oldest.rms_pos_err_m);
    // The velocity does not pay for it.
    EXPECT_LT(anchor.rms_vel_err_m_s, 1.1 * oldest.rms_vel_err_m_s);
    sum_anchor += anchor.rms_pos_err_m;
    sum_oldest += oldest.rms_pos_err_m;
  }
  EXPECT_LT(sum_anchor, 0.8 * sum_oldest);
}

}  // namespace
}  // namespace quadvio::backend
