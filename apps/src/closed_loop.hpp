#pragma once
// The closed loop, composed here because apps/ is the one place that knows every module:
// sim (vehicle + sensors) -> estimator -> controller -> rotor commands -> sim.
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "quadvio/control/flight_controller.hpp"
#include "quadvio/control/metrics.hpp"
#include "quadvio/core/downward.hpp"
#include "quadvio/core/measurements.hpp"
#include "quadvio/core/trajectory_io.hpp"
#include "quadvio/frontend/stereo_frontend.hpp"
#include "quadvio/sim/scenario.hpp"

namespace quadvio::apps {

/// How the closed loop simulates the stereo camera.
enum class CameraMode {
  kFeatures,  ///< landmark projections with pixel noise
  kImages,    ///< rendered stereo pairs through the real frontend
  kNone,      ///< triggers only: enough for the truth estimator
};
/// "features", "images", "none" (the --mode values, a cell's camera_mode).
std::string cameraModeName(CameraMode mode);
/// Throws quadvio::Error for a name that is none of them.
CameraMode parseCameraMode(const std::string& name);

struct ClosedLoopOptions {
  sim::Scenario scenario;
  std::uint64_t seed = 1;
  double duration_s = 0.0;  ///< 0: the scenario's
  control::FlightControllerConfig controller;
  std::string estimator = "truth";  ///< a name of estimatorNames() (estimator_stack.hpp)
  std::string config_dir;           ///< holds estimators/*.yaml and frontend/*.yaml
  /// Frontend options file (a `frontend:` mapping); empty: config_dir/frontend/sim_features.yaml
  /// in features mode, config_dir/frontend/book_376x240.yaml in images mode.
  std::string frontend_config;
  CameraMode camera_mode = CameraMode::kFeatures;
  /// Images mode: 2 renders the right image on a second thread (same bytes as 1).
  int render_threads = 1;
  /// 2: the estimator stack (frontend and estimator) on its own thread beside the simulator and
  /// the renderer, waited for only when an estimate is due (StackRunner): the same flight as 1.
  int threads = 1;
  Duration estimate_latency_ns = 0;  ///< estimate reaches the controller this much later
  Duration log_period_ns = fromMilliseconds(10);
  std::string save_dataset_dir;                                   ///< empty: none
  std::function<void(double sim_s, double duration_s)> progress;  ///< called about once per s
};

/// The estimate delivered for a camera frame, the truth at that frame and the book VO's
/// measurement of it (absent for the truth estimator).
struct EstimatePair {
  StateEstimate estimate;
  StateEstimate truth;
  std::optional<VoMeasurement> vo;
  /// The body height the last valid ultrasonic range at or before the frame gives (the beam
  /// and its mounting turned by the estimate's attitude, floor z = 0): Fig. 7.11's altitude
  /// sensor. Empty without a valid range within 0.5 s.
  std::optional<double> ultrasonic_z_m;
  /// Downward estimators: the pad tracker's status at the frame (detected, predicted, lost).
  std::optional<VisionStatus> pad_status;
};

/// The estimate at each camera frame as flight samples (position and Euler angles as the
/// estimator reports them, against the scenario's set-point of the time), initialised ones only:
/// what the book's tables were computed from (compare and compare-controllers).
std::vector<control::FlightSample> estimateFlightSamples(const std::vector<EstimatePair>& pairs,
                                                         const sim::Scenario& scenario);

struct GroundTruthRow {
  Timestamp t_ns = 0;
  SE3 T_W_B;
  Vec3 v_W_m_s = Vec3::Zero();
  Vec3 bias_gyro_rad_s = Vec3::Zero();
  Vec3 bias_accel_m_s2 = Vec3::Zero();
};

/// The frontend options file a closed loop reads: `frontend_config` if given, else the camera
/// mode's file in config_dir/frontend/.
std::string frontendConfigPath(const std::string& config_dir, const std::string& frontend_config,
                               CameraMode camera_mode);

/// Road following (§6.3.5): per downward frame, the detector's observation, the estimator's state
/// and the truth in the road's frame.
struct RoadLogRow {
  double t_s = 0.0;
  bool engaged = false;
  RoadObservation observation;
  RoadState state;
  double true_lateral_m = 0.0;    ///< camera right of the barrier, road frame
  double true_camera_z_m = 0.0;   ///< camera over the road
  double true_forward_m_s = 0.0;  ///< body velocity along the road
  double true_yaw_rel_rad = 0.0;  ///< body heading relative to the road
  double forward_flow_ref_px_s = 0.0;
};

/// The `road_following` figures after engagement + settle_s (stats.json, docs/results/road.md):
/// from the truth every log period.
struct RoadStats {
  double engaged_at_s = -1.0;  ///< -1: never engaged (no road state at engage_s or after)
  double window_s = 0.0;
  double lateral_mean_m = 0.0, lateral_std_m = 0.0;    ///< body right of the barrier
  double altitude_mean_m = 0.0, altitude_std_m = 0.0;  ///< body z
  double forward_speed_m_s = 0.0;                      ///< mean along the road
  double forward_flow_px_s = 0.0;                      ///< mean true f v / z_camera
  double forward_flow_ref_px_s = 0.0;                  ///< the set-point at the window's end
  double forward_speed_ref_m_s = 0.0;    ///< the set-point in m/s at the mean camera height
  double forward_speed_error_pct = 0.0;  ///< 100 (flow - ref) / ref; 0 when ref is 0
  double along_drift_m = 0.0;            ///< along-road displacement over the window
  int frames = 0, frames_ok = 0, frames_degraded = 0, frames_lost = 0;  ///< road state, window
};

struct ClosedLoopResult {
  std::vector<GroundTruthRow> ground_truth;  ///< every log period
  std::vector<StampedPose> estimate;  ///< each initialised estimate the controller received, once
  std::vector<control::FlightSample> samples;   ///< every log period, for the metrics
  std::vector<EstimatePair> estimate_vs_truth;  ///< every camera frame
  std::vector<double> update_ms;                ///< estimator update wall time per frame
  /// Images mode: the frontend's tracking wall time per frame (ms, without the book VO, which
  /// update_ms charges to the estimators using it); empty in features mode and for truth.
  std::vector<double> frontend_ms;
  /// The sliding window's own stage timing per update (EstimatorStack::backendStageMs).
  std::map<std::string, std::vector<double>> backend_stage_ms;
  int camera_frames = 0;
  int gyro_prior_frames = 0;   ///< stereo frames tracked from the gyro's rotation (images mode)
  double mean_features = 0.0;  ///< per frame (features mode)
  bool crashed = false;
  double crashed_at_s = -1.0;
  /// Estimates with a NaN or Inf that the loop boundary kept from the controller (issue 18).
  int nonfinite_withheld = 0;
  /// Times the attitude sensor repeated its reading (frozen); the attitude loop then ran on the
  /// last sound reading carried on by the gyro.
  int attitude_freezes = 0;
  /// [start, end) of each injected fault (the scenario's `faults:`), for the fault figures.
  std::vector<std::pair<Timestamp, Timestamp>> fault_intervals;
  double sim_s = 0.0;
  double wall_s = 0.0;
  std::vector<RoadLogRow> road_log;     ///< road estimator only
  std::optional<RoadStats> road_stats;  ///< scenarios with road_following
};

/// Runs one closed-loop flight. Deterministic: same options, same result. An estimator on the
/// downward camera (estimatorUsesDownward: pad, pad_kf) turns the scenario's downward camera on,
/// runs the position loop at its rate (the vision rate: 15 Hz, §6.1.5) and needs a landing pad
/// in the scene; the stereo camera then feeds nobody.
ClosedLoopResult runClosedLoop(const ClosedLoopOptions& options);

/// One period of the camera the estimator `name` flies on (the downward camera's for pad and
/// pad_kf, else the stereo camera's): the default estimate latency (§7.2.4).
double defaultLatencyS(const sim::Scenario& scenario, const std::string& estimator);

/// groundtruth.tum, groundtruth.csv, estimate.tum, frames.csv (per camera frame: truth, estimate,
/// VO) and stats.json in `dir`.
void writeRunOutputs(const std::string& dir, const ClosedLoopResult& r);

/// road.png: lateral position, altitude and forward speed against time, as Figs. 6.15-6.19
/// (truth and the road estimator's view). Throws quadvio::Error when gnuplot fails.
void writeRoadFigure(const std::string& dir, const ClosedLoopResult& r);

}  // namespace quadvio::apps
