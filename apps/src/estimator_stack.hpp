#pragma once
// What turns sensor data into the StateEstimate the controller gets, by name:
//   truth          the exact state at the exposure (the reference every estimator is held to)
//   vo             the book's stereo VO pose alone (§7.1.4), velocity by differencing
//   kalman, luenberger, complementary   the book's filters (§7.2) on VO + IMU + ultrasonic
//   sliding_window the optimiser on every feature track, the IMU and the ultrasonic ranges
//   pad, pad_kf    the landing-pad estimator of chapter 6 (§6.1) on the downward camera: the
//                  frontend's pad tracker and optical flow run on its frames
//   road           the road estimator of chapter 6 (§6.3) on the downward camera: the road
//                  detector and the optical flow run on its frames; it gives the image-based
//                  state of the road laws (FrameEstimate::road)
// The same interface serves the closed loop (sim) and, later, recorded datasets.
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "quadvio/backend/estimator.hpp"
#include "quadvio/calib/camera.hpp"
#include "quadvio/calib/rig.hpp"
#include "quadvio/frontend/landing_pad.hpp"
#include "quadvio/frontend/optical_flow.hpp"
#include "quadvio/frontend/road_detector.hpp"
#include "quadvio/frontend/stereo_frontend.hpp"
#include "quadvio/frontend/stereo_vo.hpp"

namespace quadvio::apps {

/// Names accepted by EstimatorStack.
std::vector<std::string> estimatorNames();
/// Whether the estimator `name` runs on the downward camera (pad, pad_kf) rather than the stereo
/// camera: the loop then renders the downward camera and feeds addDownward().
bool estimatorUsesDownward(const std::string& name);

/// The downward camera and the pad, for the estimators that use them.
struct DownwardSetup {
  calib::PinholeRadtan camera;
  SE3 T_B_C;
  SE3 T_W_pad;                 ///< the landing pad in W (the scene's)
  std::string tracker_config;  ///< a `down_camera:` file, e.g. config/frontend/down_camera.yaml
  // The road estimator's: the road (the scene's), the road detector's file
  // (config/frontend/road.yaml); the flow's options come from tracker_config's `flow:`.
  SE3 T_W_road;
  double road_width_m = 1.6;
  std::string road_config;
};

/// What the stack produced for one camera frame.
struct FrameEstimate {
  StateEstimate estimate;
  StateEstimate truth;
  /// The book VO's measurement of this frame (not for "truth").
  std::optional<VoMeasurement> vo;
  /// The downward frontend's pad status at this frame (downward estimators only).
  std::optional<VisionStatus> pad_status;
  /// The road estimator's image-based state and the detector's observation at this frame.
  std::optional<RoadState> road;
  std::optional<RoadObservation> road_observation;
};

/// What an estimator name (estimatorNames()) stands for: the exact state at each frame, the book
/// VO alone, or an estimator of the backend.
enum class EstimatorKind { kTruth, kVo, kBackend };
EstimatorKind estimatorKind(const std::string& name);

class EstimatorStack {
 public:
  /// `config_dir` holds estimators/<name>.yaml. `T_W_B0`: the body pose at the first frame (the
  /// book's VO and filters start from the take-off point, §7.2.4).
  /// `frontend`: the tracker (images) and book-VO settings (both modes).
  /// `downward`: required by the downward estimators (estimatorUsesDownward), ignored otherwise.
  EstimatorStack(const std::string& name, const calib::StereoRig& rig, const SE3& T_W_B0,
                 const std::string& config_dir, const frontend::FrontendOptions& frontend,
                 const std::optional<DownwardSetup>& downward = std::nullopt);
  ~EstimatorStack();

