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
#include <cmath>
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

/// The window's options, one struct per section of the `sliding_window:` mapping of
/// config/estimators/sliding_window.yaml. The defaults are the shipped file's (a test loads the
/// file and compares): options built in code give the shipped estimator.
struct SlidingWindowOptions {
  struct Window {
    int size = 10;  ///< keyframes kept (plus the newest frame when it is no keyframe)
    double keyframe_min_parallax_px = 10.0;  ///< mean left-pixel motion since the last keyframe
    int keyframe_min_tracks = 40;            ///< fewer features shared with the last keyframe
    double keyframe_max_interval_s = 1.0;    ///< keyframe at least this often
    /// > 0: the oldest keyframe stays in the window (an anchor) while it shares at least this
    /// many landmarks with the newest state; the second oldest is marginalised instead, its
    /// observations of the anchor's and of live tracks' landmarks dropped (docs/backend.md,
    /// "Window and solve"). 0: always the oldest (shipped: the anchor holds a hover but costs
    /// dynamic flight, docs/results/compare_images.md).
    int anchor_min_shared_tracks = 0;
    /// Landmarks in the problem at most (those seen by the most states first; 0: no limit). Only
    /// landmarks seen by two states or more enter: one state's stereo pair alone fixes the point
    /// but adds no information on any state.
    int max_landmarks = 150;
    /// Full batch: nothing is marginalised, every keyframe stays (the accuracy reference).
    bool full_batch = false;
    /// First-estimate Jacobians: a state in the prior keeps the prior's linearisation point and
    /// every factor touching it is differentiated there (FirstEstimateCostFunction; backend.md).
    bool first_estimate_jacobians = true;
  };
  struct Imu {
    /// Continuous-time densities as configured (docs/conventions.md); the window may raise its
    /// own copy to measured vibration at rest (Stats::gyro_noise_density), never these.
    ImuNoiseParams noise = defaultNoise();
    double gravity_m_s2 = kGravity_m_s2;
    ImuIntegrationMethod integration = ImuIntegrationMethod::kMidpoint;
    static ImuNoiseParams defaultNoise() {
      ImuNoiseParams n;  // config/sensors/book.yaml (the ADIS16448 of EuRoC)
      n.gyro_noise_density = 1.6968e-04;
      n.gyro_random_walk = 1.9393e-05;
      n.accel_noise_density = 2.0e-3;
      n.accel_random_walk = 3.0e-3;
      return n;
    }
  };
  /// Spike gate and saturation flag on the IMU samples before they are buffered (imu_gate.hpp);
  /// ranges of the book's 3DM-GX3-25 (config/sensors/book.yaml).
  static ImuGateOptions defaultImuGate() {
    ImuGateOptions g;
    g.gyro_range_rad_s = 5.23599;
    g.accel_range_m_s2 = 49.0;
    return g;
  }
  /// Health (docs/backend.md, "Health"). A frame with fewer than min_tracks features is a camera
  /// outage: the IMU alone carries the window (degraded) for max_imu_only_s at most, then the
  /// window is lost and restarts from its last estimate (reinitialising).
  struct Health {
    int min_tracks = 10;
    double max_imu_only_s = 5.0;
    double recent_fault_s = 1.0;  ///< a spike or saturation this recent: degraded
  };
  struct Vision {
    double pixel_sigma_px = 0.5;
    RobustLoss loss = RobustLoss::kHuber;
    double loss_scale_sigma = 2.0;  ///< in standard deviations
    double min_depth_m = 0.2;       ///< triangulated landmarks closer than this are rejected
    double max_depth_m = 30.0;
    double max_reprojection_error_px = 3.0;  ///< observations beyond are removed after a solve
  };
  /// The range factor's options (sigma, loss, limits, gate) and how readings are tied in.
  struct Ultrasonic : RangeFactorOptions {
    Ultrasonic() {
      min_range_m = 0.15;
      max_range_m = 4.0;
      max_tilt_rad = 30.0 * (M_PI / 180.0);
    }
    bool enabled = true;
    /// A reading is tied to the state before it through the IMU only over this span at most (the
    /// IMU's drift over longer spans, left out of the factor's sqrt-information, would bias the
    /// height: at rest the last keyframe can be seconds old). Later readings are not used.
    double max_propagation_s = 1.0;
    /// Sensor mounting, beam along +z_U: 5 cm under the IMU, looking down (config/sensors).
    SE3 T_B_U = SE3(Quat(Eigen::AngleAxisd(M_PI, Vec3::UnitX())), Vec3(0.0, 0.0, -0.05));
  };
  struct Standstill {
    bool zero_velocity = true;
    double sigma_m_s = 0.002;             ///< zero-velocity factor
    double window_s = 0.3;                ///< frames and IMU samples looked at
    double max_parallax_px = 1.5;         ///< median left-pixel motion over the window
    double max_mean_rate_rad_s = 0.02;    ///< |mean gyro - b_g| over the window
    double max_gravity_error_m_s2 = 0.3;  ///< | |mean accel - b_a| - g |
    int min_features = 10;
    /// Airborne gate: a valid ultrasonic range above this within the window means flying, and a
    /// hovering quad-rotor is never at rest (its slow drift passes the other tests). 0: off, e.g.
    /// for a rig held still above the floor. Without range readings the gate never fires.
    double max_range_m = 0.3;
    /// While standing still keyframes come only this often (the parallax and track criteria
    /// still apply): fewer marginalisations, less drift at rest.
    double keyframe_interval_s = 5.0;
    /// At rest the newest frame is also tied to the last keyframe by a no-motion factor with
    /// these sigmas (0 for the position sigma: off).
    double pose_sigma_m = 1e-4;
    double rotation_sigma_rad = 0.005 * (M_PI / 180.0);
  };
  /// The static start (rest: IMU means over window_s and the visual parallax), then the moving
  /// start (visual_inertial_alignment.hpp), tried when the static start fails: stereo structure +
  /// IMU over the last moving_window_s of frames.
  struct Initialisation {
    double window_s = 0.3;
    double max_mean_rate_rad_s = 0.15;    ///< |mean gyro| (the gyro bias is still unknown)
    double max_gravity_error_m_s2 = 0.5;  ///< | |mean accel| - g |
    double max_parallax_px = 1.5;         ///< median left-pixel motion over window_s
    int min_features = 10;                ///< shared features for the parallax check
    /// At the static start and at every detected standstill, when the samples' standard
    /// deviation (times sqrt(sample period): the white-noise density it amounts to) exceeds this
    /// factor times an IMU noise density in use, that density is raised to it (rotor vibration on
    /// a vehicle at rest is not in the datasheet densities; 0: off).
    double noise_inflation_ratio = 1.5;
    double sigma_position_m = 1e-3;  ///< prior on the first keyframe (gauge)
    double sigma_yaw_rad = 0.05 * (M_PI / 180.0);
    double sigma_roll_pitch_rad = 1.0 * (M_PI / 180.0);
    double sigma_velocity_m_s = 0.05;
    double sigma_gyro_bias_rad_s = 0.005;
    double sigma_accel_bias_m_s2 = 0.1;
    bool moving_start = true;
    double moving_window_s = 1.5;  ///< span of frames aligned (0.9 of it must be buffered)
    int moving_min_frames = 6;
    int moving_min_features = 20;                ///< stereo points per frame
    int moving_min_inliers = 20;                 ///< RANSAC inliers per pair (first frame, frame i)
    double moving_ransac_threshold_m = 0.05;     ///< inlier 3-D distance at 1 m depth (x depth^2)
    double moving_max_gravity_error_m_s2 = 0.3;  ///< | |g| of the free solve - gravity_m_s2 |
    double moving_sigma_velocity_m_s = 0.1;      ///< start prior at a moving start
    double moving_sigma_roll_pitch_rad = 1.0 * (M_PI / 180.0);
  };
  struct Solver {
    SchurSolver linear_solver = SchurSolver::kDenseSchur;
    int max_iterations = 3;
    /// The solve ends after a successful step that lowered the cost by less than this fraction
    /// of it: the cost of thousands of whitened residuals is mostly noise, and 1e-3 of it is far
    /// below its own spread, so further steps change no figure (docs/backend.md, "Speed").
    double function_tolerance = 1e-3;
    /// Wall-clock budget per update; 0: none. A budget makes the results depend on the machine's
    /// load (an update that hits it stops at another iteration), so the shipped file has none:
    /// max_iterations bounds the work.
    double max_time_s = 0.0;
    /// Newest state's covariance after each update (from the landmark-eliminated window Hessian).
    bool covariance = true;
  };

  Window window;
  Imu imu;
  ImuGateOptions imu_gate = defaultImuGate();
  Health health;
  Vision vision;
  Ultrasonic ultrasonic;
  Standstill standstill;
  Initialisation initialisation;
  Solver solver;

  /// Reads a `sliding_window:` mapping; an omitted key takes the default above (docs/config.md,
  /// "Key policy").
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
    int num_anchor_marginalisations = 0;  ///< of them, the second oldest behind an anchor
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
  int imuHoldBackSamples() const override;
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
