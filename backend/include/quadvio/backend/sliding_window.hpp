#pragma once
// Sliding-window visual-inertial estimator (issue 6): keyframes with pose, velocity and IMU bias,
// landmarks as 3-D points in W, stereo reprojection + IMU preintegration + bias random walk +
// ultrasonic range (gated) + zero-velocity (at detected standstills) factors, solved by Ceres
// (Schur-type solver, bounded iterations, single-threaded). The oldest keyframe and the landmarks
// it observes are folded into a linear prior by the Schur complement. docs/backend.md, "Sliding
// window"; keys of the options in docs/config.md, "Estimator files (sliding window)".
//
// Feeding: addImu / addRange / addTracks in time order (frames wait until the IMU covers their
// time). Reading: estimate() is the newest window state propagated by the IMU to the latest IMU
// sample; frameEstimate() the newest window state itself, with the covariance of pose, velocity
// and biases from the window; propagatedEstimate(t_ns) propagates to any covered time.
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "quadvio/backend/estimator.hpp"
#include "quadvio/backend/factors/range_factor.hpp"
#include "quadvio/backend/imu_gate.hpp"
#include "quadvio/backend/imu_preintegration.hpp"
#include "quadvio/backend/visual_inertial_alignment.hpp"
#include "quadvio/calib/rig.hpp"
#include "quadvio/core/config.hpp"

