#include "estimator_stack.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "quadvio/backend/filters/book_filters.hpp"
#include "quadvio/backend/pad/pad_estimator.hpp"
#include "quadvio/backend/road/road_estimator.hpp"
#include "quadvio/backend/sliding_window.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/core/imu_rotation.hpp"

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
  n.push_back("road");        // chapter 6: the road's image-based state (§6.3)
  return n;
}

EstimatorKind estimatorKind(const std::string& name) {
  if (name == "truth") return EstimatorKind::kTruth;
  if (name == "vo") return EstimatorKind::kVo;
  return EstimatorKind::kBackend;
}

bool estimatorUsesDownward(const std::string& name) {
  return name == "pad" || name == "pad_kf" || name == "road";
}

EstimatorStack::EstimatorStack(const std::string& name, const calib::StereoRig& rig,
                               const SE3& T_W_B0, const std::string& config_dir,
                               const frontend::FrontendOptions& frontend,
                               const std::optional<DownwardSetup>& downward)
    : name_(name),
      kind_(estimatorKind(name)),
      rig_(rig),
      T_W_B0_(T_W_B0),
      frontend_options_(frontend) {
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
  } else if (name == "road") {
    if (!downward) {
      throw Error("estimator 'road' needs the downward camera and a road (scene: road)");
    }
    auto road = std::make_unique<backend::RoadEstimator>(
        backend::loadRoadEstimatorOptions(config_dir + "/estimators/road.yaml"),
        backend::RoadGeometry{downward->T_W_road, downward->road_width_m, downward->T_B_C});
    road->setStartPose(T_W_B0);
    estimator_ = std::move(road);
    downward_ = downward;
    road_detector_ = std::make_unique<frontend::RoadDetector>(
        downward->camera, frontend::RoadDetectorOptions::loadFile(downward->road_config));
    road_flow_ = std::make_unique<frontend::OpticalFlowVelocity>(
        downward->camera, downward->T_B_C,
        frontend::LandingPadTrackerOptions::loadFile(downward->tracker_config).flow);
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
  } else if (kind_ == EstimatorKind::kBackend) {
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
    if (const auto* imu = std::get_if<ImuSample>(&it)) {
      if (downward_tracker_ || road_detector_) down_imu_.push_back(*imu);
      if (estimator_) estimator_->addImu(*imu);
      pending_ms_ += msSince(t0);
      recordBackendStages();
    } else if (const auto* att = std::get_if<AttitudeSample>(&it)) {
      last_attitude_ = *att;
      if (road_detector_) {
        // The road's flow removes the rotation with the attitude sensor's rates: the
        // autopilot's bias-corrected ones (the raw gyro's bias shows as a flow bias, f b).
        ImuSample rate;
        rate.t_ns = att->t_ns;
        rate.gyro_rad_s = att->omega_B_rad_s;
        down_att_.push_back(rate);
      }
      if (estimator_) estimator_->addAttitude(*att);
      pending_ms_ += msSince(t0);
    } else if (const auto* range = std::get_if<RangeSample>(&it)) {
      if (estimator_) estimator_->addRange(*range);
      pending_ms_ += msSince(t0);
    } else if (const auto* f = std::get_if<WithTruth<FrameTracks>>(&it)) {
      ready_.push_back(onTracks(f->frame, f->truth));
    } else if (const auto* f = std::get_if<WithTruth<StereoFrame>>(&it)) {
      ready_.push_back(onImages(f->frame, f->truth));
    } else if (const auto* f = std::get_if<WithTruth<DownwardFrame>>(&it)) {
      ready_.push_back(onDownward(f->frame, f->truth));
    }
  }
}

