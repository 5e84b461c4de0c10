// Measures the tables of docs/results/pad_flow.md on rendered frames of the book's downward
// camera (config/sensors/book.yaml) over the room's landing pad:
//   build/tests/pad_flow_tables pad  [samples per altitude] [noise grey levels]
//   build/tests/pad_flow_tables flow [noise grey levels]
//   build/tests/pad_flow_tables predict [noise grey levels]
//   build/tests/pad_flow_tables covariance
// Deterministic (fixed seeds). Prints Markdown tables.
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "pad_fixtures.hpp"
#include "pad_monte_carlo.hpp"
#include "quadvio/frontend/landing_pad.hpp"

using namespace quadvio;
using namespace quadvio::frontend;

namespace {

double rotErrDeg(const SE3& a, const SE3& b) {
  return logSO3(a.quaternion().conjugate() * b.quaternion()).norm() * 180.0 / M_PI;
}

int padTable(int samples, double noise) {
  const test::PadWorld world;
  const LandingPadTrackerOptions shipped = LandingPadTrackerOptions::loadFile(
      std::string(QUADVIO_SOURCE_DIR) + "/config/frontend/down_camera.yaml");
  struct Method {
    const char* name;
    PadPoseMethod method;
    bool bias;
  };
  const Method methods[] = {{"homography + bias corr. (default)", PadPoseMethod::kHomography, true},
                            {"homography, no bias corr.", PadPoseMethod::kHomography, false},
                            {"IPPE + bias corr.", PadPoseMethod::kIppe, true},
                            {"IPPE, no bias corr.", PadPoseMethod::kIppe, false}};
  std::printf(
      "Pad pose on rendered 640x480 frames, %d poses per altitude and layout, noise %.1f "
      "grey levels, camera height h over the pad. Layout `random`: horizontal offset "
      "uniform in +-0.1 h, yaw uniform in +-180 deg; layout `centred`: the pad's centre at "
      "the image centre, its long side along the image's x (yaw 90 +- 10 deg). Roll and "
      "pitch uniform in +-5 deg in both. Errors of T_P_C against the truth; centroid "
      "error against the true image-ellipse centre; bias = |ellipse centre - projected "
      "circle centre|.\n\n",
      samples, noise);
  std::printf(
      "| h (m) | layout | method | detected | pos. err. median (cm) | pos. err. p95 (cm) | "
      "att. err. median (deg) | att. err. p95 (deg) | predicted sigma median (cm) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  std::vector<double> centroid_err, bias_px;
  for (double h : {0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0}) {
    for (const char* layout : {"random", "centred"}) {
      const bool centred = std::string(layout) == "centred";
      std::mt19937 rng(static_cast<std::uint32_t>(1000 * h) + (centred ? 7u : 0u));
      std::uniform_real_distribution<double> off(-0.1 * h, 0.1 * h), tilt(-5.0, 5.0),
          yaw(-180.0, 180.0), yaw_c(80.0, 100.0);
      std::vector<SE3> poses;
      std::vector<GrayImage> images;
      const double d2r = M_PI / 180.0;
      for (int k = 0; k < samples; ++k) {
        const double dx = off(rng), dy = off(rng), r = tilt(rng) * d2r, p = tilt(rng) * d2r;
        const double y = (centred ? yaw_c(rng) : yaw(rng)) * d2r;
        poses.push_back(centred ? world.bodyWithPadAt(h, Eigen::Vector2d(319.5, 239.5), r, p, y)
                                : world.bodyOverPad(h, dx, dy, r, p, y));
        images.push_back(world.render(poses.back(), noise, static_cast<std::uint32_t>(k + 1)));
      }
      for (const Method& m : methods) {
        PadDetectorOptions o = shipped.pad;
        o.pose_method = m.method;
        o.correct_centroid_bias = m.bias;
        const LandingPadDetector det(world.camera, o);
        std::vector<double> pe, ae, sig;
        for (size_t k = 0; k < poses.size(); ++k) {
          const PadObservation obs = det.detect(images[k], 0);
          if (obs.status != VisionStatus::kOk) continue;
          const SE3 truth = world.truthT_P_C(poses[k]);
          pe.push_back(100.0 * (obs.T_P_C.translation() - truth.translation()).norm());
          ae.push_back(rotErrDeg(obs.T_P_C, truth));
          sig.push_back(100.0 * std::sqrt(obs.p_P_C_cov_m2.trace()));
          if (&m == &methods[0]) {
            const SE3 T_C_P = truth.inverse();
            for (int i = 0; i < 4; ++i) {
              const Eigen::Vector2d e = det.ellipseCentrePx(T_C_P, i);
              const Eigen::Vector2d& c = o.geometry.centres_P_m[static_cast<size_t>(i)];
              const Eigen::Vector2d pc = world.camera.project(T_C_P * Vec3(c.x(), c.y(), 0.0));
              centroid_err.push_back(obs.centroids_px[static_cast<size_t>(i)].x() - e.x());
              centroid_err.push_back(obs.centroids_px[static_cast<size_t>(i)].y() - e.y());
              bias_px.push_back((e - pc).norm());
            }
          }
        }
        std::printf("| %.2f | %s | %s | %zu/%d | %.2f | %.2f | %.3f | %.3f | %.2f |\n", h, layout,
                    m.name, pe.size(), samples, test::percentile(pe, 0.5),
                    test::percentile(pe, 0.95), test::percentile(ae, 0.5),
                    test::percentile(ae, 0.95), test::percentile(sig, 0.5));
      }
    }
  }
  double ss = 0.0, mean = 0.0;
  for (double e : centroid_err) mean += e / static_cast<double>(centroid_err.size());
  for (double e : centroid_err) ss += (e - mean) * (e - mean);
  std::printf(
      "\nCentroid error per coordinate over every detection (default method): mean %.4f "
      "px, standard deviation %.4f px, |error| p95 %.4f px (n = %zu). Perspective bias "
      "|ellipse centre - projected centre|: median %.4f px, max %.4f px.\n",
      mean, std::sqrt(ss / static_cast<double>(centroid_err.size() - 1)),
      [&] {
        std::vector<double> a;
        for (double e : centroid_err) a.push_back(std::abs(e));
        return test::percentile(a, 0.95);
      }(),
      centroid_err.size(), test::percentile(bias_px, 0.5), test::percentile(bias_px, 1.0));
  return 0;
}

struct FlowCase {
  const char* name;
  Vec3 v_W;
  double tilt_deg;
};

struct FlowStats {
  double rmse_x = 0, rmse_y = 0, rmse_z = 0, rmse_h = 0, inliers = 0;
  int ok = 0, degraded = 0, lost = 0;
};

// The tracker over rendered frames; gyro exact or with the book IMU's bias and noise.
FlowStats flowStats(const test::PadWorld& world, const LandingPadTrackerOptions& o,
                    const std::vector<SE3>& poses, const std::vector<GrayImage>& images,
                    bool noisy_gyro) {
  const double dt = 1.0 / 15.0;
  const Vec3 gyro_bias = world.sensors.imu.initial_bias_gyro_rad_s;
  const double gyro_sigma =
      world.sensors.imu.noise.gyro_noise_density * std::sqrt(15.0);  // mean over 1/15 s
  std::mt19937 grng(99);
  std::normal_distribution<double> gn(0.0, gyro_sigma);
  LandingPadTracker tracker(world.camera, world.T_B_C, o);
  double sx = 0, sy = 0, sz = 0;
  int n = 0;
  FlowStats st;
  for (size_t k = 0; k < poses.size(); ++k) {
    DownwardFrame f;
    f.t_ns = static_cast<Timestamp>(std::llround(k * dt * 1e9));
    f.gray = images[k];
    std::optional<Vec3> w;
    if (k > 0) {
      w = test::meanRateB(poses[k - 1], poses[k], dt);
      if (noisy_gyro) *w += gyro_bias + Vec3(gn(grng), gn(grng), gn(grng));
    }
    const double height =
        (poses[k] * world.T_B_C).translation().z() - world.T_W_pad.translation().z();
    const PadTrackerOutput out = tracker.process(f, w, height);
    if (k == 0) continue;
    if (out.flow.status == VisionStatus::kOk) ++st.ok;
    if (out.flow.status == VisionStatus::kDegraded) ++st.degraded;
    if (out.flow.status == VisionStatus::kLost || !out.flow.v_C_m_s) {
      ++st.lost;
      continue;
    }
    const Vec3 truth =
        test::meanCameraVelocityC(poses[k - 1] * world.T_B_C, poses[k] * world.T_B_C, dt);
    const Vec3 e = 100.0 * (*out.flow.v_C_m_s - truth);
    sx += e.x() * e.x();
    sy += e.y() * e.y();
    sz += e.z() * e.z();
    st.inliers += out.flow.inliers;
    ++n;
  }
  if (n > 0) {
    st.rmse_x = std::sqrt(sx / n);
    st.rmse_y = std::sqrt(sy / n);
    st.rmse_z = std::sqrt(sz / n);
    st.rmse_h = std::sqrt((sx + sy) / n);
    st.inliers /= n;
  }
  return st;
}

void render(const test::PadWorld& world, const test::TestTrajectory& traj, double noise,
            std::vector<SE3>* poses, std::vector<GrayImage>* images) {
  for (int k = 0; k <= 45; ++k) {
    poses->push_back(traj.T_W_B(k / 15.0));
    images->push_back(world.render(poses->back(), noise, static_cast<std::uint32_t>(k + 7)));
  }
}

int flowTable(double noise) {
  const test::PadWorld world;
  const LandingPadTrackerOptions shipped = LandingPadTrackerOptions::loadFile(
      std::string(QUADVIO_SOURCE_DIR) + "/config/frontend/down_camera.yaml");
  const FlowCase cases[] = {
      {"hover, level", Vec3::Zero(), 0.0},
      {"hover, roll/pitch 3 deg at 1 Hz", Vec3::Zero(), 3.0},
      {"translation 0.2 m/s, level", Vec3(0.2, 0.1, 0.0), 0.0},
      {"translation 0.2 m/s, roll/pitch 3 deg at 1 Hz", Vec3(0.2, 0.1, 0.0), 3.0}};
  std::printf(
      "Flow velocity at 1.5 m (camera over the pad), 15 Hz, 3 s (45 frames), noise %.1f "
      "grey levels, depth from the pad (LandingPadTracker); when the pad is out of view and "
      "the prediction has expired, the true camera height (an ideal ultrasonic). RMSE of the "
      "camera's velocity in C against the mean true velocity over each frame interval. Gyro "
      "`exact`: the true mean rate between frames; `book IMU`: plus config/sensors/book.yaml's "
      "initial gyro bias and white noise of its density averaged over the frame interval.\n\n",
      noise);
  std::printf(
      "| case | gyro | rotation compensation | RMSE x (cm/s) | RMSE y (cm/s) | RMSE z (cm/s) | "
      "RMSE horizontal (cm/s) | frames ok/degraded/lost | mean inliers |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  for (const FlowCase& c : cases) {
    test::TestTrajectory traj;
    traj.p0_W = Vec3(-0.15, -0.05, 1.58);
    traj.v_W = c.v_W;
    traj.tilt_amplitude_rad = c.tilt_deg * M_PI / 180.0;
    std::vector<SE3> poses;
    std::vector<GrayImage> images;
    render(world, traj, noise, &poses, &images);
    for (int noisy = 0; noisy < 2; ++noisy) {
      for (bool comp : {true, false}) {
        LandingPadTrackerOptions o = shipped;
        o.flow.compensate_rotation = comp;
        const FlowStats st = flowStats(world, o, poses, images, noisy != 0);
        std::printf("| %s | %s | %s | %.2f | %.2f | %.2f | %.2f | %d/%d/%d | %.0f |\n", c.name,
                    noisy ? "book IMU" : "exact", comp ? "on" : "off", st.rmse_x, st.rmse_y,
                    st.rmse_z, st.rmse_h, st.ok, st.degraded, st.lost, st.inliers);
      }
    }
  }
  // Other heights: the pad passes under the camera's image centre mid-run, its long side along
  // the image's x (yaw 90 deg, so that it fits at 0.75 m), translation 0.1 m/s along y_W (image
  // x), roll/pitch 3 deg at 1 Hz, compensation on.
  std::printf(
      "\nOther heights: translation 0.1 m/s, roll/pitch 3 deg at 1 Hz, the pad centred in "
      "the image at mid-run, yaw 90 deg, compensation on.\n\n");
  std::printf(
      "| h (m) | gyro | RMSE x (cm/s) | RMSE y (cm/s) | RMSE z (cm/s) | RMSE horizontal "
      "(cm/s) | frames ok/degraded/lost | mean inliers |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (double h : {0.75, 1.0, 1.5, 2.0, 3.0}) {
    test::TestTrajectory traj;
    traj.yaw_rad = M_PI / 2;
    traj.v_W = Vec3(0.0, 0.1, 0.0);
    traj.tilt_amplitude_rad = 3.0 * M_PI / 180.0;
    const SE3 mid = world.bodyWithPadAt(h, Eigen::Vector2d(319.5, 239.5), 0, 0, traj.yaw_rad);
    traj.p0_W = mid.translation() - 1.5 * traj.v_W;
    std::vector<SE3> poses;
    std::vector<GrayImage> images;
    render(world, traj, noise, &poses, &images);
    for (int noisy = 0; noisy < 2; ++noisy) {
      const FlowStats st = flowStats(world, shipped, poses, images, noisy != 0);
      std::printf("| %.2f | %s | %.2f | %.2f | %.2f | %.2f | %d/%d/%d | %.0f |\n", h,
                  noisy ? "book IMU" : "exact", st.rmse_x, st.rmse_y, st.rmse_z, st.rmse_h, st.ok,
                  st.degraded, st.lost, st.inliers);
    }
  }
  return 0;
}

// §6.1.3.3: circle 4 hidden for `hidden` frames on a slow translation with roll/pitch motion at
// 1.5 m: the position error while the centroids are predicted by the flow.
int predictTable(double noise) {
  const test::PadWorld world;
  const LandingPadTrackerOptions shipped = LandingPadTrackerOptions::loadFile(
      std::string(QUADVIO_SOURCE_DIR) + "/config/frontend/down_camera.yaml");
  std::printf(
      "Prediction (6.9)-(6.10) at 1.5 m: camera translating at (0.06, 0.03) m/s with roll "
      "and pitch of 2 deg at 1 Hz, 15 Hz frames, noise %.1f grey levels; circle 4 painted "
      "over from frame 5 for the given time (the detection fails, the flow goes on); "
      "shipped max_prediction_s = %.1f s. Gyro as in the flow table.\n\n",
      noise, shipped.max_prediction_s);
  std::printf(
      "| hidden (s) | gyro | frames predicted | frames lost | pos. err. mean (cm) | pos. err. "
      "max (cm) | pos. err. at the last predicted frame (cm) |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  test::TestTrajectory traj;
  traj.p0_W = Vec3(-0.12, -0.05, 1.58);
  traj.v_W = Vec3(0.06, 0.03, 0.0);
  traj.tilt_amplitude_rad = 2.0 * M_PI / 180.0;
  const double dt = 1.0 / 15.0;
  const Vec3 gyro_bias = world.sensors.imu.initial_bias_gyro_rad_s;
  const double gyro_sigma = world.sensors.imu.noise.gyro_noise_density * std::sqrt(15.0);
  for (int hidden : {10, 15, 25}) {
    const int frames = 5 + hidden + 3;
    std::vector<SE3> poses;
    std::vector<GrayImage> images;
    for (int k = 0; k < frames; ++k) {
      poses.push_back(traj.T_W_B(k * dt));
      GrayImage img = world.render(poses.back(), noise, static_cast<std::uint32_t>(k + 3));
      if (k >= 5 && k < 5 + hidden) img = world.hideCircle(img, poses.back(), 3);
      images.push_back(img);
    }
    for (int noisy = 0; noisy < 2; ++noisy) {
      std::mt19937 grng(99);
      std::normal_distribution<double> gn(0.0, gyro_sigma);
      LandingPadTracker tracker(world.camera, world.T_B_C, shipped);
      int predicted = 0, lost = 0;
      double sum = 0.0, worst = 0.0, last = 0.0;
      for (int k = 0; k < frames; ++k) {
        DownwardFrame f;
        f.t_ns = static_cast<Timestamp>(std::llround(k * dt * 1e9));
        f.gray = images[static_cast<size_t>(k)];
        std::optional<Vec3> w;
        if (k > 0) {
          w = test::meanRateB(poses[static_cast<size_t>(k - 1)], poses[static_cast<size_t>(k)], dt);
          if (noisy) *w += gyro_bias + Vec3(gn(grng), gn(grng), gn(grng));
        }
        const PadTrackerOutput out = tracker.process(f, w);
        if (out.pad.status == VisionStatus::kLost) ++lost;
        if (out.pad.status != VisionStatus::kPredicted) continue;
        ++predicted;
        const SE3 truth = world.truthT_P_C(poses[static_cast<size_t>(k)]);
        const double e = 100.0 * (out.pad.T_P_C.translation() - truth.translation()).norm();
        sum += e;
        worst = std::max(worst, e);
        last = e;
      }
      std::printf("| %.2f | %s | %d | %d | %.3f | %.3f | %.3f |\n", hidden * dt,
                  noisy ? "book IMU" : "exact", predicted, lost, predicted ? sum / predicted : NAN,
                  worst, last);
    }
  }
  return 0;
}

// First-order position covariance against Monte Carlo (the test PadCovariance's geometry) for
// both pose methods.
int covarianceTable() {
  const test::PadWorld world;
  std::printf(
      "Position covariance: Monte Carlo (3000 samples of 0.3 px white noise on exact "
      "ellipse-centre centroids) / first order, per axis of p_P_C; camera 1.5 m over the "
      "pad, tilted (0.06, -0.04) rad, yaw 0.7 rad, offset (0.1, -0.05) m; bias correction "
      "on.\n\n| method | var x ratio | var y ratio | var z ratio | trace ratio |\n"
      "|---|---|---|---|---|\n");
  const SE3 T_P_C((expSO3(Vec3(0, 0, 0.7)) * expSO3(Vec3(0.06, -0.04, 0)) *
                   Quat(Eigen::AngleAxisd(M_PI, Vec3::UnitX())))
                      .toRotationMatrix(),
                  Vec3(0.1, -0.05, 1.5));
  for (PadPoseMethod m : {PadPoseMethod::kHomography, PadPoseMethod::kIppe}) {
    PadDetectorOptions o;
    o.centroid_sigma_px = 0.3;
    o.pose_method = m;
    const LandingPadDetector d(world.camera, o);
    std::array<Eigen::Vector2d, 4> c;
    for (size_t i = 0; i < 4; ++i) c[i] = d.ellipseCentrePx(T_P_C.inverse(), static_cast<int>(i));
    const PadObservation ref = d.poseFromCentroids(c, 0, true);
    const Eigen::Matrix3d cov = test::padPositionSpread(d, c, o.centroid_sigma_px, 3000, 11).cov;
    std::printf("| %s | %.3f | %.3f | %.3f | %.3f |\n",
                m == PadPoseMethod::kIppe ? "IPPE" : "homography",
                cov(0, 0) / ref.p_P_C_cov_m2(0, 0), cov(1, 1) / ref.p_P_C_cov_m2(1, 1),
                cov(2, 2) / ref.p_P_C_cov_m2(2, 2), cov.trace() / ref.p_P_C_cov_m2.trace());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string what = argc > 1 ? argv[1] : "";
  if (what == "pad") {
    return padTable(argc > 2 ? std::atoi(argv[2]) : 40, argc > 3 ? std::atof(argv[3]) : 2.0);
  }
  if (what == "flow") return flowTable(argc > 2 ? std::atof(argv[2]) : 2.0);
  if (what == "predict") return predictTable(argc > 2 ? std::atof(argv[2]) : 2.0);
  if (what == "covariance") return covarianceTable();
  std::fprintf(stderr,
               "usage: pad_flow_tables pad [samples] [noise] | flow [noise] | predict [noise] | "
               "covariance\n");
  return 2;
}
