#pragma once
// Internal to the sliding window (not installed): its data (states, observations, landmarks), the
// rest tests, the standstill no-motion residual and the Impl behind SlidingWindowEstimator. The
// Impl's members are defined in
//   sliding_window.cpp                  public API, the update (one frame), keyframes, outputs
//   sliding_window_problem.cpp          the Ceres problem of the window, the solve, outliers
//   sliding_window_marginalisation.cpp  Schur-complement marginalisation (FEJ) and covariance
//   sliding_window_init.cpp             rest tests, standstill detection, static initialisation
//   sliding_window_health.cpp           IMU gate, camera outages, restart when lost, health
#include <ceres/autodiff_cost_function.h>
#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <array>
#include <cstdint>
#include <ctime>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "quadvio/backend/factors/marginalisation_prior.hpp"
#include "quadvio/backend/factors/reprojection_factor.hpp"
#include "quadvio/backend/pose_manifold.hpp"
#include "quadvio/backend/sliding_window.hpp"

namespace quadvio::backend::sliding_window_detail {

// The factors of measurements that never change (a pixel, a range and its IMU span) are made
// once and kept with the measurement for every update's problem (which does not own them), so
// that an update does not allocate and copy thousands of cost functions.
struct RangeAttachment {
  RangeSample sample;
  std::optional<ImuPreintegration> to_range;    // empty when the range is at the state's time
  std::shared_ptr<ceres::CostFunction> factor;  // made by the first build that uses it
};

struct State {
  std::uint64_t uid = 0;
  Timestamp t_ns = 0;
  double pose[kPoseAmbientSize] = {0, 0, 0, 0, 0, 0, 1};
  double vel[kVelocitySize] = {0, 0, 0};
  double bias[kBiasSize] = {0, 0, 0, 0, 0, 0};
  bool keyframe = false;
  bool zero_velocity = false;
  std::optional<std::uint64_t> still_since_uid;      // at rest: the keyframe it has not moved from
  std::map<std::uint64_t, Eigen::Vector2d> left_px;  // every feature of the frame (parallax)
  std::optional<ImuPreintegration> to_next;          // this -> next state
  std::vector<RangeAttachment> ranges;               // readings in [t, t_next)
};

struct Observation {
  std::optional<Eigen::Vector2d> left, right;
  std::shared_ptr<ceres::CostFunction> factor[2];  // left, right; made by the first build
};

struct Landmark {
  double p_W[3] = {0, 0, 0};
  std::map<std::uint64_t, Observation> obs;  // state uid -> pixels
};

// At a detected standstill: the newest frame has not moved from the last keyframe,
// r = (p_j - p_i) / sigma_p, 2 vec(q_i^-1 q_j) / sigma_theta (the small-angle rotation difference;
// standstills are small angles). Internal to the window; AutoDiff (Ceres multiplies by
// PoseManifold's PlusJacobian).
struct NoMotionResidual {
  double inv_sigma_p, inv_sigma_theta;
  template <typename T>
  bool operator()(const T* pose_i, const T* pose_j, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = (pose_j[k] - pose_i[k]) * T(inv_sigma_p);
    const Eigen::Quaternion<T> qi(pose_i[6], pose_i[3], pose_i[4], pose_i[5]);
    const Eigen::Quaternion<T> qj(pose_j[6], pose_j[3], pose_j[4], pose_j[5]);
    Eigen::Quaternion<T> d = qi.conjugate() * qj;
    const T sign = d.w() < T(0) ? T(-1) : T(1);
    const T n = d.norm();
    for (int k = 0; k < 3; ++k) r[3 + k] = T(2) * sign * d.vec()[k] / n * T(inv_sigma_theta);
    return true;
  }
};

// The static start's measurement as a factor on the first keyframe: over the initialisation
// window the mean specific force f_B equals R_W_B^T (0, 0, g) + b_a, with the standard deviation
// of that mean per axis. It couples attitude and accelerometer bias the way the data does (the
// start prior's independent roll/pitch and bias sigmas cannot), so a short, vibrating IMU span
// later cannot tilt the start. r = (f_B - b_a - R_W_B^T g_up) / sigma; blocks pose [7], bias [6].
struct StaticGravityResidual {
  Vec3 f_B, inv_sigma;
  double gravity_m_s2;
  template <typename T>
  bool operator()(const T* pose, const T* bias, T* r) const {
    const Eigen::Quaternion<T> q(pose[6], pose[3], pose[4], pose[5]);
    const Eigen::Matrix<T, 3, 1> up_B =
        q.conjugate() * Eigen::Matrix<T, 3, 1>(T(0), T(0), T(gravity_m_s2));
    for (int k = 0; k < 3; ++k) {
      r[k] = (T(f_B[k]) - bias[3 + k] - up_B[k] / q.squaredNorm()) * T(inv_sigma[k]);
    }
    return true;
  }
};

// --- rest tests (sliding_window_init.cpp) ------------------------------------------------------
/// Thresholds of one rest test and the config section whose keys they are (named in messages).
struct RestThresholds {
  std::string section;                  // "initialisation" or "standstill"
  double max_mean_rate_rad_s = 0.0;     // |mean gyro - b_g|
  double max_gravity_error_m_s2 = 0.0;  // | |mean accel - b_a| - g |
  double max_parallax_px = 0.0;         // median left-pixel motion between two frames
  int min_features = 0;                 // features shared by the two frames
};

struct RestCheck {
  bool at_rest = false;
  std::string reason;  // empty when at rest; otherwise names the check, the value, the key
};

/// IMU part: over the samples in [t0_ns, t1_ns] (at least 3), the mean rate minus the gyro bias
/// and the mean specific force minus the accelerometer bias against g. Vibration averages out in
/// the means (a standard-deviation test would reject a vibrating vehicle at rest and accept a
/// constant rotation).
RestCheck checkImuRest(const std::vector<ImuSample>& imu, Timestamp t0_ns, Timestamp t1_ns,
                       const ImuBias& bias, double gravity_m_s2, const RestThresholds& th);
/// Visual part: the median left-pixel displacement of the features `ref` and `cur` share.
RestCheck checkVisualRest(const FrameTracks& ref, const FrameTracks& cur, const RestThresholds& th);

inline std::string fmt(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// CPU time of this thread (ms): the update's parts are timed on the CPU, not the wall clock, so
// that the figures mean something on a loaded machine.
inline double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

}  // namespace quadvio::backend::sliding_window_detail

namespace quadvio::backend {

struct SlidingWindowEstimator::Impl {
  using State = sliding_window_detail::State;
  using Landmark = sliding_window_detail::Landmark;

