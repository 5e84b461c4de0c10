#pragma once
// Internal to the sliding window (not installed): its data (states, observations, landmarks) and
// the Impl behind SlidingWindowEstimator. The Impl keeps the window and the prior; its parts with
// their own state and tests are in quadvio/backend/window/ (the IMU buffer and propagator, the
// standstill detector, the initialiser). The Impl's members are defined in
//   sliding_window.cpp                  public API, outputs
//   sliding_window_update.cpp           the update (one frame): start, prediction, keyframes
//   sliding_window_problem.cpp          the Ceres problem of the window, the solve, outliers
//   sliding_window_marginalisation.cpp  Schur-complement marginalisation (FEJ) and covariance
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
#include "quadvio/backend/factors/no_motion_factor.hpp"
#include "quadvio/backend/factors/reprojection_factor.hpp"
#include "quadvio/backend/factors/static_gravity_factor.hpp"
#include "quadvio/backend/pose_manifold.hpp"
#include "quadvio/backend/sliding_window.hpp"
#include "quadvio/backend/window/imu_buffer.hpp"
#include "quadvio/backend/window/initialiser.hpp"
#include "quadvio/backend/window/standstill_detector.hpp"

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

  Impl(const SlidingWindowOptions& options, const calib::StereoRig& rig);

  SlidingWindowOptions o;  ///< as configured (the IMU densities in use are imu.noise())
  calib::StereoRig rig;
  Mat3 R_C_B[2];  // left, right camera: rig.T_B_C0, rig.T_B_C1() as rotation and position
  Vec3 t_B_C[2];
  PreintegrationOptions pre_options;
  PoseManifold manifold;  // shared by every pose block (the problems do not own it)
  std::unique_ptr<ceres::LossFunction> visual_loss, range_loss;  // shared, not owned by problems

  window::ImuBuffer imu;
  window::StandstillDetector standstill;
  window::Initialiser initialiser;
  std::deque<RangeSample> pending_ranges;
  std::deque<FrameTracks> pending_frames;
  std::deque<FrameTracks> recent_frames;  // for the rest tests and the moving start

  bool initialised = false;
  std::optional<NavState> init_state;  // initialiseWith() before the first frame
  std::optional<ImuBias> init_bias;
  Timestamp init_time_ns = 0;

  std::deque<std::unique_ptr<State>> states;
  std::map<std::uint64_t, Landmark> landmarks;
  std::optional<MarginalisationPrior> prior;
  std::vector<std::uint64_t> prior_uids;              // the prior's states, in its order
  std::shared_ptr<ceres::CostFunction> prior_factor;  // of `prior`; reset when it changes
  // The static start's gravity measurement on the first keyframe (until it is marginalised).
  std::optional<std::pair<std::uint64_t, StaticGravityResidual>> static_gravity;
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
  /// Which keyframe leaves a full window: the oldest, or the second oldest while the oldest
  /// shares window.anchor_min_shared_tracks landmarks with the newest state (the anchor).
  size_t keyframeToMarginalise() const;
  void marginaliseKeyframe(Built* b, size_t index);
  void updateCovariance(Built* b);
  InformationSystem reducedStateInformation(const Built& b) const;

  // --- IMU gate, outages and health (sliding_window_health.cpp) ------------------------------
  ImuGate imu_gate;
  Timestamp last_visual_ns = 0;               // newest frame with >= health.min_tracks features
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

  // --- the update (sliding_window_update.cpp) -------------------------------------------------
  /// The first keyframe at f (a known start, the static or the moving start); false when none.
  bool start(const FrameTracks& f);
  void startWindow(Timestamp t_ns, const window::StartState& start, const FrameTracks& f);
  /// The state at f predicted by the IMU from the newest one.
  std::unique_ptr<State> predictNewState(const FrameTracks& f) const;
  /// Keeps the newest state as a keyframe at a camera outage, else drops it if no keyframe.
  void settleNewest(const FrameTracks& f);
  /// Ranges before f to the newest state, the rest test, the IMU span to s; then s joins.
  void appendState(std::unique_ptr<State> s, const FrameTracks& f);
  /// Solve, outliers, keyframe decision, covariance, marginalisation (timed into stats).
  void optimise();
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
