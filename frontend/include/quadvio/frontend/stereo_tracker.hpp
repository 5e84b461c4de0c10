#pragma once
#include <map>
// Stereo feature tracking of the book's VO (§7.1.4.1, §5.3): Shi-Tomasi corners per quadrant,
// pyramidal Lucas-Kanade (5.47)-(5.48) from the previous to the current left image (temporal) and
// from the left to the right image (stereo), each checked forward-backward, stereo matches also
// against the epipolar constraint (7.1) evaluated on undistorted normalised coordinates with a
// threshold in pixels. Output: core's FrameTracks with stable ids and ages.
#include <cstdint>
#include <opencv2/core.hpp>
#include <ostream>
#include <vector>

#include "quadvio/calib/rig.hpp"
#include "quadvio/core/measurements.hpp"
#include "quadvio/frontend/detector.hpp"
#include "quadvio/frontend/timing.hpp"

namespace quadvio {
class ConfigNode;
}

namespace quadvio::frontend {

struct TrackerOptions {
  DetectorOptions detector;
  /// Re-detect when fewer features than this survive temporal tracking (book: 150).
  int min_tracked = 150;
  int lk_window_px = 15;      ///< side of the square LK window (px; 11 suits 376x240)
  int lk_pyramid_levels = 3;  ///< levels above the full-resolution image
  /// Levels of the backward (check) pass. It starts at the feature's origin, where a correct
  /// forward match converges at once, so it needs no coarse levels; fewer levels halve its cost.
  int lk_backward_pyramid_levels = 0;
  /// Levels of the stereo (left -> right) LK for features matched in the previous frame: it starts
  /// from last frame's disparity moved by the temporal flow, within a pixel or two of the answer,
  /// so the coarse levels (which cost as much as the fine one) are not needed. New features start
  /// from the point-at-infinity guess and use lk_pyramid_levels.
  int lk_stereo_prior_levels = 1;
  /// Levels of the temporal LK when the frame carries the gyro's rotation since the previous
  /// frame (StereoFrame::q_Bprev_B): each feature starts where that rotation moves it, so only
  /// the flow of the translation is left, a few pixels between frames, and the coarse levels
  /// (which cost as much as the fine one) are not needed. The tracks this loses are tracked again
  /// from the same start on lk_pyramid_levels. Set it to lk_pyramid_levels to keep every level.
  int lk_predicted_levels = 1;
  /// When fewer than this fraction of the temporal tracks succeed (the image moved further than
  /// the pyramid reaches), the failed ones are tracked again from the global shift between the
  /// two images (phase correlation on a coarse pyramid level). 0 = never.
  double temporal_retry_below = 0.5;
  /// A feature that found no right match is searched for again only every this many frames (it
  /// is usually outside the right camera's view or occluded there, and a failing LK search runs
  /// all its iterations on every level). 1 = every frame.
  int stereo_retry_every = 4;
  int lk_max_iterations = 30;   ///< per pyramid level
  double lk_epsilon_px = 0.01;  ///< LK stops when the update is smaller than this
  /// OpenCV's minEigThreshold: smallest eigenvalue of LK's 2x2 normal matrix (5.48) divided by
  /// the window's pixel count (OpenCV's internal gradient scale, dimensionless). Rejects flat
  /// patches.
  double lk_min_eigen_threshold = 1e-4;
  /// A track is kept when tracking it back lands within this distance of where it started.
  double forward_backward_px = 0.5;
  /// Largest distance of the right feature from the epipolar line of the left one (7.1), in right
  /// image pixels of the undistorted pinhole image.
  double epipolar_threshold_px = 1.0;
  /// Scale and shift the right image to the left one's mean and standard deviation before the
  /// stereo LK: LK assumes brightness constancy (5.45) and the two cameras' exposures differ
  /// (EuRoC: ~15 grey levels), which otherwise halves the matches that pass forward-backward.
  bool stereo_photometric_normalisation = true;
  /// A frame with fewer usable features than this is unusable (black, saturated, flat): it yields
  /// no tracks and the last good frame stays the reference for the next one.
  int min_features_usable = 20;
  /// How many consecutive unusable frames the reference survives; then tracking restarts.
  int max_bridged_frames = 5;
  /// > 0: each temporal track is refined against its reference image, the one it was detected in
  /// (LK at full resolution from its pixel there, started at the frame-to-frame result), and the
  /// refined pixel is kept when it lies within this distance [px] of that result; otherwise the
  /// current frame becomes the track's reference. The frame-to-frame chain adds each step's error
  /// to the track (a random walk: on the rendered hover the median error of 400-frame-old tracks
  /// is 0.25 px against 0.10 px at 20 frames); the reference does not. A translation-only LK
  /// against a much older view is biased where the patch deforms: reference_max_shift_px bounds
  /// that. 0: off (the default; on in config/frontend/book_376x240.yaml, the simulator's rig,
  /// where it was measured: docs/results/frontend.md).
  double reference_refine_max_px = 0.0;
  /// With reference_refine_max_px: a track that has moved more than this [px] from its reference
  /// pixel takes the current frame as its reference (the view has changed enough to deform the
  /// patch). 0: never (a reference is replaced only when the refinement disagrees).
  double reference_max_shift_px = 10.0;

