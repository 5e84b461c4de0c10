// The sliding window on the real standing recording euroc_v1_01_micro (frontend::StereoFrontend):
// drift, yaw, tilt against the accelerometer and the IMU densities raised by the vibration.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <vector>

#include "../frontend/frontend_fixtures.hpp"
#include "quadvio/backend/sliding_window.hpp"
#include "quadvio/calib/rig_io.hpp"
#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/frontend/stereo_frontend.hpp"
#include "quadvio/sim/feature_camera.hpp"
#include "quadvio/sim/replay.hpp"
#include "quadvio/sim/scene.hpp"
#include "quadvio/sim/sensors.hpp"
#include "quadvio/sim/trajectory_spline.hpp"
#include "sliding_window_fixtures.hpp"
#include "test_util.hpp"

namespace quadvio::backend {
namespace {

using namespace test_fixtures;

TEST(SlidingWindow, EurocMicroStandstill) {
  const std::string dir = test::microDataset();
  QUADVIO_REQUIRE_DATA(dir);
  const AslDataset ds = AslDataset::open(dir);
  const calib::StereoRig rig = test::eurocRig(ds);
  SlidingWindowOptions o = shippedOptions();
  ASSERT_TRUE(ds.imuCalibration().has_value());
  o.imu.noise = ds.imuCalibration()->noise;
  o.ultrasonic.enabled = ds.hasRange();
  // The MAV stands with its rotors spinning: the gyro shows 0.02-0.11 rad/s of vibration (std
  // over 0.3 s); the shipped rest tests look at means and the parallax, not at deviations.
  frontend::StereoFrontend fe(rig, frontend::FrontendOptions{});
  SlidingWindowEstimator est(o, rig);
  const auto& imu = ds.imu();
  size_t k = 0;
  std::optional<StateEstimate> first;
  double max_dev_m = 0.0, yaw_drift_deg = 0.0;
  Vec3 g_sum = Vec3::Zero();
  int g_n = 0;
  StateEstimate last;
  std::vector<double> update_ms;  // backend CPU time per frame (reported, not asserted)
  for (size_t i = 0; i < ds.stereoPairs().size(); ++i) {
    const Timestamp t = ds.stereoPairs()[i].t_ns;
    while (k < imu.size() && imu[k].t_ns <= t) {
      est.addImu(imu[k]);
      if (first) {
        g_sum += imu[k].accel_m_s2;
        ++g_n;
      }
      ++k;
    }
    est.addTracks(fe.process(ds.loadStereoFrame(i)).tracks);
    if (!est.initialised()) continue;
    update_ms.push_back(est.stats().update_ms);
    const StateEstimate e = est.frameEstimate();
    if (!first) first = e;
    last = e;
    max_dev_m = std::max(max_dev_m, (e.T_W_B.translation() - first->T_W_B.translation()).norm());
    yaw_drift_deg = std::max(yaw_drift_deg, yawDriftDeg(first->T_W_B, e.T_W_B));
  }
  ASSERT_TRUE(est.initialised()) << est.lastInitialisationFailure();
  const double init_s = toSeconds(first->t_ns - ds.stereoPairs().front().t_ns);
  // Roll/pitch against the accelerometer's gravity direction over the run (bias-corrected).
  const Vec3 up_B = (g_sum / std::max(1, g_n) - last.bias_accel_m_s2).normalized();
  const Vec3 up_est_B = last.T_W_B.quaternion().conjugate() * Vec3::UnitZ();
  const double tilt_err_deg = std::acos(std::clamp(up_B.dot(up_est_B), -1.0, 1.0)) * kRadToDeg;
  std::printf(
      "[sliding window] euroc_v1_01_micro: init %.3f s after the first frame, max position "
      "deviation from the first pose %.2f mm, max yaw drift %.4f deg, roll/pitch vs accel gravity "
      "%.3f deg, %d standstill at the end, %d marginalisations\n",
      init_s, max_dev_m * 1e3, yaw_drift_deg, tilt_err_deg, est.stats().standstill ? 1 : 0,
      est.stats().num_marginalisations);
  std::sort(update_ms.begin(), update_ms.end());
  std::printf(
      "[sliding window] euroc_v1_01_micro: IMU densities in use gyro %.3g rad/s/sqrt(Hz), accel "
      "%.3g m/s^2/sqrt(Hz) (file: %.3g, %.3g); update CPU median %.2f ms, max %.2f ms\n",
      est.stats().gyro_noise_density, est.stats().accel_noise_density,
      ds.imuCalibration()->noise.gyro_noise_density, ds.imuCalibration()->noise.accel_noise_density,
      update_ms[update_ms.size() / 2], update_ms.back());
  EXPECT_LT(init_s, 0.5);
  EXPECT_LT(max_dev_m, 0.003);
  EXPECT_LT(yaw_drift_deg, 0.1);
  EXPECT_LT(tilt_err_deg, 0.5);
  // The rotors' vibration raised the densities in use; the configured options stay as given.
  EXPECT_GT(est.stats().gyro_noise_density, 1.5 * ds.imuCalibration()->noise.gyro_noise_density);
  EXPECT_EQ(est.options().imu.noise.gyro_noise_density,
            ds.imuCalibration()->noise.gyro_noise_density);
  EXPECT_EQ(est.options().imu.noise.accel_noise_density,
            ds.imuCalibration()->noise.accel_noise_density);
}

}  // namespace
}  // namespace quadvio::backend