void EstimatorStack::addImu(const ImuSample& s) {
  // A point sample at t (sim/sensors.hpp) arrives after everything stamped at or before t.
  horizon_ns_ = std::max(horizon_ns_, s.t_ns + 1);
  if (stereo_imu_.empty() || s.t_ns > stereo_imu_.back().t_ns) {
    stereo_imu_.push_back(s);
    // Keep the samples since the last stereo frame (and a second more), trimmed in batches.
    Timestamp keep_ns = s.t_ns - fromSeconds(1.0);
    if (last_stereo_ns_) keep_ns = std::min(keep_ns, *last_stereo_ns_ - fromSeconds(0.1));
    if (stereo_imu_.size() > 64 && stereo_imu_[32].t_ns < keep_ns) {
      const auto first_kept = std::find_if(stereo_imu_.begin(), stereo_imu_.end(),
                                           [&](const ImuSample& x) { return x.t_ns >= keep_ns; });
      stereo_imu_.erase(stereo_imu_.begin(), first_kept);
    }
  }
  push(s.t_ns, s);
}
void EstimatorStack::addAttitude(const AttitudeSample& s) {
  push(s.t_ns, s);
}
void EstimatorStack::addRange(const RangeSample& r) {
  push(r.t_ns, r);
}
void EstimatorStack::addTracks(const FrameTracks& tracks, const StateEstimate& truth) {
  push(tracks.t_ns, WithTruth<FrameTracks>{tracks, truth});
}
void EstimatorStack::addImages(const StereoFrame& frame, const StateEstimate& truth) {
  push(frame.t_ns, WithTruth<StereoFrame>{frame, truth});
}
void EstimatorStack::addDownward(const DownwardFrame& frame, const StateEstimate& truth) {
  push(frame.t_ns, WithTruth<DownwardFrame>{frame, truth});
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
  if (kind_ == EstimatorKind::kTruth) {
    e = truth;
  } else if (kind_ == EstimatorKind::kVo) {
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
  FrameEstimate f{e, truth, std::nullopt, std::nullopt, std::nullopt, std::nullopt};
  if (kind_ != EstimatorKind::kTruth) f.vo = vo;
  return f;
}

FrameEstimate EstimatorStack::onTracks(const FrameTracks& tracks, const StateEstimate& truth) {
  if (kind_ == EstimatorKind::kTruth) return afterVo(tracks, VoMeasurement{}, truth, 0.0);
  if (!vo_) vo_ = std::make_unique<frontend::StereoVo>(rig_, frontend_options_.vo, T_W_B0_);
  const auto t0 = std::chrono::steady_clock::now();
  const frontend::StereoVoResult r = vo_->process(tracks);
  return afterVo(tracks, r.measurement, truth, msSince(t0));
}

FrameEstimate EstimatorStack::onImages(const StereoFrame& frame, const StateEstimate& truth) {
  if (!frontend_) {
    frontend_ = std::make_unique<frontend::StereoFrontend>(rig_, frontend_options_, T_W_B0_);
  }
  // The gyro's rotation since the previous frame starts the temporal tracking (as in `quadvio
  // run`). The simulated gyro's bias (config/sensors/*.yaml: mrad/s) is not removed: it turns a
  // feature by well under a pixel per frame, and a bias taken as the mean rate before the first
  // frame would be wrong for a replay that starts in motion.
  StereoFrame f = frame;
  if (last_stereo_ns_ && !f.q_Bprev_B)
    f.q_Bprev_B = gyroRotationBetween(stereo_imu_, *last_stereo_ns_, f.t_ns, Vec3::Zero());
  last_stereo_ns_ = f.t_ns;
  if (f.q_Bprev_B) ++gyro_prior_frames_;
  const auto t0 = std::chrono::steady_clock::now();
  const frontend::FrontendOutput out = frontend_->process(f);
  const double total = msSince(t0);
  const double vo_ms = out.timing.vo_ms;
  frontend_ms_.push_back(total - vo_ms);
  if (kind_ == EstimatorKind::kTruth) return afterVo(out.tracks, out.vo.measurement, truth, 0.0);
  return afterVo(out.tracks, out.vo.measurement, truth, vo_ms);
}

FrameEstimate EstimatorStack::onRoad(const DownwardFrame& frame, const StateEstimate& truth) {
  // §6.3.3: the road detector levels its lines with the attitude sensor's latest sample; the
  // flow runs on the gray image with the attitude sensor's mean rate since the previous frame,
  // its tracking zone centred on the barrier (the book: the zone's centroid is x^i, the
  // barrier's image).
  std::optional<Vec3> omega;
  if (last_down_ns_) omega = frontend::meanBodyRate(down_att_, *last_down_ns_, frame.t_ns);
  down_imu_.clear();
  down_att_.clear();
  last_down_ns_ = frame.t_ns;
  const auto t0 = std::chrono::steady_clock::now();
  std::optional<Mat3> R_L_C;
  if (last_attitude_) {
    R_L_C = frontend::RoadDetector::levelRotation(last_attitude_->q_W_B.toRotationMatrix(),
                                                  downward_->T_B_C.rotationMatrix());
  }
  RoadObservation road = road_detector_->detect(frame.t_ns, frame.rgb, R_L_C);
  frontend::FlowInput in;
  in.omega_B_rad_s = omega;
  if (road.status != VisionStatus::kLost) {
    // The barrier's centre in the real image, from the level one (rotation back).
    const double f = road.f_px;
    const Eigen::Vector2d n(std::cos(road.road_angle_rad), std::sin(road.road_angle_rad));
    const Eigen::Vector2d q = -road.varsigma_px * n / f;  // level normalised coordinates
    const Vec3 b = road.R_L_C.transpose() * Vec3(q.x(), q.y(), 1.0);
    if (b.z() > 0.1) {
      in.zone_centre_px = downward_->camera.project(b);
    }
  }
  const FlowMeasurement flow = road_flow_->process(frame.gray, frame.t_ns, in);
  frontend_ms_.push_back(msSince(t0));
  const auto t1 = std::chrono::steady_clock::now();
  estimator_->addRoad(road);
  estimator_->addFlow(flow);
  const StateEstimate e = estimator_->estimate();
  update_ms_.push_back(msSince(t1) + pending_ms_);
  pending_ms_ = 0.0;
  FrameEstimate f{e, truth, std::nullopt, std::nullopt, estimator_->roadState(), road};
  return f;
}

FrameEstimate EstimatorStack::onDownward(const DownwardFrame& frame, const StateEstimate& truth) {
  if (road_detector_) return onRoad(frame, truth);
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
  FrameEstimate f{e, truth, std::nullopt, out.pad.status, std::nullopt, std::nullopt};
  return f;
}

}  // namespace quadvio::apps
