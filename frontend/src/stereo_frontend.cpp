#include "quadvio/frontend/stereo_frontend.hpp"

#include "quadvio/core/config.hpp"

namespace quadvio::frontend {

FrontendOptions FrontendOptions::fromConfig(const ConfigNode& n) {
  n.requireOnlyKeys({"tracker", "vo"});
  FrontendOptions o;
  if (n.has("tracker")) o.tracker = TrackerOptions::fromConfig(n.child("tracker"));
  if (n.has("vo")) o.vo = StereoVoOptions::fromConfig(n.child("vo"));
  return o;
}

FrontendOptions FrontendOptions::loadFile(const std::string& path) {
  return fromConfig(ConfigNode::loadFileSection(path, "frontend"));
}

std::ostream& operator<<(std::ostream& os, const FrontendOptions& o) {
  return os << o.tracker << o.vo;
}

StereoFrontend::StereoFrontend(const calib::StereoRig& rig, const FrontendOptions& options,
                               const SE3& T_W_B0)
    : options_(options), tracker_(rig, options.tracker), vo_(rig, options.vo, T_W_B0) {}

FrontendOutput StereoFrontend::process(const StereoFrame& frame, bool with_vo) {
  FrontendOutput out;
  out.tracks = tracker_.process(frame);
  out.tracker = tracker_.lastStats();
  if (with_vo) out.vo = vo_.process(out.tracks);
  out.timing = tracker_.lastTiming();
  out.timing.vo_ms = out.vo.vo_ms;
  return out;
}

}  // namespace quadvio::frontend
