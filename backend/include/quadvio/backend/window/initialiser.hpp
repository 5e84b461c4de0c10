#pragma once
// The sliding window's initialiser (docs/backend.md, "Initialisation"): the static start (gravity
// from the mean specific force, gyro bias from the mean rate, when the IMU and the images show
// rest), then the moving start (stereo structure + IMU over the last moving_window_s of frames,
// visual_inertial_alignment.hpp); the height from the ultrasonic at both, the gauge from the
// take-off pose when given.
#include <deque>
#include <optional>
#include <string>

#include "quadvio/backend/factors/static_gravity_factor.hpp"
#include "quadvio/backend/sliding_window.hpp"
#include "quadvio/backend/window/imu_buffer.hpp"

namespace quadvio::backend::window {

/// Where the window starts: the first keyframe's state and how it was found.
struct StartState {
  NavState x;
  ImuBias bias;
  bool moving = false;
  /// The static start's gravity measurement, a factor on the first keyframe (static only).
  std::optional<StaticGravityResidual> gravity;
  /// Standard error of the height measured by the ultrasonic (0: not measured).
  double height_sigma_m = 0.0;
  /// Standard error per axis of the gyro bias measured as the mean rate at rest (static start;
  /// empty: not measured, the configured sigma applies).
  std::optional<Vec3> gyro_bias_sigma_rad_s;
  // The moving start's alignment figures (0 otherwise).
  double moving_gravity_norm_m_s2 = 0.0;
  int moving_min_inliers = 0;
  double moving_residual_rms = 0.0;
};

class Initialiser {
 public:
  Initialiser(const SlidingWindowOptions& o, const calib::StereoRig& rig);
  /// W's origin and heading from the take-off pose (SlidingWindowEstimator::setStartGauge).
  void setGauge(const SE3& T_W_B0) { gauge_ = T_W_B0; }

  /// The static start at f, else the moving start (when on). `recent`: the frames before f,
  /// oldest first; `ranges`: readings not yet used. The static start raises `imu`'s densities to
  /// the measured vibration. On failure: empty, and failure() gives both starts' reasons.
  std::optional<StartState> tryStart(const FrameTracks& f, const std::deque<FrameTracks>& recent,
                                     ImuBuffer& imu, const std::deque<RangeSample>& ranges);
  const std::string& failure() const { return failure_; }
  void clearFailure() { failure_.clear(); }
  /// Why the window is not started (e.g. lost and restarting), until the next attempt says.
  void setFailure(std::string why) { failure_ = std::move(why); }

  /// Prior sigmas of the first keyframe, W-axis rotations (position, roll/pitch, yaw, velocity,
  /// gyro bias, accelerometer bias).
  Eigen::VectorXd startSigmas(const StartState& s) const;

 private:
  std::optional<StartState> tryStatic(const FrameTracks& f, const std::deque<FrameTracks>& recent,
                                      ImuBuffer& imu);
  std::optional<StartState> tryMoving(const FrameTracks& f, const std::deque<FrameTracks>& recent,
                                      const ImuBuffer& imu, std::string* reason) const;
  void heightFromRange(Timestamp t_ns, const std::deque<RangeSample>& ranges, StartState* s) const;

  SlidingWindowOptions o_;
  calib::StereoRig rig_;
  std::optional<SE3> gauge_;
  std::string failure_ = "no frame yet";
};

}  // namespace quadvio::backend::window
