// Optical-flow velocity (§5.3) on synthetic views of a textured floor (the floor's image warped by
// the exact plane-induced homography, so every pixel's true motion is known): the pseudo-speeds
// against the true velocity / height, the rotation compensation (5.43), the prediction of points
// (6.9)-(6.10), and bad input. Rendered simulator frames are in test_down_camera_sim.cpp.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <random>

#include "book_cameras.hpp"
#include "quadvio/frontend/optical_flow.hpp"

using namespace quadvio;
using namespace quadvio::frontend;

namespace {

calib::PinholeRadtan bookCamera() {  // K of (5.19) at 640 x 480 (config/sensors/book.yaml)
  return test::bookDownCamera();
}

// Floor texture: 4 x 4 m at 2 mm per texel, blurred random blobs, centred on the origin of W.
struct Floor {
  cv::Mat texture;
  double m_per_texel = 0.002;
  Floor() {
    std::mt19937 rng(9);
    cv::Mat t(2000, 2000, CV_8UC1, cv::Scalar(128));
    for (int k = 0; k < 6000; ++k) {
      cv::circle(t, cv::Point(static_cast<int>(rng() % 2000), static_cast<int>(rng() % 2000)),
                 3 + static_cast<int>(rng() % 12), cv::Scalar(static_cast<double>(rng() % 256)), -1,
                 cv::LINE_AA);
    }
    cv::GaussianBlur(t, texture, cv::Size(5, 5), 1.2);
  }
  // The image of camera T_W_C (z_C the optical axis) looking at the floor z_W = 0.
  GrayImage view(const calib::PinholeRadtan& cam, const SE3& T_W_C) const {
    const SE3 T_C_W = T_W_C.inverse();
    const Mat3 R = T_C_W.rotationMatrix();
    Eigen::Matrix3d G;  // (X, Y, 1) on the floor -> image (homogeneous)
    G.col(0) = R.col(0);
    G.col(1) = R.col(1);
    G.col(2) = T_C_W.translation();
    Eigen::Matrix3d S;  // texel (i, j) -> (X, Y, 1)
    S << m_per_texel, 0, -1000 * m_per_texel, 0, m_per_texel, -1000 * m_per_texel, 0, 0, 1;
    const Eigen::Matrix3d H = cam.K() * G * S;
    cv::Mat Hcv(3, 3, CV_64F);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) Hcv.at<double>(r, c) = H(r, c);
    }
    cv::Mat out;
    cv::warpPerspective(texture, out, Hcv, cv::Size(cam.width, cam.height), cv::INTER_LINEAR);
    GrayImage g;
    g.width = cam.width;
    g.height = cam.height;
    g.pixels = std::make_shared<const std::vector<std::uint8_t>>(out.data, out.data + out.total());
    return g;
  }
};

const Floor& floorTexture() {
  static const Floor f;
  return f;
}

// A downward camera (z_C = -z_W, x_C along -y_W) at height h, tilted by `tilt` (rad, about W).
SE3 downCamera(const Vec3& p_W, const Vec3& tilt = Vec3::Zero()) {
  const Quat q = expSO3(tilt) * Quat(Eigen::AngleAxisd(M_PI, Vec3::UnitX())) *
                 Quat(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()));
  return SE3(q, p_W);
}

struct FlowRun {
  std::vector<FlowMeasurement> out;
  std::vector<Vec3> truth_C;  // mean camera velocity over each interval, in the newer C
};

// Camera path p(t), tilt(t) at 15 Hz; T_B_C = identity (the body is the camera), gyro = the exact
// mean rate between frames.
template <class Path>
FlowRun run(const Path& path, int frames, bool compensate, double h_m) {
  const calib::PinholeRadtan cam = bookCamera();
  OpticalFlowOptions o;
  o.compensate_rotation = compensate;
  OpticalFlowVelocity flow(cam, SE3(), o);
  FlowRun r;
  const double dt = 1.0 / 15.0;
  SE3 prev;
  for (int k = 0; k < frames; ++k) {
    const SE3 T_W_C = path(k * dt);
    FlowInput in;
    if (k > 0) {
      in.omega_B_rad_s = logSO3(prev.quaternion().conjugate() * T_W_C.quaternion()) / dt;
    }
    // The true height at mid-interval (the pseudo-speed is a mean over the interval).
    in.distance_m = k > 0 ? path((k - 0.5) * dt).translation().z() : h_m;
    const FlowMeasurement m =
        flow.process(floorTexture().view(cam, T_W_C), static_cast<Timestamp>(k * 66666667), in);
    if (k > 0) {
      r.out.push_back(m);
      r.truth_C.push_back(T_W_C.quaternion().conjugate() *
                          (T_W_C.translation() - prev.translation()) / dt);
    }
    prev = T_W_C;
  }
  return r;
}