  const std::string& name() const { return name_; }
  EstimatorKind kind() const { return kind_; }
  /// The estimator runs on the downward camera: give it addDownward() frames, not stereo ones.
  bool usesDownward() const { return downward_tracker_ != nullptr || road_detector_ != nullptr; }
  // Measurements arrive as the sensors deliver them; an IMU sample (a point sample at its stamp,
  // delivered a little later) comes after the camera frames stamped before it. The stack holds
  // everything until an IMU sample at or after it has arrived and feeds the estimator in time
  // order, as a real VIO front end does; ready() then returns each frame's estimate.
  void addImu(const ImuSample& s);
  void addAttitude(const AttitudeSample& s);
  void addRange(const RangeSample& r);
  /// One camera frame given as tracks (feature mode). `truth` is used only by "truth".
  void addTracks(const FrameTracks& tracks, const StateEstimate& truth);
  /// One camera frame given as images (the frontend tracks them first).
  void addImages(const StereoFrame& frame, const StateEstimate& truth);
  /// One downward-camera frame (downward estimators): the pad tracker and the optical flow run
  /// on it, their results go to the estimator, and the frame gets an estimate.
  void addDownward(const DownwardFrame& frame, const StateEstimate& truth);
  /// Every frame processed since the last call.
  std::vector<FrameEstimate> takeReady();
  /// Wall time of each frame's estimator update (estimator calls since the previous frame, plus
  /// the book VO for the estimators that consume it, not for sliding_window; image frontend
  /// excluded), milliseconds.
  const std::vector<double>& updateMs() const { return update_ms_; }
  const std::vector<double>& frontendMs() const { return frontend_ms_; }
  /// Stereo frames given to the frontend with the gyro's rotation since the previous one.
  int gyroPriorFrames() const { return gyro_prior_frames_; }
  /// The sliding window's own timing of each of its updates (thread CPU time, ms: "build",
  /// "solve", "covariance", "marginalisation", "update"); empty for the other estimators.
  const std::map<std::string, std::vector<double>>& backendStageMs() const {
    return backend_stage_ms_;
  }

 private:
  FrameEstimate afterVo(const FrameTracks& tracks, const VoMeasurement& vo,
                        const StateEstimate& truth, double vo_ms);
  FrameEstimate onTracks(const FrameTracks& tracks, const StateEstimate& truth);
  FrameEstimate onImages(const StereoFrame& frame, const StateEstimate& truth);
  FrameEstimate onDownward(const DownwardFrame& frame, const StateEstimate& truth);
  FrameEstimate onRoad(const DownwardFrame& frame, const StateEstimate& truth);
  /// A camera frame waiting in the queue, with the truth at its exposure.
  template <typename Frame>
  struct WithTruth {
    Frame frame;
    StateEstimate truth;
  };
  using Item = std::variant<ImuSample, AttitudeSample, RangeSample, WithTruth<FrameTracks>,
                            WithTruth<StereoFrame>, WithTruth<DownwardFrame>>;
  void push(Timestamp t, Item item);
  void release();
  void recordBackendStages();  // after any estimator call: the window's update, if it ran one

  std::multimap<Timestamp, Item> queue_;  // equal stamps keep their arrival order
  Timestamp horizon_ns_ = std::numeric_limits<Timestamp>::min();
  std::vector<FrameEstimate> ready_;

  std::string name_;
  EstimatorKind kind_;
  std::unique_ptr<backend::Estimator> estimator_;                  // null for truth and vo
  std::unique_ptr<frontend::StereoVo> vo_;                         // feature mode
  std::unique_ptr<frontend::StereoFrontend> frontend_;             // image mode
  std::unique_ptr<frontend::LandingPadTracker> downward_tracker_;  // downward estimators
  std::unique_ptr<frontend::RoadDetector> road_detector_;          // road
  std::unique_ptr<frontend::OpticalFlowVelocity> road_flow_;       // road
  std::optional<AttitudeSample> last_attitude_;                    // road: levels the lines
  std::optional<DownwardSetup> downward_;
  std::vector<ImuSample> down_imu_;  // gyro since the previous downward frame
  std::vector<ImuSample> down_att_;  // road: attitude-sensor rates since then (as gyro samples)
  std::optional<Timestamp> last_down_ns_;
  // The gyro as it arrives (images mode): the stereo tracker's rotation prior between frames
  // (StereoFrame::q_Bprev_B), as `quadvio run` gives it. Recorded on arrival, not in time order:
  // a frame is released once a later sample has arrived, so the samples then cover its time.
  std::vector<ImuSample> stereo_imu_;
  std::optional<Timestamp> last_stereo_ns_;
  int gyro_prior_frames_ = 0;
  calib::StereoRig rig_;
  SE3 T_W_B0_;
  frontend::FrontendOptions frontend_options_;
  std::optional<VoMeasurement> last_vo_;
  std::vector<double> update_ms_, frontend_ms_;
  double pending_ms_ = 0.0;  // estimator time spent since the last frame
  std::map<std::string, std::vector<double>> backend_stage_ms_;
  int backend_updates_seen_ = 0;
};

}  // namespace quadvio::apps
