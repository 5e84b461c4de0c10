#pragma once
// quadvio run's engine: a recorded ASL dataset through the stereo frontend and one estimator,
// offline and deterministically (docs/evaluation.md), in one thread or as a pipeline whose
// stages each handle the frames in order (DatasetRunOptions::threads). Per stereo pair, in order:
// the IMU and range samples up to the pair's time (time order, IMU first on ties), then the
// frontend on the pair, then the pair's FrameTracks and VoMeasurement; the body pose is read with
// estimate() after every frame once the estimator is initialised.
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "quadvio/calib/rig.hpp"
#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/state.hpp"
#include "quadvio/core/trajectory_io.hpp"
#include "quadvio/frontend/stereo_frontend.hpp"

namespace quadvio::apps {

/// Estimator names `quadvio run` accepts, the default first.
std::vector<std::string> runEstimatorNames();
/// The default estimator (the sliding_window once it exists; see the .cpp).
std::string defaultRunEstimator();

struct DatasetRunOptions {
  std::string estimator = defaultRunEstimator();
  /// Estimator configuration file (book filters: config/estimators/<name>.yaml); empty = none,
  /// which is an error for estimators that need one.
  std::string estimator_config;
  frontend::FrontendOptions frontend;
  /// Pace the input to the recording's clock and drop frames that cannot be processed in time.
  bool realtime = false;
  /// With realtime: the recording's clock runs this many times faster than the wall clock.
  double realtime_speed = 1.0;
  /// The VO world is levelled with the mean accelerometer reading of the IMU samples in the last
  /// gravity_window_s before the first processed frame; frames before gravity_min_samples such
  /// samples exist are skipped (counted in frames_waiting_for_imu).
  double gravity_window_s = 0.5;
  int gravity_min_samples = 10;
  /// Keep each estimate's covariance (DatasetRunResult::covariances). Off: the sliding window
  /// does not compute it (its `solver.covariance` is overridden by this), ~0.6 ms per frame on
  /// euroc_v1_01_micro; nothing else run writes uses it.
  bool covariance = false;
  /// Pipeline threads (1 to 3): 1 runs everything in the caller's thread; 2 tracks the frames
  /// (the frontend) in a thread of its own while the caller's reads ahead and estimates; 3
  /// reads, tracks and estimates each in its own. Every stage handles the frames in order, so the
  /// output is the same for every count. --realtime needs 1.
  int threads = 1;
  /// Called after every frame: frames handled so far, total frames, recording time [s].
  std::function<void(size_t, size_t, double)> progress;
};

struct DatasetRunResult {
  std::string estimator;
  std::vector<StampedPose> trajectory;  ///< T_W_B after each frame once initialised
  /// With DatasetRunOptions::covariance: per trajectory pose, its estimate's covariance (empty
  /// when the estimator gave none).
  std::vector<std::optional<StateEstimate::Covariance>> covariances;
  int frames_total = 0;             ///< stereo pairs in the dataset
  int frames = 0;                   ///< pairs that went through the frontend
  int frames_dropped = 0;           ///< --realtime: not processed in time
  int frames_waiting_for_imu = 0;   ///< skipped before the gravity direction was known
  int frames_unreadable = 0;        ///< images that did not decode (skipped)
  double wall_s = 0.0;              ///< wall time of the whole loop
  double recording_s = 0.0;         ///< first to last stereo pair
  std::vector<double> frontend_ms;  ///< per processed frame
  std::vector<double> backend_ms;   ///< per processed frame: every estimator call since the last
  std::optional<double> init_t_s;   ///< first initialised estimate, from the first pair
  std::map<std::string, int> status_counts;  ///< estimator status after each processed frame
  /// The book VO's status per processed frame (empty for sliding_window, which does not run it).
  std::map<std::string, int> vo_status_counts;
  std::vector<double> decode_ms;  ///< per processed frame: reading and decoding both images
  /// Sliding window only, per processed frame once initialised: the update's parts (thread CPU
  /// ms) by name: build, solve, covariance, marginalisation.
  std::map<std::string, std::vector<double>> backend_stage_ms;
  /// Why the estimator was not initialised yet, each new reason once (sliding window only).
  std::vector<std::string> init_failures;
  bool gravity_aligned = false;
  Vec3 gravity_accel_B_m_s2 = Vec3::Zero();  ///< mean specific force used to level W
  SE3 T_W_B0;                                ///< pose given to the VO at the first frame
};

/// Runs `ds` with `rig` (body = IMU frame). Throws quadvio::Error for a dataset without stereo
/// pairs, an unknown estimator or a bad estimator configuration.
DatasetRunResult runDataset(const AslDataset& ds, const calib::StereoRig& rig,
                            const DatasetRunOptions& options);

}  // namespace quadvio::apps
