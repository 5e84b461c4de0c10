// The road detector (§6.3.3.1-6.3.3.2) on frames rendered by the simulator against the truth of
// the camera's pose over config/scenes/road.yaml's road: omega (6.111) against f W / z (6.114),
// the altitude from 1/omega = K_im z (6.115), varsigma (6.116) and the road's angle, over
// altitudes 1.5-2.5 m and relative yaws +-20 deg; and the bad inputs (road out of view, a dark
// patch across it, one border missing, no image) with their status and no NaN.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/frontend/road_detector.hpp"
#include "quadvio/sim/renderer.hpp"
#include "quadvio/sim/scenario.hpp"
#include "quadvio/sim/scene.hpp"
#include "quadvio/sim/sensors.hpp"

namespace quadvio::frontend {
namespace {

const sim::DownCameraSimParams& downCamera() {
  static const sim::SensorSuiteParams s =
      sim::loadSensorSuite(std::string(QUADVIO_SOURCE_DIR) + "/config/sensors/book.yaml");
  return s.down_camera;
}

RoadDetectorOptions shippedOptions() {
  return RoadDetectorOptions::loadFile(std::string(QUADVIO_SOURCE_DIR) +
                                       "/config/frontend/road.yaml");
}

sim::SceneOptions roadScene() {
  return sim::loadSceneOptions(std::string(QUADVIO_SOURCE_DIR) + "/config/scenes/road.yaml");
}

/// What the level camera should measure at body pose T_W_B over `road`.
struct Truth {
  double omega_px, varsigma_px, angle_rad, z_m;
};
Truth truthAt(const sim::RoadInfo& road, const SE3& T_W_B) {
  const sim::DownCameraSimParams& d = downCamera();
  const SE3 T_road_C = road.T_W_road.inverse() * T_W_B * d.T_B_C;
  const Vec3 p = T_road_C.translation();
  const double f = d.camera.fx;
  const double W = road.pattern.width_m - road.pattern.border_m;  // border centre lines
  const double x_b = 0.5 * road.pattern.width_m;
  const Mat3 R_road_B = road.T_W_road.rotationMatrix().transpose() * T_W_B.rotationMatrix();
  // Body heading relative to the road's +y, counter-clockwise.
  const double yaw_rel = std::atan2(R_road_B(1, 0), R_road_B(0, 0)) - M_PI / 2;
  return {f * W / p.z(), f * (p.x() - x_b) / p.z(), std::remainder(yaw_rel, 2 * M_PI), p.z()};
}

struct Fixture {
  sim::Scene scene;
  std::unique_ptr<sim::Renderer> renderer;
  explicit Fixture(const sim::SceneOptions& o) : scene(sim::makeIndoorRoom(o)) {
    renderer = std::make_unique<sim::Renderer>(scene, downCamera().camera);
  }
  RgbImage render(const SE3& T_W_B) const {
    return renderer->renderRgb(T_W_B * downCamera().T_B_C);
  }
};

const Fixture& roadFixture() {
  static const Fixture f(roadScene());
  return f;
}

/// A body pose over the road: lateral offset from the barrier (road x), along-road distance,
/// body height, heading relative to the road, and a small tilt.
SE3 poseOverRoad(const sim::RoadInfo& road, double lateral_m, double along_m, double z_m,
                 double yaw_rel_rad, double roll_rad = 0.0, double pitch_rad = 0.0) {
  const Vec3 p = road.T_W_road * Vec3(0.5 * road.pattern.width_m + lateral_m, along_m, 0.0);
  const Mat3 R =
      (Eigen::AngleAxisd(M_PI / 2 + yaw_rel_rad, Vec3::UnitZ()) *
       Eigen::AngleAxisd(pitch_rad, Vec3::UnitY()) * Eigen::AngleAxisd(roll_rad, Vec3::UnitX()))
          .toRotationMatrix();
  return SE3(Quat(R), Vec3(p.x(), p.y(), z_m));
}

bool allFinite(const RoadObservation& o) {
  for (double v : {o.x_l1_px, o.x_l2_px, o.x_min_px, o.x_max_px, o.x_r1_px, o.x_r2_px, o.omega_px,
                   o.inv_omega_1_px, o.varsigma_px, o.road_angle_rad}) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

const char* problemName(RoadProblem p) {
  switch (p) {
    case RoadProblem::kNone:
      return "ok";
    case RoadProblem::kNoImage:
      return "no_image";
    case RoadProblem::kNoRoad:
      return "no_road";
    case RoadProblem::kOneBorder:
      return "one_border";
    case RoadProblem::kNoBarrier:
      return "no_barrier";
    default:
      return "inconsistent";
  }
}

// The shipped file equals the defaults in code, key by key: FrontendKeyPolicy.ShippedFiles/road
// (test_frontend_key_policy.cpp). The default ratios are the simulated road's.
TEST(RoadDetector, DefaultRatiosAreTheSimulatedRoads) {
  const RoadDetectorOptions b;
  const sim::RoadPattern rp = roadScene().road_pattern;
  EXPECT_NEAR(b.border_ratio, rp.border_m / (rp.width_m - rp.border_m), 1e-4);
  EXPECT_NEAR(b.barrier_ratio, rp.barrier_m / (rp.width_m - rp.border_m), 1e-4);
}

TEST(RoadDetector, UnknownKeyIsAnError) {
  EXPECT_THROW(
      RoadDetectorOptions::fromConfig(ConfigNode::fromString("{tau_r: 60, tau_x: 1}", "test")),
      ConfigError);
}

// The "Done when" table: altitude 1.5-2.5 m x relative yaw -20..20 deg, level body over the
// barrier. Where the whole road is in view the status is ok and the altitude from 1/omega is
// within 3 %; at 1.5 m the right border is out of view (the 1.6 m road fills the view from about
// 1.9 m) and the detector says so: one border, omega from the barrier and the other border.
TEST(RoadDetector, AltitudeLateralAndAngleOverAltitudesAndYaws) {
  const Fixture& fx = roadFixture();
  const sim::RoadInfo& road = *fx.scene.road();
  RoadDetector det(downCamera().camera, shippedOptions());
  const double K_im = roadKim(downCamera().camera.fx, road.pattern.width_m - road.pattern.border_m);
  std::printf(
      "[ table    ] z_body_m yaw_deg status       omega_err_%% z_err_%% varsigma_err_px "
      "angle_err_deg\n");
  double worst_z_pct = 0.0;
  int ok = 0, total = 0;
  for (double z : {1.5, 1.75, 2.0, 2.25, 2.5}) {
    for (double yaw_deg : {-20.0, -10.0, 0.0, 10.0, 20.0}) {
      const SE3 T_W_B = poseOverRoad(road, 0.0, 6.0, z, yaw_deg * M_PI / 180);
      const Truth t = truthAt(road, T_W_B);
      const RoadObservation o = det.detect(0, fx.render(T_W_B));
      ASSERT_TRUE(allFinite(o));
      ++total;
      const double z_est = o.inv_omega_1_px / K_im;
      const double z_err = o.omega_px > 0 ? 100.0 * (z_est - t.z_m) / t.z_m : 0.0;
      std::printf("[ table    ] %8.2f %7.0f %-12s %11.2f %7.2f %15.2f %13.2f\n", z, yaw_deg,
                  problemName(o.problem),
                  o.omega_px > 0 ? 100.0 * (o.omega_px - t.omega_px) / t.omega_px : 0.0, z_err,
                  o.varsigma_px - t.varsigma_px, (o.road_angle_rad - t.angle_rad) * 180 / M_PI);
      if (o.status == VisionStatus::kOk || o.status == VisionStatus::kDegraded) {
        EXPECT_LT(std::abs(z_err), 3.0) << z << " m, " << yaw_deg << " deg";
        EXPECT_NEAR(o.varsigma_px, t.varsigma_px, 4.0) << z << " m, " << yaw_deg << " deg";
        EXPECT_NEAR(o.road_angle_rad, t.angle_rad, 0.5 * M_PI / 180) << z << ", " << yaw_deg;
        worst_z_pct = std::max(worst_z_pct, std::abs(z_err));
      }
      if (o.status == VisionStatus::kOk) ++ok;
      if (z >= 2.0) {
        EXPECT_EQ(o.status, VisionStatus::kOk) << z << " m, " << yaw_deg << " deg";
      } else if (z == 1.5) {
        EXPECT_NE(o.status, VisionStatus::kOk) << "the right border cannot be in view";
      }
    }
  }
  std::printf("[ figures  ] road detector: %d of %d frames ok, worst altitude error %.2f %%\n", ok,
              total, worst_z_pct);
}

// Tilt: the attitude levels the lines (R_L_C); without it a 3 deg roll shifts varsigma by
// f tan(3 deg) = 32 px.
TEST(RoadDetector, AttitudeLevelsTheLines) {
  const Fixture& fx = roadFixture();
  const sim::RoadInfo& road = *fx.scene.road();
  RoadDetector det(downCamera().camera, shippedOptions());
  const double a = 3.0 * M_PI / 180;
  for (const auto& [roll, pitch] : {std::pair{a, 0.0}, std::pair{0.0, a}, std::pair{-a, a}}) {
    const SE3 T_W_B = poseOverRoad(road, 0.1, 7.0, 2.3, 0.1, roll, pitch);
    const Truth t = truthAt(road, T_W_B);
    const Mat3 R_L_C =
        RoadDetector::levelRotation(T_W_B.rotationMatrix(), downCamera().T_B_C.rotationMatrix());
    const RoadObservation o = det.detect(0, fx.render(T_W_B), R_L_C);
    ASSERT_EQ(o.status, VisionStatus::kOk);
    EXPECT_TRUE(o.levelled);
    EXPECT_NEAR(o.omega_px, t.omega_px, 0.02 * t.omega_px);
    EXPECT_NEAR(o.varsigma_px, t.varsigma_px, 4.0) << roll << " " << pitch;
    EXPECT_NEAR(o.road_angle_rad, t.angle_rad, 0.5 * M_PI / 180);
  }
}

TEST(RoadDetector, RoadOutOfViewIsLostWithoutNaN) {
  const Fixture& fx = roadFixture();
  const sim::RoadInfo& road = *fx.scene.road();
  RoadDetector det(downCamera().camera, shippedOptions());
  // 3 m beside the road, and past its end.
  for (const SE3& T_W_B : {poseOverRoad(road, 3.0, 6.0, 2.3, 0.0),
                           poseOverRoad(road, 0.0, road.pattern.length_m + 3.0, 2.3, 0.0)}) {
    const RoadObservation o = det.detect(0, fx.render(T_W_B));
    EXPECT_EQ(o.status, VisionStatus::kLost);
    EXPECT_EQ(o.problem, RoadProblem::kNoRoad) << problemName(o.problem);
    EXPECT_TRUE(allFinite(o));
    EXPECT_EQ(o.inv_omega_1_px, 0.0);
  }
  // Drifting off to the left: the right border leaves the view first.
  const RoadObservation half = det.detect(0, fx.render(poseOverRoad(road, -0.6, 6.0, 2.3, 0.0)));
  EXPECT_EQ(half.status, VisionStatus::kDegraded) << problemName(half.problem);
  EXPECT_EQ(half.problem, RoadProblem::kOneBorder);
  EXPECT_EQ(half.borders_seen, 1);
  EXPECT_TRUE(allFinite(half));
}

TEST(RoadDetector, OneBorderMissing) {
  // A road painted without its right border: the right band is lane gray.
  sim::SceneOptions o = roadScene();
  o.road_pattern.border_rgb = Eigen::Vector3i(200, 20, 20);
  Fixture fx(o);
  const sim::RoadInfo& road = *fx.scene.road();
  RoadDetector det(downCamera().camera, shippedOptions());
  const SE3 T_W_B = poseOverRoad(road, 0.0, 6.0, 2.3, 0.05);
  const Truth t = truthAt(road, T_W_B);
  // Paint the right border gray in the image itself (the scene has one border colour).
  RgbImage img = fx.render(T_W_B);
  auto px = std::make_shared<std::vector<std::uint8_t>>(*img.pixels);
  const double split = downCamera().camera.cx - t.varsigma_px + 0.3 * t.omega_px;
  for (int y = 0; y < img.height; ++y) {
    for (int x = static_cast<int>(split); x < img.width; ++x) {
      std::uint8_t* p = px->data() + 3 * (static_cast<size_t>(y) * img.width + x);
      if (p[0] > 120 && p[1] < 80) p[0] = p[1] = p[2] = 200;
    }
  }
  img.pixels = px;
  const RoadObservation ob = det.detect(0, img);
  EXPECT_EQ(ob.status, VisionStatus::kDegraded);
  EXPECT_EQ(ob.problem, RoadProblem::kOneBorder) << problemName(ob.problem);
  EXPECT_EQ(ob.borders_seen, 1);
  EXPECT_TRUE(ob.barrier_seen);
  EXPECT_TRUE(allFinite(ob));
  // omega from the barrier and the left border alone is still f W / z.
  EXPECT_NEAR(ob.omega_px, t.omega_px, 0.03 * t.omega_px);
  EXPECT_NEAR(ob.varsigma_px, t.varsigma_px, 4.0);
}

TEST(RoadDetector, DarkPatchAcrossTheRoad) {
  sim::SceneOptions o = roadScene();
  o.road_pattern.dark_patch = true;
  o.road_pattern.dark_patch_v_m = Eigen::Vector2d(5.0, 7.0);
  Fixture fx(o);
  const sim::RoadInfo& road = *fx.scene.road();
  RoadDetector det(downCamera().camera, shippedOptions());
  // Over the patch's middle: the 2 m patch covers the whole view (1.7 m along the road at
  // 2.3 m): nothing to see, lost.
  {
    const RoadObservation ob = det.detect(0, fx.render(poseOverRoad(road, 0.0, 6.0, 2.3, 0.0)));
    EXPECT_EQ(ob.status, VisionStatus::kLost) << problemName(ob.problem);
    EXPECT_TRUE(allFinite(ob));
  }
  // At its edge, half the view dark: the road's lines in the other half still give the road.
  {
    const SE3 T_W_B = poseOverRoad(road, 0.05, 4.9, 2.3, 0.0);
    const Truth t = truthAt(road, T_W_B);
    const RoadObservation ob = det.detect(0, fx.render(T_W_B));
    EXPECT_EQ(ob.status, VisionStatus::kOk) << problemName(ob.problem);
    EXPECT_NEAR(ob.omega_px, t.omega_px, 0.03 * t.omega_px);
    EXPECT_TRUE(allFinite(ob));
  }
}

TEST(RoadDetector, BadImagesGiveNoImage) {
  RoadDetector det(downCamera().camera, shippedOptions());
  const RoadObservation empty = det.detect(0, RgbImage{});
  EXPECT_EQ(empty.problem, RoadProblem::kNoImage);
  EXPECT_EQ(empty.status, VisionStatus::kLost);
  auto px = std::make_shared<std::vector<std::uint8_t>>(3 * 10 * 10, 0);
  EXPECT_EQ(det.detect(0, RgbImage{10, 10, px}).problem, RoadProblem::kNoImage);  // wrong size
  // A black frame (camera blackout) and a saturated one: no road, no NaN.
  for (std::uint8_t v : {0, 255}) {
    auto full = std::make_shared<std::vector<std::uint8_t>>(3 * 640 * 480, v);
    const RoadObservation o = det.detect(0, RgbImage{640, 480, full});
    EXPECT_EQ(o.problem, RoadProblem::kNoRoad);
    EXPECT_TRUE(allFinite(o));
  }
}

}  // namespace
}  // namespace quadvio::frontend