  /// Reads a `tracker:` mapping (with an optional `detector:` mapping inside). Absent keys keep
  /// the defaults above; unknown keys and out-of-range values throw ConfigError.
  static TrackerOptions fromConfig(const ConfigNode& node);
};
std::ostream& operator<<(std::ostream& os, const TrackerOptions& o);

/// What happened on the last frame.
struct TrackerStats {
  enum class Status {
    kOk,        ///< enough features, and at least min_features_usable matched in the right image
    kNoStereo,  ///< right image missing or too few stereo matches: left tracks only
    kUnusable,  ///< left image missing, or too few features (black, saturated, flat)
  };
  Status status = Status::kUnusable;
  int tracked = 0;         ///< temporal tracks that survived (LK status, forward-backward, border)
  int detected = 0;        ///< new features added this frame
  int stereo_matched = 0;  ///< features with a right pixel
  int rejected_forward_backward = 0;  ///< temporal + stereo
  int rejected_epipolar = 0;
  int temporal_retried = 0;  ///< temporal tracks tried again from the global shift
  /// Temporal tracks started from the gyro's rotation (lk_predicted_levels), and those of them
  /// tracked again on every level.
  int temporal_predicted = 0;
  int temporal_predicted_retried = 0;
  bool detection_ran = false;
  int bridged_frames = 0;  ///< consecutive unusable frames before this one
};
const char* toString(TrackerStats::Status s);

/// A cv::Mat header over the image's bytes (no copy). The Mat must not be written to, and lives no
/// longer than the image's buffer. Throws quadvio::Error when the buffer is smaller than
/// width*height; an empty image gives an empty Mat.
cv::Mat wrapGrayImage(const GrayImage& image);

/// Distance (right-image pixels) of right_px from the epipolar line of left_px (7.1), computed on
/// undistorted normalised coordinates: E = [t_C1_C0]x R_C1_C0 (5.23), line l = E x0, and the
/// normalised residual x1^T l converted to pixels with cam1's focal lengths. nullopt where
/// undistortion fails.
std::optional<double> epipolarErrorPx(const calib::StereoRig& rig, const Eigen::Vector2d& left_px,
                                      const Eigen::Vector2d& right_px);

class StereoTracker {
 public:
  /// Throws quadvio::Error when the rig's images have no size.
  StereoTracker(const calib::StereoRig& rig, const TrackerOptions& options);

  /// Tracks one stereo frame. Never throws for black, saturated, flat or missing images (see
  /// TrackerStats::Status); throws quadvio::Error for an image whose buffer is too small, a size
  /// different from the rig's, or a time not after the previous frame's.
  FrameTracks process(const StereoFrame& frame);

  const TrackerStats& lastStats() const { return stats_; }
  /// detect, temporal_track and stereo_match are set; vo_ms stays 0.
  const FrontendTiming& lastTiming() const { return timing_; }
  const TrackerOptions& options() const { return options_; }
  /// Forgets every track (ids keep counting up, so they never repeat).
  void reset();

 private:
  struct Track {
    std::uint64_t id;
    cv::Point2f left;
    bool has_right;
    cv::Point2f right;
    int age;
    int stereo_misses;            // consecutive frames without a right match
    std::uint64_t ref_frame = 0;  // reference_refine_max_px: the frame it was detected in
    cv::Point2f ref_px;           // ... and its pixel there
  };
  void refineAgainstReference(std::vector<Track>* tracks);
  void trackTemporal(std::vector<Track>* tracks, const std::optional<Quat>& q_Bprev_B);
  // Where the gyro's rotation since the previous frame moves a previous left feature.
  cv::Point2f rotated(const cv::Point2f& left, const Mat3& R_Ccur_Cprev) const;
  void detectNew(const cv::Mat& left, std::vector<Track>* tracks);
  void matchStereo(const cv::Mat& right, std::vector<Track>* tracks);
  cv::Point2f stereoGuess(const cv::Point2f& left) const;

  calib::StereoRig rig_;
  TrackerOptions options_;
  Mat3 E_C1_C0_;
  std::vector<Track> prev_tracks_;
  // LK pyramids, built once per image (the left ones with derivatives): the current left one serves
  // the temporal and the stereo LK and becomes the next frame's previous one (the buffers are
  // swapped, not reallocated).
  std::vector<cv::Mat> pyramid_, prev_pyramid_, right_pyramid_;
  cv::Mat right_normalised_;
  // Scratch buffers of the LK calls, kept to avoid reallocating them every frame.
  std::vector<cv::Point2f> p0_, p1_, back_;
  std::vector<uchar> st_fwd_, st_bwd_;
  std::vector<float> err_;
  bool have_prev_ = false;
  bool have_time_ = false;
  Timestamp prev_t_ns_ = 0;
  int bridged_ = 0;
  std::uint64_t next_id_ = 0;
  std::uint64_t frame_index_ = 0;  // frames processed (reference_refine_max_px)
  std::map<std::uint64_t, std::vector<cv::Mat>> ref_pyramids_;  // by frame, level 0 + derivatives
  TrackerStats stats_;
  FrontendTiming timing_;
};

}  // namespace quadvio::frontend
