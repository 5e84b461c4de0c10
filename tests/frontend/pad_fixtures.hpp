#pragma once
// Shared by the downward-camera tests, the table tool and the benchmark: the book's downward
// camera (config/sensors/book.yaml) over the default room with the landing pad at the origin,
// rendered frames with optional sensor noise, the true pad pose, and smooth test trajectories
// whose velocities are known exactly.
#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "quadvio/core/downward.hpp"
#include "quadvio/sim/renderer.hpp"
#include "quadvio/sim/scene.hpp"
#include "quadvio/sim/sensors.hpp"

namespace quadvio::test {

struct PadWorld {
  sim::SensorSuiteParams sensors;
  calib::PinholeRadtan camera;
  SE3 T_B_C;
  sim::Scene scene;
  std::unique_ptr<sim::Renderer> renderer;
  SE3 T_W_pad;

  explicit PadWorld(bool with_pad = true, double pad_yaw_rad = 0.0) {
    sensors = sim::loadSensorSuite(std::string(QUADVIO_SOURCE_DIR) + "/config/sensors/book.yaml");
    camera = sensors.down_camera.camera;
    T_B_C = sensors.down_camera.T_B_C;
    sim::SceneOptions o;
    o.landing_pad = with_pad;
    o.landing_pad_yaw_rad = pad_yaw_rad;
    scene = sim::makeIndoorRoom(o);
    if (with_pad) T_W_pad = scene.landingPad()->T_W_pad;
    renderer = std::make_unique<sim::Renderer>(scene, camera);
  }

  /// The image seen from body pose T_W_B, with white noise of noise_sigma grey levels (0: none).
  GrayImage render(const SE3& T_W_B, double noise_sigma = 0.0, std::uint32_t seed = 1) const {
    GrayImage img = renderer->render(T_W_B * T_B_C);
    if (noise_sigma > 0.0) {
      std::mt19937 rng(seed);
      std::normal_distribution<double> n(0.0, noise_sigma);
      auto px = std::make_shared<std::vector<std::uint8_t>>(*img.pixels);
      for (std::uint8_t& p : *px) {
        p = static_cast<std::uint8_t>(std::clamp(std::lround(p + n(rng)), 0L, 255L));
      }
      img.pixels = px;
    }
    return img;
  }

  SE3 truthT_P_C(const SE3& T_W_B) const { return T_W_pad.inverse() * T_W_B * T_B_C; }

  /// `img` with pad circle i (0..3) painted over by a disc of the pad's light grey, 1.4 times the
  /// circle's image radius (an occluder on the pad: the detection fails, the flow goes on).
  GrayImage hideCircle(const GrayImage& img, const SE3& T_W_B, int i) const {
    const sim::LandingPadInfo& pad = *scene.landingPad();
    const Vec3 c = (T_W_B * T_B_C).inverse() * pad.circle_centres_W[static_cast<size_t>(i)];
    const Eigen::Vector2d px = camera.project(c);
    const double rad = 1.4 * pad.circle_radii_m[static_cast<size_t>(i)] * camera.fx / c.z();
    auto pixels = std::make_shared<std::vector<std::uint8_t>>(*img.pixels);
    for (int y = 0; y < img.height; ++y) {
      for (int x = 0; x < img.width; ++x) {
        if ((Eigen::Vector2d(x, y) - px).norm() < rad) {
          (*pixels)[static_cast<size_t>(y) * img.width + x] = 240;
        }
      }
    }
    GrayImage out = img;
    out.pixels = pixels;
    return out;
  }

  /// The body pose whose camera is at height h_m above the pad's centre, offset (dx, dy) in W,
  /// with roll, pitch, yaw (rad, applied as R = Rz(yaw) Ry(pitch) Rx(roll)).
  SE3 bodyOverPad(double h_m, double dx_m, double dy_m, double roll, double pitch,
                  double yaw) const {
    const Quat q = Quat(Eigen::AngleAxisd(yaw, Vec3::UnitZ())) *
                   Quat(Eigen::AngleAxisd(pitch, Vec3::UnitY())) *
                   Quat(Eigen::AngleAxisd(roll, Vec3::UnitX()));
    // Place the camera (not the body) at the requested point.
    const Vec3 p_W_C = T_W_pad.translation() + Vec3(dx_m, dy_m, h_m);
    const Vec3 p_W_B = p_W_C - q * T_B_C.translation();
    return SE3(q, p_W_B);
  }

  /// The body pose (roll, pitch, yaw as in bodyOverPad) whose camera is at height h_m above the
  /// pad and sees the pad's centre at pixel `px`.
  SE3 bodyWithPadAt(double h_m, const Eigen::Vector2d& px, double roll, double pitch,
                    double yaw) const {
    const Quat q = Quat(Eigen::AngleAxisd(yaw, Vec3::UnitZ())) *
                   Quat(Eigen::AngleAxisd(pitch, Vec3::UnitY())) *
                   Quat(Eigen::AngleAxisd(roll, Vec3::UnitX()));
    const Quat q_W_C = q * T_B_C.quaternion();
    const Vec3 b_W = q_W_C * *camera.unproject(px);
    const double s = -h_m / b_W.z();
    const Vec3 p_W_C = T_W_pad.translation() - s * b_W;
    return SE3(q, p_W_C - q * T_B_C.translation());
  }
};

/// A smooth body trajectory: constant velocity plus roll/pitch oscillations, constant yaw.
struct TestTrajectory {
  Vec3 p0_W = Vec3(0.0, 0.0, 1.58);
  Vec3 v_W = Vec3::Zero();
  double tilt_amplitude_rad = 0.0;
  double tilt_frequency_hz = 1.0;
  double yaw_rad = 0.3;

  SE3 T_W_B(double t) const {
    const double w = 2.0 * M_PI * tilt_frequency_hz;
    const double roll = tilt_amplitude_rad * std::sin(w * t);
    const double pitch = tilt_amplitude_rad * std::sin(w * t + 1.0);
    const Quat q = Quat(Eigen::AngleAxisd(yaw_rad, Vec3::UnitZ())) *
                   Quat(Eigen::AngleAxisd(pitch, Vec3::UnitY())) *
                   Quat(Eigen::AngleAxisd(roll, Vec3::UnitX()));
    return SE3(q, p0_W + t * v_W);
  }
};

/// The exact mean body rate between two poses (what an ideal gyro averages), in B.
inline Vec3 meanRateB(const SE3& T_W_B0, const SE3& T_W_B1, double dt_s) {
  return logSO3(T_W_B0.quaternion().conjugate() * T_W_B1.quaternion()) / dt_s;
}

/// The camera's mean velocity over the interval, in the newer camera frame: what the flow
/// measures.
inline Vec3 meanCameraVelocityC(const SE3& T_W_C0, const SE3& T_W_C1, double dt_s) {
  return T_W_C1.quaternion().conjugate() * (T_W_C1.translation() - T_W_C0.translation()) / dt_s;
}

inline double percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double k = p * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(k));
  const size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (k - static_cast<double>(i)) * (v[j] - v[i]);
}

}  // namespace quadvio::test
