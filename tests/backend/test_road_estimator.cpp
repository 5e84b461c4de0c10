// The road estimator (§6.3.3) on synthetic observations of a known motion: 1/omega and its rate
// (numerical differentiation, low-pass), varsigma' and the forward flow from the flow's
// pseudo-speeds (6.125)-(6.126) through the levelling rotation and the road's angle, the metric
// StateEstimate against the truth, and the statuses of missing road frames (held, then lost).
#include <gtest/gtest.h>

#include <cmath>

#include "quadvio/backend/road/road_estimator.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

using namespace quadvio;
using namespace quadvio::backend;

namespace {

constexpr double kF = 615.33303;
const RoadEstimatorOptions kOpt = [] {
  RoadEstimatorOptions o;
  return o;
}();

/// Road along +y_W from (-0.8, -2, 0); camera straight down, image x along the road's x at
/// road angle 0 (as the downward camera on a body heading along the road).
RoadGeometry geometry() {
  RoadGeometry g;
  g.T_W_road = SE3(Quat::Identity(), Vec3(-0.8, -2.0, 0.0));
  g.road_width_m = 1.6;
  Mat3 R_B_C;
  R_B_C << 0, -1, 0, -1, 0, 0, 0, 0, -1;  // config/sensors/book.yaml's mounting
  g.T_B_C = SE3(Quat(R_B_C), Vec3(0, 0, -0.08));
  return g;
}

RoadObservation observe(Timestamp t, double lateral_m, double z_m, double angle_rad) {
  RoadObservation o;
  o.t_ns = t;
  o.status = VisionStatus::kOk;
  o.problem = RoadProblem::kNone;
  o.f_px = kF;
  o.omega_px = kF * 1.52 / z_m;
  o.inv_omega_1_px = 1.0 / o.omega_px;
  o.varsigma_px = kF * lateral_m / z_m;
  o.road_angle_rad = angle_rad;
  return o;
}

}  // namespace

// The shipped file equals the defaults in code, key by key: BackendKeyPolicy.ShippedFiles/road
// (test_option_key_policy.cpp).

// A climb at 0.2 m/s: d/dt (1/omega) converges to K_im z'; the metric estimate follows z.
TEST(RoadEstimator, InverseOmegaRateFollowsTheClimb) {
  RoadEstimator est(kOpt, geometry());
  const Duration dt = static_cast<Duration>(1e9 / 15);
  const double K_im = roadKim(kF, 1.52);
  EXPECT_FALSE(est.roadState().has_value());
  EXPECT_EQ(est.estimate().status, StateEstimate::Status::kNotInitialised);
  for (int k = 0; k < 45; ++k) {
    est.addRoad(observe(k * dt, 0.0, 2.0 + 0.2 * toSeconds(k * dt), 0.0));
  }
  const RoadState s = *est.roadState();
  EXPECT_EQ(s.status, VisionStatus::kOk);
  EXPECT_NEAR(s.K_im_1_px_m, K_im, 1e-15);
  EXPECT_NEAR(s.inv_omega_rate_1_px_s, K_im * 0.2, 1e-3 * K_im * 0.2);
  const StateEstimate e = est.estimate();
  EXPECT_EQ(e.status, StateEstimate::Status::kTracking);
  // The camera at the last height; the body 8 cm above it (level body).
  EXPECT_NEAR(e.T_W_B.translation().z(), 2.0 + 0.2 * toSeconds(44 * dt) + 0.08, 1e-9);
  EXPECT_NEAR(e.v_W_m_s.z(), 0.2, 1e-3);
}

// Flow at a road angle: the pseudo-speed of a camera moving 0.3 m/s along the road and 0.1 m/s
// towards its right border gives f v / z along each, whatever the angle.
TEST(RoadEstimator, FlowGivesVarsigmaRateAndForwardFlow) {
  for (double angle : {0.0, 0.3, -0.2}) {
    RoadEstimator est(kOpt, geometry());
    const double z = 2.3;
    est.addRoad(observe(0, 0.05, z, angle));
    // In the level camera: road normal n = (cos a, sin a), direction d = (sin a, -cos a).
    const Eigen::Vector2d n(std::cos(angle), std::sin(angle)), d(std::sin(angle), -std::cos(angle));
    const Eigen::Vector2d v = 0.1 * n + 0.3 * d;
    FlowMeasurement f;
    f.t_ns = 1000;
    f.dt_ns = static_cast<Duration>(1e9 / 15);
    f.status = VisionStatus::kOk;
    f.pseudo_speed_C_1_s = Vec3(v.x(), v.y(), 0.0) / z;
    est.addFlow(f);
    const RoadState s = *est.roadState();
    EXPECT_TRUE(s.flow_valid);
    EXPECT_NEAR(s.varsigma_rate_px_s, kF * 0.1 / z, 1e-9) << angle;
    EXPECT_NEAR(s.forward_flow_px_s, kF * 0.3 / z, 1e-9) << angle;
    // The metric velocity in W: the road's x is W's x, its y W's y.
    const StateEstimate e = est.estimate();
    EXPECT_NEAR(e.v_W_m_s.x(), 0.1, 1e-9);
    EXPECT_NEAR(e.v_W_m_s.y(), 0.3, 1e-9);
    EXPECT_NEAR(e.T_W_B.translation().x(), 0.05, 1e-9);  // the barrier is at x_W = 0
  }
}