double rmse(const FlowRun& r, int axis_count = 2) {
  double s = 0.0;
  int n = 0;
  for (size_t i = 0; i < r.out.size(); ++i) {
    if (!r.out[i].v_C_m_s) continue;
    s += (*r.out[i].v_C_m_s - r.truth_C[i]).head(axis_count).squaredNorm();
    ++n;
  }
  return n ? std::sqrt(s / n) : INFINITY;
}

TEST(OpticalFlow, TranslationAndDivergenceAgainstTruth) {
  const double h = 1.5;
  const Vec3 v_W(0.25, -0.1, -0.15);  // descending: V_z / d is the divergence (6.8)
  const FlowRun r = run([&](double t) { return downCamera(Vec3(0, 0, h) + t * v_W); }, 12, true, h);
  ASSERT_EQ(r.out.size(), 11u);
  for (size_t i = 0; i < r.out.size(); ++i) {
    const FlowMeasurement& m = r.out[i];
    ASSERT_EQ(m.status, VisionStatus::kOk) << i;
    ASSERT_TRUE(m.v_C_m_s.has_value());
    EXPECT_GT(m.inliers, 40);
    EXPECT_EQ(m.dt_ns, 66666667);
    // Pseudo-speed = V / d with d the height at the newer frame (the mid-interval height differs
    // by |v_z| dt / 2 = 0.5 cm: below the margins).
    const double d = h + v_W.z() * (static_cast<double>(i) + 1.0) / 15.0;
    EXPECT_LT((m.pseudo_speed_C_1_s * d - r.truth_C[i]).norm(), 0.02) << i;
    EXPECT_GT(m.min_eigenvalue, 0.0);
    EXPECT_TRUE(m.pseudo_speed_cov.allFinite());
  }
  EXPECT_LT(rmse(r, 2), 0.01);  // m/s, horizontal
}

// The rotational flow (5.43) removed with the gyro: under roll/pitch motion the compensated
// velocity is right and the uncompensated one is not.
TEST(OpticalFlow, RotationCompensationRemovesTheRotationalFlow) {
  const double h = 1.5;
  auto path = [&](double t) {
    const double a = 0.08 * std::sin(2 * M_PI * t);  // rad, 1 Hz
    return downCamera(Vec3(0.1 * t, 0, h), Vec3(a, 0.7 * a, 0));
  };
  const FlowRun on = run(path, 16, true, h);
  const FlowRun off = run(path, 16, false, h);
  for (const FlowMeasurement& m : on.out) {
    EXPECT_TRUE(m.rotation_compensated);
    EXPECT_NE(m.status, VisionStatus::kLost);
  }
  for (const FlowMeasurement& m : off.out) EXPECT_FALSE(m.rotation_compensated);
  const double e_on = rmse(on), e_off = rmse(off);
  std::printf("flow RMSE under tilt: %.4f m/s compensated, %.4f m/s not\n", e_on, e_off);
  // The tilt of the floor (up to 0.1 rad) enters through the plane normal, absent here: margins.
  EXPECT_LT(e_on, 0.03);
  EXPECT_GT(e_off, 10.0 * e_on);
}

// (6.9)-(6.10) per point: the fitted model moves a floor point's pixel from the previous frame
// to where it is in the newer one.
TEST(OpticalFlow, PredictPixelFollowsFloorPoints) {
  const calib::PinholeRadtan cam = bookCamera();
  OpticalFlowVelocity flow(cam, SE3());
  const SE3 a = downCamera(Vec3(0, 0, 1.2), Vec3(0.02, -0.03, 0));
  const SE3 b = downCamera(Vec3(0.02, 0.01, 1.19), Vec3(0.04, -0.01, 0));
  flow.process(floorTexture().view(cam, a), 0);
  FlowInput in;
  in.omega_B_rad_s = logSO3(a.quaternion().conjugate() * b.quaternion()) * 15.0;
  const FlowMeasurement m = flow.process(floorTexture().view(cam, b), 66666667, in);
  ASSERT_NE(m.status, VisionStatus::kLost);
  ASSERT_TRUE(flow.lastModel().valid);
  double worst = 0.0;
  for (const Eigen::Vector2d& px : {Eigen::Vector2d(200, 150), Eigen::Vector2d(450, 300),
                                    Eigen::Vector2d(377, 290), Eigen::Vector2d(250, 380)}) {
    const Vec3 ray_W = a.quaternion() * *cam.unproject(px);
    const Vec3 p_W = a.translation() - (a.translation().z() / ray_W.z()) * ray_W;
    const Eigen::Vector2d truth = cam.project(b.inverse() * p_W);
    worst = std::max(worst, (flow.predictPixel(px) - truth).norm());
  }
  EXPECT_LT(worst, 0.5);  // px
}

GrayImage uniform(int w, int h, std::uint8_t v) {
  GrayImage g;
  g.width = w;
  g.height = h;
  g.pixels = std::make_shared<const std::vector<std::uint8_t>>(static_cast<size_t>(w) * h, v);
  return g;
}