namespace quadvio::backend {

enum class SchurSolver { kDenseSchur, kSparseSchur, kIterativeSchur };

struct SlidingWindowOptions {
  // Window.
  int window_size = 10;  ///< keyframes kept (plus the newest frame when it is no keyframe)
  double keyframe_min_parallax_px = 10.0;  ///< mean left-pixel motion since the last keyframe
  int keyframe_min_tracks = 40;            ///< fewer features shared with the last keyframe
  double keyframe_max_interval_s = 1.0;    ///< keyframe at least this often
  /// Landmarks in the problem at most (those seen by the most states first; 0: no limit). Only
  /// landmarks seen by two states or more enter: one state's stereo pair alone fixes the point
  /// but adds no information on any state.
  int max_landmarks = 0;
  /// Full batch: nothing is marginalised, every keyframe stays (the accuracy reference, issue 6).
  bool full_batch = false;
  /// First-estimate Jacobians for the marginalisation: a state already in the prior keeps its
  /// first linearisation point when the next prior is built (docs/backend.md).
  bool first_estimate_jacobians = true;
  // IMU.
  ImuNoiseParams imu_noise;  ///< continuous-time densities (docs/conventions.md)
  double gravity_m_s2 = kGravity_m_s2;
  ImuIntegrationMethod integration = ImuIntegrationMethod::kMidpoint;
  /// Spike gate and saturation flag on the IMU samples before they are buffered (imu_gate.hpp);
  /// ranges of the book's 3DM-GX3-25 (config/sensors/book.yaml).
  ImuGateOptions imu_gate = [] {
    ImuGateOptions g;
    g.gyro_range_rad_s = 5.23599;
    g.accel_range_m_s2 = 49.0;
    return g;
  }();
  // Health (docs/backend.md, "Health"). A frame with fewer than health_min_tracks features is
  // a camera outage: the IMU alone carries the window (degraded) for health_max_imu_only_s at
  // most, then the window is lost and restarts from its last estimate (reinitialising).
  int health_min_tracks = 10;
  double health_max_imu_only_s = 5.0;
  double health_recent_fault_s = 1.0;  ///< a spike or saturation this recent: degraded
  // Vision.
  double pixel_sigma_px = 0.5;
  RobustLoss visual_loss = RobustLoss::kHuber;
  double visual_loss_scale = 2.0;  ///< in standard deviations
  double min_depth_m = 0.2;        ///< triangulated landmarks closer than this are rejected
  double max_depth_m = 30.0;
  double max_reprojection_error_px = 3.0;  ///< observations beyond are removed after a solve
  // Ultrasonic.
  bool use_range = true;
  RangeFactorOptions range;
  SE3 T_B_U;  ///< sensor mounting; beam along +z_U
  /// A reading is tied to the state before it through the IMU only over this span at most (the
  /// IMU's drift over longer spans, left out of the factor's sqrt-information, would bias the
  /// height: at rest the last keyframe can be seconds old). Later readings are not used.
  double range_max_propagation_s = 1.0;
  // Standstill and zero velocity.
  bool zero_velocity = true;
  double zero_velocity_sigma_m_s = 0.002;
  double standstill_window_s = 0.3;                ///< frames and IMU samples looked at
  double standstill_max_parallax_px = 1.5;         ///< median left-pixel motion over the window
  double standstill_max_mean_rate_rad_s = 0.02;    ///< |mean gyro - b_g| over the window
  double standstill_max_gravity_error_m_s2 = 0.3;  ///< | |mean accel - b_a| - g |
  int standstill_min_features = 10;
  /// Airborne gate: a valid ultrasonic range above this within the window means flying, and a
  /// hovering quad-rotor is never at rest (its slow drift passes the other tests). 0: off, e.g. for
  /// a rig held still above the floor. Without range readings the gate never fires.
  double standstill_max_range_m = 0.3;
  /// While standing still keyframes come only this often (the parallax and track criteria still
  /// apply): fewer marginalisations, less drift at rest.
  double standstill_keyframe_interval_s = 5.0;
  /// At rest the newest frame is also tied to the last keyframe by a no-motion factor with these
  /// sigmas (0 for the position sigma: off).
  double standstill_pose_sigma_m = 1e-4;
  double standstill_rotation_sigma_rad = 8.7e-5;  // 0.005 deg
  // Static initialisation (rest: IMU means over init_window_s and the visual parallax).
  double init_window_s = 0.3;
  double init_max_mean_rate_rad_s = 0.15;    ///< |mean gyro| (the gyro bias is still unknown)
  double init_max_gravity_error_m_s2 = 0.5;  ///< | |mean accel| - g |
  double init_max_parallax_px = 1.5;         ///< median left-pixel motion over init_window_s
  int init_min_features = 10;                ///< shared features for the parallax check
  /// At the static start and at every detected standstill, when the samples' standard deviation
  /// (times sqrt(sample period): the white-noise density it amounts to) exceeds this factor times
  /// a configured IMU noise density, that density is raised to it (rotor vibration on a vehicle
  /// at rest is not in the datasheet densities; 0: off).
  double init_noise_inflation_ratio = 1.5;
  double init_sigma_position_m = 1e-3;  ///< prior on the first keyframe (gauge)
  double init_sigma_yaw_rad = 1e-3;
  double init_sigma_roll_pitch_rad = 0.02;
  double init_sigma_velocity_m_s = 0.05;
  double init_sigma_gyro_bias_rad_s = 0.005;
  double init_sigma_accel_bias_m_s2 = 0.1;
  // Moving start (visual_inertial_alignment.hpp), tried when the static start fails: stereo
  // structure + IMU over the last moving_window_s of frames.
  bool moving_start = true;
  double moving_window_s = 1.5;  ///< span of frames aligned (0.9 of it must be buffered)
  int moving_min_frames = 6;
  int moving_min_features = 20;                 ///< stereo points per frame
  int moving_min_inliers = 20;                  ///< RANSAC inliers per pair (first frame, frame i)
  double moving_ransac_threshold_m = 0.05;      ///< inlier 3-D distance at 1 m depth (x depth^2)
  double moving_max_gravity_error_m_s2 = 0.3;   ///< | |g| of the free solve - gravity_m_s2 |
  double moving_sigma_velocity_m_s = 0.1;       ///< start prior at a moving start
  double moving_sigma_roll_pitch_rad = 0.0175;  // 1 deg
  // Solver.
  SchurSolver solver = SchurSolver::kDenseSchur;
  int max_iterations = 10;
  /// The solve ends after a successful step that lowered the cost by less than this fraction
  /// of it: the cost of thousands of whitened residuals is mostly noise, and 1e-3 of it is far
  /// below its own spread, so further steps change no figure (docs/backend.md, "Speed").
  double function_tolerance = 1e-3;
  /// Wall-clock budget per update; 0: none. A budget makes the results depend on the machine's
  /// load (an update that hits it stops at another iteration), so the shipped file has none:
  /// max_iterations bounds the work.
  double max_solver_time_s = 0.0;
  bool compute_covariance = true;  ///< newest state's covariance after each update (from the
                                   ///< landmark-eliminated window Hessian)