// No road: held as degraded for hold_s, then lost; a lost flow clears the rates; no NaN.
TEST(RoadEstimator, MissingRoadIsHeldThenLost) {
  RoadEstimator est(kOpt, geometry());
  est.addRoad(observe(0, 0.0, 2.3, 0.0));
  RoadObservation lost;
  lost.status = VisionStatus::kLost;
  lost.problem = RoadProblem::kNoRoad;
  lost.t_ns = fromSeconds(0.2);
  est.addRoad(lost);
  EXPECT_EQ(est.roadState()->status, VisionStatus::kDegraded);
  EXPECT_NEAR(est.roadState()->inv_omega_1_px, 2.3 / (kF * 1.52), 1e-12);  // held
  lost.t_ns = fromSeconds(0.5);
  est.addRoad(lost);
  EXPECT_EQ(est.roadState()->status, VisionStatus::kLost);
  EXPECT_EQ(est.estimate().status, StateEstimate::Status::kLost);
  FlowMeasurement f;
  f.status = VisionStatus::kLost;
  est.addFlow(f);
  EXPECT_FALSE(est.roadState()->flow_valid);
  const RoadState s = *est.roadState();
  for (double v : {s.inv_omega_1_px, s.inv_omega_rate_1_px_s, s.varsigma_px, s.varsigma_rate_px_s,
                   s.forward_flow_px_s, s.road_angle_rad}) {
    EXPECT_TRUE(std::isfinite(v));
  }
  // A degraded observation (one border) is used only with use_degraded.
  RoadEstimatorOptions strict = kOpt;
  strict.use_degraded = false;
  RoadEstimator e2(strict, geometry());
  RoadObservation one = observe(0, 0.0, 2.3, 0.0);
  one.status = VisionStatus::kDegraded;
  e2.addRoad(one);
  EXPECT_FALSE(e2.roadState().has_value());
}

namespace {

/// The range a beam along -z_B from t_B_U reads over the floor (z = 0) at body height h.
double rangeAt(double h_m, const Quat& q_W_B, const UltrasonicOptions& us) {
  const Mat3 R = q_W_B.toRotationMatrix();
  return (h_m + (R * us.t_B_U_m).z()) / R(2, 2);
}

}  // namespace

// The altimeter in the road state: the tilt-corrected height and its rate against a climb, an
// outlier refused while the road is seen, the height no longer valid once older than max_age_s,
// and the estimate's z from it when the road is lost.
TEST(RoadEstimator, AltimeterHeightRidesInTheRoadState) {
  RoadEstimator est(kOpt, geometry());
  const UltrasonicOptions& us = kOpt.ultrasonic;
  // Tilted 8 deg in roll, 5 in pitch, heading along the road.
  const Quat q = Quat(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()) *
                      Eigen::AngleAxisd(5 * M_PI / 180, Vec3::UnitY()) *
                      Eigen::AngleAxisd(8 * M_PI / 180, Vec3::UnitX()));
  auto height = [](Timestamp t) { return 2.0 + 0.2 * toSeconds(t); };
  const Duration dt_range = fromMilliseconds(50);
  const Duration dt_road = static_cast<Duration>(1e9 / 15);
  Timestamp next_road = 0;
  for (Timestamp t = 0; t <= fromSeconds(2.0); t += dt_range) {
    AttitudeSample a;
    a.t_ns = t;
    a.q_W_B = q;
    est.addAttitude(a);
    while (next_road <= t) {
      // The camera's height over the road: the body's plus the mounting, turned by q.
      const double z_cam = height(next_road) + (q * geometry().T_B_C.translation()).z();
      est.addRoad(observe(next_road, 0.0, z_cam, 0.0));
      next_road += dt_road;
    }
    RangeSample r;
    r.t_ns = t;
    r.range_m = rangeAt(height(t), q, us);
    est.addRange(r);
  }
  RoadState s = *est.roadState();
  EXPECT_TRUE(s.range_valid);
  EXPECT_NEAR(s.range_height_m, height(fromSeconds(2.0)), 1e-9);
  EXPECT_NEAR(s.range_rate_m_s, 0.2, 1e-6);
  // A multipath echo 1 m long while the road is seen: refused.
  RangeSample outlier;
  outlier.t_ns = fromSeconds(2.05);
  outlier.range_m = rangeAt(height(outlier.t_ns) + 1.0, q, us);
  est.addRange(outlier);
  EXPECT_NEAR(est.roadState()->range_height_m, height(fromSeconds(2.0)), 1e-9);
  // The road lost (no observation for hold_s), the altimeter still reading: the estimate's z is
  // its height; then the altimeter stops and its height goes stale after max_age_s.
  RoadObservation lost;
  lost.status = VisionStatus::kLost;
  lost.problem = RoadProblem::kNoRoad;
  lost.t_ns = fromSeconds(2.5);
  est.addRoad(lost);
  AttitudeSample a;
  a.t_ns = fromSeconds(2.5);
  a.q_W_B = q;
  est.addAttitude(a);
  RangeSample r;
  r.t_ns = fromSeconds(2.55);
  r.range_m = rangeAt(2.5, q, us);
  est.addRange(r);
  lost.t_ns = fromSeconds(2.6);
  est.addRoad(lost);
  s = *est.roadState();
  EXPECT_EQ(s.status, VisionStatus::kLost);
  EXPECT_TRUE(s.range_valid);
  EXPECT_NEAR(est.estimate().T_W_B.translation().z(), 2.5, 1e-9);
  lost.t_ns = fromSeconds(2.55 + us.max_age_s + 0.01);
  est.addRoad(lost);
  EXPECT_FALSE(est.roadState()->range_valid);
  EXPECT_EQ(est.roadState()->range_rate_m_s, 0.0);
}