TEST(OpticalFlow, BadInputIsLostNeverNaN) {
  const calib::PinholeRadtan cam = bookCamera();
  OpticalFlowVelocity flow(cam, SE3());
  const GrayImage textured = floorTexture().view(cam, downCamera(Vec3(0, 0, 1.5)));
  std::mt19937 rng(4);
  std::vector<std::uint8_t> noise(640 * 480);
  for (auto& p : noise) p = static_cast<std::uint8_t>(rng() & 0xff);
  GrayImage noisy = uniform(640, 480, 0);
  noisy.pixels = std::make_shared<const std::vector<std::uint8_t>>(noise);
  Timestamp t = 0;
  auto check = [&](const GrayImage& img, const char* what) {
    t += 66666667;
    FlowInput in;
    in.omega_B_rad_s = Vec3(0.1, -0.2, 0.05);
    in.distance_m = 1.5;
    const FlowMeasurement m = flow.process(img, t, in);
    EXPECT_TRUE(m.pseudo_speed_C_1_s.allFinite()) << what;
    EXPECT_TRUE(m.pseudo_speed_cov.allFinite()) << what;
    if (m.v_C_m_s) {
      EXPECT_TRUE(m.v_C_m_s->allFinite()) << what;
    }
    return m.status;
  };
  // Each bad frame follows a good one, so the flow really compares the two.
  for (const auto& [img, what] :
       std::vector<std::pair<GrayImage, const char*>>{{uniform(640, 480, 0), "black"},
                                                      {uniform(640, 480, 255), "saturated"},
                                                      {uniform(640, 480, 128), "textureless"},
                                                      {GrayImage{}, "empty"},
                                                      {uniform(320, 240, 128), "wrong size"}}) {
    check(textured, "good");
    const VisionStatus s = check(img, what);
    EXPECT_TRUE(s == VisionStatus::kLost || s == VisionStatus::kDegraded) << what;
    // And from the bad frame to the next: nothing to track from.
    const VisionStatus s2 = check(img, what);
    EXPECT_EQ(s2, VisionStatus::kLost) << what;
  }
  // White noise: LK finds nothing consistent.
  check(noisy, "noise");
  rng.seed(5);
  for (auto& p : noise) p = static_cast<std::uint8_t>(rng() & 0xff);
  noisy.pixels = std::make_shared<const std::vector<std::uint8_t>>(noise);
  const VisionStatus sn = check(noisy, "noise 2");
  EXPECT_TRUE(sn == VisionStatus::kLost || sn == VisionStatus::kDegraded);
  // Stamps that do not increase: no flow.
  check(textured, "good");
  t -= 2 * 66666667;
  EXPECT_EQ(check(textured, "same stamp"), VisionStatus::kLost);
}

// Few features (a nearly bare floor): measured, but `degraded`, not `ok`.
TEST(OpticalFlow, FewFeaturesAreDegraded) {
  const calib::PinholeRadtan cam = bookCamera();
  Floor sparse;
  sparse.texture = cv::Mat(2000, 2000, CV_8UC1, cv::Scalar(128));
  for (int k = 0; k < 4; ++k) {  // four 8 cm squares in the view: 16 corners
    cv::rectangle(sparse.texture, cv::Rect(820 + 300 * (k % 2), 880 + 200 * (k / 2), 40, 40),
                  cv::Scalar(20), -1);
  }
  OpticalFlowVelocity flow(cam, SE3());
  FlowInput in;
  in.distance_m = 1.5;
  flow.process(sparse.view(cam, downCamera(Vec3(0, 0, 1.5))), 0, in);
  const FlowMeasurement m =
      flow.process(sparse.view(cam, downCamera(Vec3(0.01, 0.005, 1.5))), 66666667, in);
  std::printf("sparse floor: %d features, %d inliers, status %d\n", m.features, m.inliers,
              static_cast<int>(m.status));
  EXPECT_EQ(m.status, VisionStatus::kDegraded);
  EXPECT_GE(m.inliers, flow.options().min_inliers);
  EXPECT_LT(m.inliers, flow.options().min_inliers_ok);
  ASSERT_TRUE(m.v_C_m_s.has_value());
  EXPECT_TRUE(m.v_C_m_s->allFinite());
}

TEST(OpticalFlow, MeanBodyRate) {
  std::vector<ImuSample> imu;
  for (int k = 0; k < 10; ++k) {
    ImuSample s;
    s.t_ns = k * 5000000;
    s.gyro_rad_s = Vec3(k, -k, 2.0);
    imu.push_back(s);
  }
  const std::optional<Vec3> w = meanBodyRate(imu, 5000000, 20000000);  // samples 2, 3, 4
  ASSERT_TRUE(w.has_value());
  EXPECT_LT((*w - Vec3(3, -3, 2)).norm(), 1e-12);
  EXPECT_FALSE(meanBodyRate(imu, 100000000, 200000000).has_value());
}

}  // namespace
