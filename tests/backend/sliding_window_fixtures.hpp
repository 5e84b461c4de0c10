#pragma once
// Simulated streams for the sliding-window tests: the test trajectory, the sim setup (room, book
// rig and sensors) and a SensorSink feeding an estimator.
#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "quadvio/backend/sliding_window.hpp"
#include "quadvio/calib/rig_io.hpp"
#include "quadvio/sim/feature_camera.hpp"
#include "quadvio/sim/replay.hpp"
#include "quadvio/sim/scene.hpp"
#include "quadvio/sim/sensors.hpp"
#include "quadvio/sim/trajectory_spline.hpp"

namespace quadvio::backend::test_fixtures {

constexpr double kRadToDeg = 180.0 / M_PI;

// Rotation about z_W between two attitudes (deg): no Euler angles, which lock at EuRoC's IMU axes
// (x up at rest).
inline double yawDriftDeg(const SE3& T_W_a, const SE3& T_W_b) {
  const Vec3 phi_W = logSO3(T_W_b.quaternion() * T_W_a.quaternion().conjugate());
  return std::abs(phi_W.z()) * kRadToDeg;
}

inline std::string sourcePath(const std::string& rel) {
  return std::string(QUADVIO_SOURCE_DIR) + "/" + rel;
}

inline SlidingWindowOptions shippedOptions() {
  return loadSlidingWindowOptions(sourcePath("config/estimators/sliding_window.yaml"));
}

// Motion: at rest for rest_s, then a smooth excursion (position sinusoids, yaw and small roll /
// pitch) faded in by a smoothstep, around a start 1 m above the floor facing +x.
inline std::vector<StampedPose> makeTrajectory(double rest_s, double total_s, double amplitude) {
  std::vector<StampedPose> poses;
  for (double t = 0.0; t <= total_s + 1e-9; t += 0.01) {
    const double u = std::clamp((t - rest_s) / 1.5, 0.0, 1.0);
    const double fade = amplitude * u * u * (3.0 - 2.0 * u);
    const double tm = std::max(0.0, t - rest_s);
    const Vec3 p(0.5 * fade * std::sin(0.9 * tm), 0.4 * fade * (1.0 - std::cos(0.7 * tm)),
                 1.0 + 0.2 * fade * std::sin(0.5 * tm));
    const Mat3 R =
        rotationFromRollPitchYaw(0.05 * fade * std::sin(1.1 * tm), 0.05 * fade * std::sin(0.8 * tm),
                                 0.3 * fade * std::sin(0.4 * tm));
    poses.push_back({fromSeconds(t), SE3(R, p)});
  }
  return poses;
}

// Motion that is already under way at t = 0 (the moving start): the excursion of makeTrajectory at
// full amplitude from its start, 0.46 m/s forward and 0.1 m/s up at t = 0, yawing at 0.12 rad/s.
inline std::vector<StampedPose> makeMovingTrajectory(double total_s) {
  std::vector<StampedPose> poses;
  for (double t = 0.0; t <= total_s + 1e-9; t += 0.01) {
    const Vec3 p(0.5 * std::sin(0.9 * t), 0.4 * (1.0 - std::cos(0.7 * t)),
                 1.0 + 0.2 * std::sin(0.5 * t));
    const Mat3 R = rotationFromRollPitchYaw(0.05 * std::sin(1.1 * t), 0.05 * std::sin(0.8 * t),
                                            0.3 * std::sin(0.4 * t));
    poses.push_back({fromSeconds(t), SE3(R, p)});
  }
  return poses;
}

// Feeds the simulator's streams into the estimator through a SensorSink.
class Feeder final : public sim::SensorSink {
 public:
  Feeder(SlidingWindowEstimator* est, sim::FeatureCamera* cam) : est_(est), cam_(cam) {}
  void onImu(const ImuSample& s) override {
    imu.push_back(s);  // the truth's IMU (dead reckoning); the estimator gets the faulted one
    if (imu_fault) {
      ImuSample f = s;
      imu_fault(&f);
      est_->addImu(f);
    } else {
      est_->addImu(s);
    }
  }
  /// Optional: alters each sample before the estimator sees it (fault tests).
  std::function<void(ImuSample*)> imu_fault;
  void onRange(const RangeSample& s) override { est_->addRange(s); }
  void onCameraTrigger(const sim::TrueState& truth) override {
    FrameTracks f = cam_->observe(truth);
    if (tracks_fault) tracks_fault(&f);
    est_->addTracks(f);
    frames.push_back(truth);
  }
  /// Optional: alters each frame before the estimator sees it (fault tests).
  std::function<void(FrameTracks*)> tracks_fault;
  std::vector<ImuSample> imu;
  std::vector<sim::TrueState> frames;

 private:
  SlidingWindowEstimator* est_;
  sim::FeatureCamera* cam_;
};

// The window's newest frame estimate and the truth at its time, when the estimate is new since
// *last_t (which it updates); nullptr for no new frame or a frame the feeder did not see.
inline const sim::TrueState* newFrameTruth(const SlidingWindowEstimator& est, const Feeder& feeder,
                                           Timestamp* last_t, StateEstimate* e) {
  *e = est.frameEstimate();
  if (e->t_ns == *last_t) return nullptr;
  *last_t = e->t_ns;
  const auto it = std::find_if(feeder.frames.begin(), feeder.frames.end(),
                               [&](const sim::TrueState& x) { return x.t_ns == e->t_ns; });
  return it == feeder.frames.end() ? nullptr : &*it;
}

struct SimSetup {
  sim::Scene scene;
  calib::StereoRig rig;
  sim::SensorSuiteParams sensors;

  /// The feature camera on this scene and rig, with this pixel noise, frame size and seed.
  sim::FeatureCamera featureCamera(double pixel_noise_px, int max_features,
                                   std::uint64_t seed) const {
    sim::FeatureCameraOptions fo;
    fo.pixel_noise_px = pixel_noise_px;
    fo.max_features = max_features;
    return sim::FeatureCamera(scene, rig, fo, seed);
  }
};

inline SimSetup makeSimSetup() {
  sim::SceneOptions so;
  so.seed = 7;
  SimSetup s{sim::makeIndoorRoom(so),
             calib::loadStereoRig(sourcePath("config/rigs/book_uEye_stereo.yaml")),
             sim::loadSensorSuite(sourcePath("config/sensors/book.yaml"))};
  s.sensors.ultrasonic.outlier_prob = 0.0;  // kept: the gate is tested separately below
  return s;
}

/// One replayed flight of the window: the trajectory's spline, the sensor replay (noise seed
/// `replay_seed`), the feature camera, the estimator and the feeder, wired together.
struct WindowFlight {
  WindowFlight(const SimSetup& setup, const std::vector<StampedPose>& poses,
               std::uint64_t replay_seed, sim::FeatureCamera cam,
               const SlidingWindowOptions& options)
      : spline(poses, 0.05),
        replay(spline, setup.sensors, replay_seed),
        camera(std::move(cam)),
        est(options, setup.rig),
        feeder(&est, &camera) {}
  /// Steps the replay to its end, or until `stop()` holds.
  void fly(const std::function<bool()>& stop = {}) {
    while (!replay.done() && !(stop && stop())) replay.step(&feeder);
  }

  sim::TrajectorySpline spline;
  sim::ReplaySimulator replay;
  sim::FeatureCamera camera;
  SlidingWindowEstimator est;
  Feeder feeder;
};

}  // namespace quadvio::backend::test_fixtures