  /// Reads a `sliding_window:` mapping; every key is required (docs/config.md).
  static SlidingWindowOptions fromConfig(const ConfigNode& node);
  std::string describe() const;
};

/// Loads an estimator file (config/estimators/sliding_window.yaml): `estimator: sliding_window`
/// and the `sliding_window:` mapping. Throws ConfigError naming the key.
SlidingWindowOptions loadSlidingWindowOptions(const std::string& path);

/// The moving start's alignment options as the window uses them: the `initialisation.moving_*`
/// keys, the vision thresholds and the IMU model of `o`.
VisualInertialAlignmentOptions movingStartAlignmentOptions(const SlidingWindowOptions& o);

class SlidingWindowEstimator final : public Estimator {
 public:
  struct Stats {
    int num_states = 0;
    int num_keyframes = 0;
    int num_landmarks = 0;  ///< in the last problem
    int num_reprojection_residuals = 0;
    int num_range_factors = 0;
    int num_range_rejected = 0;  ///< by the gate, since the start
    int num_marginalisations = 0;
    int solver_iterations = 0;
    double final_cost = 0.0;
    bool standstill = false;  ///< detected at the newest frame
    int frames_processed = 0;
    // Timing of the last update (ms of this thread's CPU time): problem building, solve (with
    // the outlier removal), covariance, marginalisation, and the whole update.
    double build_ms = 0.0;
    double solve_ms = 0.0;
    double covariance_ms = 0.0;
    double marginalisation_ms = 0.0;
    double update_ms = 0.0;
    /// IMU white-noise densities in use (raised at the static start when vibration is measured).
    double gyro_noise_density = 0.0;
    double accel_noise_density = 0.0;
    /// The window was started by the moving start (visual-inertial alignment), not at rest.
    bool moving_start = false;
    /// Figures of the moving start's alignment (0 otherwise): |g| before its norm was fixed,
    /// fewest RANSAC inliers of a pair, whitened residual RMS.
    double moving_gravity_norm_m_s2 = 0.0;
    int moving_min_inliers = 0;
    double moving_residual_rms = 0.0;
    /// IMU gate (since the start): samples dropped as spikes, flagged saturated.
    std::int64_t imu_spikes = 0;
    std::int64_t imu_saturated = 0;
    int reinitialisations = 0;  ///< restarts after being lost
  };

  /// Throws quadvio::Error for inconsistent options (window_size < 2, non-positive sigmas,
  /// missing IMU densities).
  SlidingWindowEstimator(const SlidingWindowOptions& options, const calib::StereoRig& rig);
  ~SlidingWindowEstimator() override;

  std::string name() const override { return "sliding_window"; }
  void addImu(const ImuSample& sample) override;
  void addRange(const RangeSample& sample) override;
  /// Not used: the window estimates attitude from the IMU and the cameras.
  void addAttitude(const AttitudeSample&) override {}
  void addTracks(const FrameTracks& tracks) override;
  /// Not used: the window uses the raw tracks.
  void addVo(const VoMeasurement&) override {}
  bool usesVo() const override { return false; }
  /// The newest window state propagated by the IMU to the latest IMU sample (the controller's
  /// IMU-rate output); its covariance is the frame estimate's (not propagated).
  StateEstimate estimate() const override;
  /// The newest window state after the last update, with the window covariance.
  StateEstimate frameEstimate() const;
  /// The newest window state propagated to t_ns (>= its time, covered by the IMU buffer).
  /// Throws quadvio::Error when not initialised or t_ns is not covered.
  StateEstimate propagatedEstimate(Timestamp t_ns) const;

  /// Starts from a known state instead of the static initialisation (known start in simulation,
  /// or a moving start given by another module). The next frame becomes the first keyframe.
  void initialiseWith(Timestamp t_ns, const SE3& T_W_B, const Vec3& v_W, const ImuBias& bias);
  /// The gauge of the static start: W's origin and heading given by the take-off pose, as the
  /// book's filters get them (§7.2.4). The static start then takes x, y and yaw from it, the height
  /// from the ultrasonic when a valid range is seen, else from it; roll and pitch always from
  /// gravity. Without it the start is at (0, 0, range height or 0) with yaw 0.
  void setStartGauge(const SE3& T_W_B0);
  bool initialised() const;
  /// Time of the first keyframe (0 before).
  Timestamp initialisationTime() const;
  /// Why the last initialisation attempt failed (empty once initialised): the check, the
  /// measured value and the threshold's key, for the static start and then the moving start.
  const std::string& lastInitialisationFailure() const;
  const Stats& stats() const;
  const SlidingWindowOptions& options() const;

  /// Which factors windowHessian() includes (the IMU, bias random walk and reprojection factors
  /// always).
  struct HessianSelection {
    bool prior = false;
    bool range = false;
    bool zero_velocity = false;
  };
  /// J^T J of the window's factors at the current estimate, in tangent space, columns ordered
  /// state by state (pose 6, velocity 3, bias 6) then landmark by landmark (3): for checking
  /// the gauge null space.
  Eigen::MatrixXd windowHessian(const HessianSelection& selection) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace quadvio::backend