  SlidingWindowOptions o;
  calib::StereoRig rig;
  Mat3 R_C_B[2];  // left, right camera: rig.T_B_C0, rig.T_B_C1() as rotation and position
  Vec3 t_B_C[2];
  PreintegrationOptions pre_options;
  PoseManifold manifold;  // shared by every pose block (the problems do not own it)
  std::unique_ptr<ceres::LossFunction> visual_loss, range_loss;  // shared, not owned by problems

  std::vector<ImuSample> imu;
  std::deque<RangeSample> pending_ranges;
  std::deque<RangeSample> recent_ranges;  // valid readings of the last seconds (airborne gate)
  std::deque<FrameTracks> pending_frames;
  std::deque<FrameTracks> recent_frames;  // for the rest tests

  bool initialised = false;
  std::optional<NavState> init_state;  // initialiseWith() before the first frame
  std::optional<ImuBias> init_bias;
  std::optional<SE3> start_gauge;  // setStartGauge()
  Timestamp init_time_ns = 0;
  std::string init_failure = "no frame yet";

  std::deque<std::unique_ptr<State>> states;
  std::map<std::uint64_t, Landmark> landmarks;
  std::optional<MarginalisationPrior> prior;
  std::vector<std::uint64_t> prior_uids;              // the prior's states, in its order
  std::shared_ptr<ceres::CostFunction> prior_factor;  // of `prior`; reset when it changes
  // The static start's gravity measurement on the first keyframe (until it is marginalised).
  std::optional<std::pair<std::uint64_t, sliding_window_detail::StaticGravityResidual>>
      static_gravity;
  std::optional<sliding_window_detail::StaticGravityResidual> pending_static_gravity;
  std::uint64_t next_uid = 1;
  Stats stats;
  std::optional<StateEstimate::Covariance> covariance;

