#pragma once
// The whole frontend for one stereo camera: StereoTracker then StereoVo, with per-stage timing.
// What the apps run; the backend only ever sees the FrameTracks it returns.
#include <ostream>
#include <string>

#include "quadvio/frontend/stereo_tracker.hpp"
#include "quadvio/frontend/stereo_vo.hpp"
#include "quadvio/frontend/timing.hpp"

namespace quadvio::frontend {

struct FrontendOptions {
  TrackerOptions tracker;
  StereoVoOptions vo;

  /// Reads a mapping with optional `tracker:` and `vo:` mappings (docs/frontend.md).
  static FrontendOptions fromConfig(const ConfigNode& node);
  /// Reads the `frontend:` mapping of a YAML file.
  static FrontendOptions loadFile(const std::string& path);
};
std::ostream& operator<<(std::ostream& os, const FrontendOptions& o);

struct FrontendOutput {
  FrameTracks tracks;
  TrackerStats tracker;
  StereoVoResult vo;
  FrontendTiming timing;  ///< all four stages of this frame
};

class StereoFrontend {
 public:
  StereoFrontend(const calib::StereoRig& rig, const FrontendOptions& options,
                 const SE3& T_W_B0 = SE3::Identity());
  /// Throws what StereoTracker::process throws; never for black, flat or missing images.
  /// with_vo = false runs the tracker only (for consumers of the raw tracks, such as the sliding
  /// window): `vo` stays default-constructed and its time 0.
  FrontendOutput process(const StereoFrame& frame, bool with_vo = true);
  const FrontendOptions& options() const { return options_; }

 private:
  FrontendOptions options_;
  StereoTracker tracker_;
  StereoVo vo_;
};

}  // namespace quadvio::frontend
