#include "estimator_stack.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "quadvio/backend/filters/book_filters.hpp"
#include "quadvio/backend/pad/pad_estimator.hpp"
#include "quadvio/backend/sliding_window.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::apps {

namespace {
double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

std::vector<std::string> estimatorNames() {
  std::vector<std::string> n = {"truth", "vo"};
  for (const auto& b : backend::bookFilterVariantNames()) n.push_back(b);
  n.push_back("sliding_window");
  n.push_back("full_batch");  // the window with nothing marginalised: its accuracy limit
  n.push_back("pad");         // chapter 6: the landing pad's direct feedback (§6.1.6)
  n.push_back("pad_kf");      // ... and its per-axis Kalman filter on the IMU
  return n;
}

bool estimatorUsesDownward(const std::string& name) {
  return name == "pad" || name == "pad_kf";
}

EstimatorStack::EstimatorStack(const std::string& name, const calib::StereoRig& rig,
                               const SE3& T_W_B0, const std::string& config_dir,
                               const frontend::FrontendOptions& frontend,
                               const std::optional<DownwardSetup>& downward)
    : name_(name), rig_(rig), T_W_B0_(T_W_B0), frontend_options_(frontend) {
  const auto names = estimatorNames();
  if (std::find(names.begin(), names.end(), name) == names.end()) {
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    throw Error("estimator '" + name + "' is not available (choose one of: " + list + ")");
  }
  if (name == "sliding_window" || name == "full_batch") {
    const std::string file = config_dir + "/estimators/" + name + ".yaml";
    const backend::SlidingWindowOptions options = backend::loadSlidingWindowOptions(file);
    if ((name == "full_batch") != options.window.full_batch) {
      throw Error(file + ": estimator '" + name +
                  "' needs window.full_batch: " + (name == "full_batch" ? "true" : "false"));
    }
    auto sw = std::make_unique<backend::SlidingWindowEstimator>(options, rig);
    sw->setStartGauge(T_W_B0);  // the same take-off pose the book's VO and filters start from
    estimator_ = std::move(sw);
  } else if (estimatorUsesDownward(name)) {
    if (!downward) {
      throw Error("estimator '" + name +
                  "' needs the downward camera and a landing pad (scene: landing_pad)");
    }
    const std::string file = config_dir + "/estimators/" + name + ".yaml";
    const backend::PadEstimatorOptions options = backend::loadPadEstimatorOptions(file);
    if ((name == "pad_kf") != (options.mode == "kalman")) {
      throw Error(file + ": estimator '" + name +
                  "' needs pad.mode: " + (name == "pad_kf" ? "kalman" : "direct"));
    }
    auto pad = std::make_unique<backend::PadEstimator>(
        options, backend::PadGeometry{downward->T_W_pad, downward->T_B_C});
    pad->setStartPose(T_W_B0);  // the take-off point, until the pad is in view
    estimator_ = std::move(pad);
    downward_ = downward;
    downward_tracker_ = std::make_unique<frontend::LandingPadTracker>(
        downward->camera, downward->T_B_C,
        frontend::LandingPadTrackerOptions::loadFile(downward->tracker_config));
  } else if (name != "truth" && name != "vo") {
    estimator_ = backend::loadBookFilter(config_dir + "/estimators/" + name + ".yaml");
  }
}

EstimatorStack::~EstimatorStack() = default;

void EstimatorStack::push(Timestamp t, Item item) {
  queue_.emplace(t, std::move(item));
  release();
}

void EstimatorStack::release() {
  while (!queue_.empty() && queue_.begin()->first < horizon_ns_) {
    Item it = std::move(queue_.begin()->second);
    queue_.erase(queue_.begin());
    // Estimators may do their work in any call (the sliding window optimises once the IMU
    // covers a frame): the time of every call is charged to the next frame's update.
    const auto t0 = std::chrono::steady_clock::now();
    switch (it.kind) {
      case 0:
        if (downward_tracker_) down_imu_.push_back(it.imu);
        if (estimator_) estimator_->addImu(it.imu);
        pending_ms_ += msSince(t0);
        recordBackendStages();
        break;
      case 1:
        if (estimator_) estimator_->addAttitude(it.attitude);
        pending_ms_ += msSince(t0);
        break;
      case 2:
        if (estimator_) estimator_->addRange(it.range);
        pending_ms_ += msSince(t0);
        break;
      case 3:
        ready_.push_back(onTracks(it.tracks, it.truth));
        break;
      case 4:
        ready_.push_back(onImages(it.images, it.truth));
        break;
      default:
        ready_.push_back(onDownward(it.downward, it.truth));
        break;
    }
  }
}

void EstimatorStack::addImu(const ImuSample& s) {
  // A point sample at t (sim/sensors.hpp) arrives after everything stamped at or before t.
  Item it;
  it.kind = 0;
  it.imu = s;
  horizon_ns_ = std::max(horizon_ns_, s.t_ns + 1);
  push(s.t_ns, std::move(it));
}
void EstimatorStack::addAttitude(const AttitudeSample& s) {
  Item it;
  it.kind = 1;
  it.attitude = s;
  push(s.t_ns, std::move(it));
}
void EstimatorStack::addRange(const RangeSample& r) {
  Item it;
  it.kind = 2;
  it.range = r;
  push(r.t_ns, std::move(it));
}
void EstimatorStack::addTracks(const FrameTracks& tracks, const StateEstimate& truth) {
  Item it;
  it.kind = 3;
  it.tracks = tracks;
  it.truth = truth;
  push(tracks.t_ns, std::move(it));
}
void EstimatorStack::addImages(const StereoFrame& frame, const StateEstimate& truth) {
  Item it;
  it.kind = 4;
  it.images = frame;
  it.truth = truth;
  push(frame.t_ns, std::move(it));
}

void EstimatorStack::addDownward(const DownwardFrame& frame, const StateEstimate& truth) {
  Item it;
  it.kind = 5;
  it.downward = frame;
  it.truth = truth;
  push(frame.t_ns, std::move(it));
}

void EstimatorStack::recordBackendStages() {
  const auto* sw = dynamic_cast<const backend::SlidingWindowEstimator*>(estimator_.get());
  if (sw == nullptr) return;
  const auto& st = sw->stats();
  if (st.frames_processed == backend_updates_seen_) return;
  backend_updates_seen_ = st.frames_processed;
  if (!sw->initialised()) return;
  backend_stage_ms_["build"].push_back(st.build_ms);
  backend_stage_ms_["solve"].push_back(st.solve_ms);
  backend_stage_ms_["covariance"].push_back(st.covariance_ms);
  backend_stage_ms_["marginalisation"].push_back(st.marginalisation_ms);
  backend_stage_ms_["update"].push_back(st.update_ms);
}

std::vector<FrameEstimate> EstimatorStack::takeReady() {
  std::vector<FrameEstimate> out;
  out.swap(ready_);
  return out;
}

FrameEstimate EstimatorStack::afterVo(const FrameTracks& tracks, const VoMeasurement& vo,
                                      const StateEstimate& truth, double vo_ms) {
  const auto t0 = std::chrono::steady_clock::now();
  StateEstimate e;
  if (name_ == "truth") {
    e = truth;
  } else if (name_ == "vo") {
    e.t_ns = vo.t_ns;
    e.T_W_B = vo.T_W_B;
    if (last_vo_ && vo.t_ns > last_vo_->t_ns) {
      e.v_W_m_s = (vo.T_W_B.translation() - last_vo_->T_W_B.translation()) /
                  toSeconds(vo.t_ns - last_vo_->t_ns);
    }
    e.status = vo.status == VoMeasurement::Status::kOk         ? StateEstimate::Status::kTracking
               : vo.status == VoMeasurement::Status::kDegraded ? StateEstimate::Status::kDegraded
                                                               : StateEstimate::Status::kLost;
  } else {
    estimator_->addTracks(tracks);
    estimator_->addVo(vo);
    e = estimator_->estimate();
    recordBackendStages();
  }
  last_vo_ = vo;
  // The book VO runs for every estimator (the report plots it), but only the book's filters and
  // "vo" consume it: the sliding window, fed the raw tracks, is not charged for it.
  const double vo_cost_ms = estimator_ && !estimator_->usesVo() ? 0.0 : vo_ms;
  update_ms_.push_back(vo_cost_ms + msSince(t0) + pending_ms_);
  pending_ms_ = 0.0;
  FrameEstimate f{e, truth, std::nullopt, std::nullopt};
  if (name_ != "truth") f.vo = vo;
  return f;
}

FrameEstimate EstimatorStack::onTracks(const FrameTracks& tracks, const StateEstimate& truth) {
  if (name_ == "truth") return afterVo(tracks, VoMeasurement{}, truth, 0.0);
  if (!vo_) vo_ = std::make_unique<frontend::StereoVo>(rig_, frontend_options_.vo, T_W_B0_);
  const auto t0 = std::chrono::steady_clock::now();
  const frontend::StereoVoResult r = vo_->process(tracks);
  return afterVo(tracks, r.measurement, truth, msSince(t0));
}

FrameEstimate EstimatorStack::onImages(const StereoFrame& frame, const StateEstimate& truth) {
  if (!frontend_) {
    frontend_ = std::make_unique<frontend::StereoFrontend>(rig_, frontend_options_, T_W_B0_);
  }
  const auto t0 = std::chrono::steady_clock::now();
  const frontend::FrontendOutput out = frontend_->process(frame);
  const double total = msSince(t0);
  const double vo_ms = out.timing.vo_ms;
  frontend_ms_.push_back(total - vo_ms);
  if (name_ == "truth") return afterVo(out.tracks, out.vo.measurement, truth, 0.0);
  return afterVo(out.tracks, out.vo.measurement, truth, vo_ms);
}

FrameEstimate EstimatorStack::onDownward(const DownwardFrame& frame, const StateEstimate& truth) {
  if (!downward_tracker_) throw Error("estimator '" + name_ + "' does not use the downward camera");
  // The gyro's mean rate since the previous frame removes the rotational flow (5.43); the camera's
  // height from the estimate (ultrasonic) gives the flow its depth when the pad gives none.
  std::optional<Vec3> omega;
  if (last_down_ns_) omega = frontend::meanBodyRate(down_imu_, *last_down_ns_, frame.t_ns);
  down_imu_.clear();
  last_down_ns_ = frame.t_ns;
  const StateEstimate before = estimator_->estimate();
  std::optional<double> altitude_m;
  if (before.status != StateEstimate::Status::kNotInitialised) {
    const double h = before.T_W_B.translation().z() +
                     (before.T_W_B.quaternion() * downward_->T_B_C.translation()).z() -
                     downward_->T_W_pad.translation().z();
    if (h > 0.05 && std::isfinite(h)) altitude_m = h;
  }
  const auto t0 = std::chrono::steady_clock::now();
  frontend::PadTrackerOutput out = downward_tracker_->process(frame, omega, altitude_m);
  frontend_ms_.push_back(msSince(t0));
  out.flow.t_ns = out.pad.t_ns = frame.t_ns;  // the estimator wants every input stamped
  const auto t1 = std::chrono::steady_clock::now();
  estimator_->addFlow(out.flow);
  estimator_->addPad(out.pad);
  const StateEstimate e = estimator_->estimate();
  update_ms_.push_back(msSince(t1) + pending_ms_);
  pending_ms_ = 0.0;
  FrameEstimate f{e, truth, std::nullopt, out.pad.status};
  return f;
}

}  // namespace quadvio::apps
