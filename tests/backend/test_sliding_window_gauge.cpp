// The gauge after many marginalisations (issue 23): with first-estimate Jacobians on every
// factor touching a state of the prior (FirstEstimateCostFunction), the window's information
// after 100 marginalisations keeps the batch's null space exactly: 4 directions (x, y, z, yaw)
// without ranges, 3 with them (z observed). The start prior is made uninformative in the gauge
// (1 km, 1000 rad), so that the first marginalisation drops it (factorInformation keeps the
// eigenvalues above 1e-10 of the largest) and every later null direction is the factors' own.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cstdio>

#include "quadvio/backend/sliding_window.hpp"
#include "quadvio/sim/feature_camera.hpp"
#include "quadvio/sim/replay.hpp"
#include "quadvio/sim/trajectory_spline.hpp"
#include "sliding_window_fixtures.hpp"

namespace quadvio::backend {
namespace {

using namespace test_fixtures;

struct GaugeRun {
  int marginalisations = 0;
  int anchor_marginalisations = 0;  // of them, behind an anchor (the second oldest)
  int null_dims = 0;
  double largest_null_ratio = 0.0;   // the largest eigenvalue / top counted as null
  double smallest_kept_ratio = 0.0;  // the next one
};

// Every frame a keyframe, window of 5: ~110 frames give 100 marginalisations.
GaugeRun runGauge(bool first_estimate_jacobians, bool ranges, int anchor_min_shared_tracks = 0,
                  double amplitude = 1.0) {
  const SimSetup setup = makeSimSetup();
  const auto poses = makeTrajectory(0.6, 9.6, amplitude);
  SlidingWindowOptions o = shippedOptions();
  o.window.size = 5;
  o.window.keyframe_max_interval_s = 1e-3;
  o.window.first_estimate_jacobians = first_estimate_jacobians;
  o.window.anchor_min_shared_tracks = anchor_min_shared_tracks;
  o.solver.covariance = false;
  o.standstill.zero_velocity = false;
  o.ultrasonic.enabled = ranges;
  o.initialisation.sigma_position_m = 1e3;
  o.initialisation.sigma_yaw_rad = 1e3;
  WindowFlight f(setup, poses, 23, setup.featureCamera(0.5, 60, 123), o);
  f.fly([&] { return f.est.stats().num_marginalisations >= 100; });
  GaugeRun g;
  g.marginalisations = f.est.stats().num_marginalisations;
  g.anchor_marginalisations = f.est.stats().num_anchor_marginalisations;
  if (!f.est.initialised()) return g;
  const Eigen::MatrixXd H = f.est.windowHessian({true, ranges, false});
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H);
  const Eigen::VectorXd ev = es.eigenvalues();
  const double top = ev.maxCoeff();
  for (int i = 0; i < ev.size(); ++i) g.null_dims += ev[i] < 1e-15 * top ? 1 : 0;
  g.largest_null_ratio = g.null_dims > 0 ? ev[g.null_dims - 1] / top : 0.0;
  g.smallest_kept_ratio = ev[g.null_dims] / top;
  std::printf(
      "[sliding window] FEJ %s, ranges %s: %d marginalisations (%d behind an anchor), %d x %d, "
      "smallest eigenvalues / largest:",
      first_estimate_jacobians ? "on" : "off", ranges ? "on" : "off", g.marginalisations,
      g.anchor_marginalisations, static_cast<int>(H.rows()), static_cast<int>(H.cols()));
  for (int i = 0; i < 6; ++i) std::printf(" %.2e", ev[i] / top);
  std::printf("\n");
  return g;
}

TEST(SlidingWindowGauge, FirstEstimatesKeepTheNullSpaceOverAHundredMarginalisations) {
  const GaugeRun vi = runGauge(true, false);
  ASSERT_EQ(vi.marginalisations, 100);
  EXPECT_EQ(vi.anchor_marginalisations, 0);
  EXPECT_EQ(vi.null_dims, 4);
  const GaugeRun range = runGauge(true, true);
  ASSERT_EQ(range.marginalisations, 100);
  EXPECT_EQ(range.null_dims, 3);
}

// With an anchor keyframe (window.anchor_min_shared_tracks) the keyframe behind it leaves and its
// neighbours are joined through the prior: the same null spaces. Nearly hovering (a tenth of the
// motion), so that most marginalisations are behind the anchor (93 of 100).
TEST(SlidingWindowGauge, AnAnchorKeepsTheNullSpaceToo) {
  const GaugeRun vi = runGauge(true, false, 20, 0.1);
  ASSERT_EQ(vi.marginalisations, 100);
  EXPECT_GT(vi.anchor_marginalisations, 50);
  EXPECT_EQ(vi.null_dims, 4);
  const GaugeRun range = runGauge(true, true, 20, 0.1);
  ASSERT_EQ(range.marginalisations, 100);
  EXPECT_GT(range.anchor_marginalisations, 50);
  EXPECT_EQ(range.null_dims, 3);
}

// Without first estimates (the prior at x_lin, its states' other factors at the estimate), the
// unobservable directions gain information: the same run keeps fewer null directions. This is
// what the test above guards against (and shows it can fail).
TEST(SlidingWindowGauge, WithoutFirstEstimatesTheNullSpaceIsLost) {
  const GaugeRun vi = runGauge(false, false);
  ASSERT_EQ(vi.marginalisations, 100);
  EXPECT_LT(vi.null_dims, 4);
}

}  // namespace
}  // namespace quadvio::backend