  // --- the problem of the window (sliding_window_problem.cpp) ---------------------------------
  struct Record {
    ceres::ResidualBlockId id = nullptr;
    std::vector<std::uint64_t> state_uids;
    std::optional<std::uint64_t> landmark;
    int cam = -1;  // reprojections: 0 left, 1 right
    bool is_prior = false;
    bool removed = false;
  };
  struct Built {
    // The factors made for this update only (IMU, bias, zero velocity, ...); declared before
    // the problem, which points at them, so that they outlive it.
    std::vector<std::unique_ptr<ceres::CostFunction>> owned;
    std::unique_ptr<ceres::Problem> problem;
    std::vector<Record> records;
    std::vector<std::uint64_t> landmark_ids;  // in the problem, in order
    // The problem's landmark blocks, one array in landmark_ids' order (reserved by build(),
    // never reallocated): Ceres orders the blocks of an elimination group by address
    // (ParameterBlockOrdering holds std::set<double*>), so the positions inside the landmarks'
    // map nodes, spread over the heap, were eliminated in an order, and the Schur complement
    // summed in one, that depended on the allocator's history (a longer file path changed the
    // 10th digit). build() copies the positions in, solve() copies them back; in between
    // nothing else writes them (docs/backend.md, "Determinism").
    std::vector<std::array<double, 3>> points;
    std::map<std::uint64_t, double*> point_of;  // landmark id -> its block in `points`
  };
  struct BuildSelection {
    bool prior = true, range = true, zero_velocity = true;
  };
  Built build(const BuildSelection& sel);
  /// Each window state's rotation and position, once per pass over the observations.
  struct WindowPose {
    State* state;
    std::uint64_t uid;
    int col;  // first tangent column (parameterOrder)
    Mat3 R_W_B;
    Vec3 p_W_B;
  };
  std::vector<WindowPose> windowPoses() const;
  static const WindowPose& poseOf(const std::vector<WindowPose>& poses, std::uint64_t uid);
  /// The unwhitened reprojection residual (and Jacobians) of a reprojection record at the
  /// current estimate; false when its pixel is gone or the point is behind the camera.
  bool reprojection(const Record& r, const std::vector<WindowPose>& poses, Eigen::Vector2d* e,
                    ReprojectionJacobians* J = nullptr, int* col = nullptr) const;
  void configureSolver(ceres::Solver::Options* so, const Built& b);
  void solve(Built* b);
  void removeOutliers(Built* b);
  bool constrained(const Landmark& l) const;
  /// Parameter blocks in windowHessian()'s order: states (pose, vel, bias) then landmarks.
  std::vector<double*> parameterOrder(const Built& b);

  // --- marginalisation and covariance (sliding_window_marginalisation.cpp) ---------------------
  void marginaliseOldest(Built* b);
  void updateCovariance(Built* b);
  InformationSystem reducedStateInformation(const Built& b) const;

  // --- rest tests and initialisation (sliding_window_init.cpp) -------------------------------
  sliding_window_detail::RestThresholds initThresholds() const;
  sliding_window_detail::RestThresholds standstillThresholds() const;
  /// The frame of recent_frames closest to window_s before t_ns (at least half of it), or null.
  const FrameTracks* restReference(Timestamp t_ns, double window_s) const;
  bool detectStandstill(const FrameTracks& f, const ImuBias& bias);
  bool tryStaticInit(const FrameTracks& f, NavState* state, ImuBias* bias);
  /// The moving start over the buffered frames of the last moving_window_s and f: on success
  /// the state at f (gauge applied) and the gyro bias; else the reason.
  bool tryMovingInit(const FrameTracks& f, NavState* state, ImuBias* bias, std::string* reason);
  void raiseNoiseToVibration(Timestamp t0, Timestamp t1, double ratio);
  void initialHeightFromRange(Timestamp t_ns, NavState* x);
  double start_height_sigma_m = 0.0;  // set by initialHeightFromRange (0: height not from ranges)
  /// Prior sigmas of the first keyframe, W-axis rotations (startWindow's order: position,
  /// roll/pitch, yaw, velocity, gyro bias, accelerometer bias).
  Eigen::VectorXd startSigmas(bool moving) const;
  void startWindow(Timestamp t_ns, const NavState& x, const ImuBias& b, const FrameTracks& f,
                   const Eigen::VectorXd& sigma);

  // --- IMU gate, outages and health (sliding_window_health.cpp) ------------------------------
  ImuGate imu_gate;
  Timestamp last_visual_ns = 0;               // newest frame with >= health_min_tracks features
  std::optional<Timestamp> last_imu_gap_ns;   // newest IMU gap (> 5 periods) seen
  std::deque<Timestamp> saturated_ns;         // flagged samples still in the buffer, in order
  std::optional<FrameTracks> previous_input;  // the frame addTracks() got before
  std::optional<Timestamp> last_frozen_ns;    // newest frame that repeated the one before
  std::optional<Timestamp> lost_at_ns;        // newest time the window was lost
  bool restarting = false;                    // lost, waiting for the restart (kReinitialising)
  std::string lost_reason;
  /// A sample through the gate into the buffer (the gate holds one back); false if none went in.
  bool addGatedImu(const ImuSample& sample);
  /// The pending (held-back) sample, if it would pass the gate, after the buffer: for outputs.
  std::vector<ImuSample> imuWithPending() const;
  /// A frame whose features all sit on exactly the pixels of the frame before (at least
  /// health.min_tracks shared): a repeated frame (a frozen camera or driver), no measurement;
  /// real pixels carry noise. Returns the frame to use (without features when frozen).
  FrameTracks screenRepeatedFrame(const FrameTracks& f);
  /// Books a frame's vision; true when the IMU alone has carried the window too long (lost).
  bool visionOutageTooLong(const FrameTracks& f);
  /// Lost: the window is emptied and restarts from its newest state (initialiseWith's path).
  void restartFromNewest();
  /// Waiting to restart: a frame without enough features is not taken as the first keyframe.
  bool waitForVision(const FrameTracks& f) const;
  /// While restarting: the last state propagated by the IMU to the newest sample.
  StateEstimate restartEstimate() const;
  /// The IMU densities for a span: the configured ones, raised to what the span's samples show
  /// (first differences, as raiseNoiseToVibration) when it holds saturated samples: a clipped,
  /// vibrating IMU is not the quiet one of the datasheet, and vision must carry the span.
  ImuNoiseParams noiseFor(Timestamp t0, Timestamp t1) const;
  /// Status and reason of an estimate at e->t_ns.
  void setHealth(StateEstimate* e) const;

  // --- the update (sliding_window.cpp) ---------------------------------------------------------
  State* stateByUid(std::uint64_t uid) const;
  ImuBias biasOf(const State& s) const { return biasFromBlock(s.bias); }
  ImuPreintegration preintegrate(Timestamp t0, Timestamp t1, const ImuBias& b) const;
  void attachRange(State& s, const RangeSample& r);
  std::optional<Vec3> triangulate(const State& s, const Eigen::Vector2d& left,
                                  const Eigen::Vector2d& right) const;
  void addObservations(State& s, const FrameTracks& f);
  void removeStateObservations(std::uint64_t uid);
  void rememberFrame(const FrameTracks& f);
  void decideKeyframe();
  void processFrame(const FrameTracks& f);
  void processPending();
  StateEstimate stateEstimate(const State& s) const;
};

}  // namespace quadvio::backend
