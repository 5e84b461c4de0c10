#include "closed_loop.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "estimator_stack.hpp"
#include "plot.hpp"
#include "quadvio/calib/rig_io.hpp"
#include "quadvio/control/road_controller.hpp"
#include "quadvio/core/asl_writer.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/sim/faults.hpp"
#include "quadvio/sim/feature_camera.hpp"
#include "quadvio/sim/renderer.hpp"
#include "quadvio/sim/replay.hpp"
#include "stack_runner.hpp"

namespace quadvio::apps {

namespace {

// The exact state at an exposure: what "truth" delivers, and the reference for the others.
StateEstimate truthAt(const sim::TrueState& s) {
  StateEstimate truth;
  truth.t_ns = s.t_ns;
  truth.T_W_B = s.T_W_B;
  truth.v_W_m_s = s.v_W_m_s;
  truth.omega_B_rad_s = s.omega_B_rad_s;
  truth.status = StateEstimate::Status::kTracking;
  return truth;
}

// Routes the simulator's measurements: attitude to the controller, truth-derived estimates
// (delayed by the latency) at the vision rate, everything to the dataset writer if any.
class LoopSink : public sim::SensorSink {
 public:
  LoopSink(const ClosedLoopOptions& o, AslWriter* writer, sim::FeatureCamera* features,
           const sim::StereoRenderer* renderer, StackRunner* stack,
           std::vector<EstimatePair>* pairs, const sim::Renderer* down, const SE3& T_B_down)
      : o_(o),
        writer_(writer),
        features_(features),
        renderer_(renderer),
        stack_(stack),
        pairs_(pairs),
        down_(down),
        T_B_down_(T_B_down) {}

  void onImu(const ImuSample& s) override {
    if (writer_) writer_->writeImu(s);
    stack_->addImu(s);
    collect(kNothingDue);
    // Frozen attitude sensor: the attitude loop flies on the last sound reading carried on by
    // the gyro (issue 18).
    if (attitude_frozen_ && s.t_ns > last_gyro_ns_ && s.gyro_rad_s.allFinite()) {
      const double dt = toSeconds(s.t_ns - last_gyro_ns_);
      attitude_.q_W_B = (attitude_.q_W_B * expSO3(s.gyro_rad_s * dt)).normalized();
      attitude_.omega_B_rad_s = s.gyro_rad_s;
      attitude_.t_ns = s.t_ns;
    }
    last_gyro_ns_ = std::max(last_gyro_ns_, s.t_ns);
  }
  void onAttitude(const AttitudeSample& s) override {
    stack_->addAttitude(s);
    collect(kNothingDue);
    // A reading identical to the one before, bit for bit, is a frozen sensor: its noise makes
    // real readings differ.
    const bool frozen = have_attitude_ && s.q_W_B.coeffs() == last_attitude_.q_W_B.coeffs() &&
                        s.omega_B_rad_s == last_attitude_.omega_B_rad_s;
    last_attitude_ = s;
    if (frozen) {
      if (!attitude_frozen_) ++attitude_freezes_;
      attitude_frozen_ = true;
      return;
    }
    attitude_frozen_ = false;
    attitude_.t_ns = s.t_ns;
    attitude_.q_W_B = s.q_W_B;
    attitude_.omega_B_rad_s = s.omega_B_rad_s;
    have_attitude_ = true;
  }
  /// Times the attitude sensor froze (identical readings), the loop then on the gyro.
  int attitudeFreezes() const { return attitude_freezes_; }
  void onRange(const RangeSample& r) override {
    if (writer_) writer_->writeRange(r);
    if (r.valid) ranges_.push_back(r);
    stack_->addRange(r);
    collect(kNothingDue);
  }
  void onCameraTrigger(const sim::TrueState& s) override {
    ++frames_;
    if (stack_->stack().usesDownward()) {
      // The estimator flies on the downward camera: the stereo pair is only recorded.
      if (writer_ && renderer_) writer_->writeStereo(renderer_->render(s.t_ns, s.T_W_B));
      return;
    }
    const StateEstimate truth = truthAt(s);
    if (features_) {
      FrameTracks tracks = features_->observe(s);
      if (faults_) tracks = faults_->tracks(tracks);
      feature_sum_ += static_cast<double>(tracks.features.size());
      stack_->addTracks(tracks, truth);
    } else if (renderer_ && (writer_ || stack_->stack().kind() != EstimatorKind::kTruth)) {
      StereoFrame f = renderer_->render(s.t_ns, s.T_W_B);
      if (faults_) f = faults_->images(f);
      if (writer_) writer_->writeStereo(f);
      if (stack_->stack().kind() != EstimatorKind::kTruth) {
        stack_->addImages(f, truth);
      } else {
        stack_->addTracks(FrameTracks{s.t_ns, {}}, truth);
      }
    } else {
      // No camera data needed (truth, nothing saved): the images would be rendered for nobody.
      stack_->addTracks(FrameTracks{s.t_ns, {}}, truth);
    }
    collect(kNothingDue);
  }
  // The downward camera (§5.4), a colour camera (§6.3.3.1 segments the road by colour): its
  // colour image recorded as it is, and colour and gray given to the estimators that use it
  // (chapter 6).
  void onDownCameraTrigger(const sim::TrueState& s) override {
    if (!down_ || (!writer_ && !stack_->stack().usesDownward())) return;
    DownwardFrame f;
    f.t_ns = s.t_ns;
    f.rgb = down_->renderRgb(s.T_W_B * T_B_down_, &f.gray);
    if (writer_) writer_->writeCamera("cam2", s.t_ns, f.rgb);
    if (!stack_->stack().usesDownward()) return;
    stack_->addDownward(f, truthAt(s));
    collect(kNothingDue);
  }

  // Estimates the stack has finished reach the controller `latency` after their frame; with the
  // stack on its own thread, those due by `due_ns` are waited for (StackRunner).
  static constexpr Timestamp kNothingDue = std::numeric_limits<Timestamp>::min();
  void collect(Timestamp due_ns) { take(stack_->takeReady(due_ns)); }
  /// After the flight: the estimates the stack has still finished.
  void finish() { take(stack_->finish()); }
  void take(std::vector<FrameEstimate> ready) {
    for (FrameEstimate& f : ready) {
      if (f.road) pending_road_.push_back({f.truth.t_ns + o_.estimate_latency_ns, *f.road});
      if (f.road && f.road_observation && road_) logRoad(f);
      pending_.push_back({f.truth.t_ns + o_.estimate_latency_ns, f.estimate});
      const std::optional<double> z_us = ultrasonicHeight(f.truth.t_ns, f.estimate.T_W_B);
      pairs_->push_back(
          {std::move(f.estimate), std::move(f.truth), std::move(f.vo), z_us, f.pad_status});
    }
  }

  // The floor z = 0 along the beam: p_U,z + range d_z = 0 with p_U = p_B + R t_B_U and
  // d = R R_B_U e_z, so z_B = -range d_z - (R t_B_U)_z.
  std::optional<double> ultrasonicHeight(Timestamp t_ns, const SE3& T_W_B) const {
    auto it = std::upper_bound(ranges_.begin(), ranges_.end(), t_ns,
                               [](Timestamp t, const RangeSample& r) { return t < r.t_ns; });
    if (it == ranges_.begin()) return std::nullopt;
    --it;
    if (t_ns - it->t_ns > fromMilliseconds(500)) return std::nullopt;
    const SE3& T_B_U = o_.scenario.sensors.ultrasonic.T_B_U;
    const Vec3 d_W = T_W_B.quaternion() * (T_B_U.quaternion() * Vec3::UnitZ());
    const Vec3 t_W = T_W_B.quaternion() * T_B_U.translation();
    return -it->range_m * d_W.z() - t_W.z();
  }

  /// Sensor faults (issue 18): the simulator's streams then enter through the FaultSink.
  void setFaults(sim::FaultInjector* faults, sim::SensorSink* input) {
    faults_ = faults;
    input_ = input;
  }
  /// Where the simulator sends its measurements: the fault sink, or this.
  sim::SensorSink* input() { return input_ ? input_ : this; }
  /// Estimates with a NaN or Inf the loop boundary withheld from the controller.
  int nonfiniteWithheld() const { return nonfinite_; }

  /// The newest estimate whose delivery time has come. No NaN or Inf passes: such an estimate
  /// is replaced by the last finite one, marked lost (issue 18).
  const StateEstimate& estimateAt(Timestamp t_ns, std::vector<StampedPose>* log) {
    collect(t_ns);
    while (!pending_.empty() && pending_.front().first <= t_ns) {
      if (allFinite(pending_.front().second)) {
        current_ = pending_.front().second;
      } else {
        ++nonfinite_;
        current_.status = StateEstimate::Status::kLost;
        current_.status_reason = "non-finite estimate withheld at the loop boundary";
        pending_.pop_front();
        continue;
      }
      // estimate.tum: initialised estimates only, each once, in time order (evo and
      // `quadvio eval` read it as a trajectory).
      if (current_.status != StateEstimate::Status::kNotInitialised &&
          (log->empty() || current_.t_ns > log->back().t_ns)) {
        log->push_back({current_.t_ns, current_.T_W_B});
      }
      pending_.pop_front();
    }
    return current_;
  }
  /// The newest road state whose delivery time has come (road estimator).
  const std::optional<RoadState>& roadAt(Timestamp t_ns) {
    while (!pending_road_.empty() && pending_road_.front().first <= t_ns) {
      road_now_ = pending_road_.front().second;
      pending_road_.pop_front();
    }
    return road_now_;
  }
  void setRoadLog(const sim::RoadInfo* road, std::vector<RoadLogRow>* log) {
    road_ = road;
    road_log_ = log;
  }
  void logRoad(const FrameEstimate& f) {
    RoadLogRow row;
    row.t_s = toSeconds(f.truth.t_ns);
    row.observation = *f.road_observation;
    row.state = *f.road;
    const SE3 T_road_W = road_->T_W_road.inverse();
    const Vec3 p_C = T_road_W * (f.truth.T_W_B * T_B_down_).translation();
    row.true_lateral_m = p_C.x() - 0.5 * road_->pattern.width_m;
    row.true_camera_z_m = p_C.z();
    row.true_forward_m_s = (T_road_W.quaternion() * f.truth.v_W_m_s).y();
    const Mat3 R = T_road_W.rotationMatrix() * f.truth.T_W_B.rotationMatrix();
    row.true_yaw_rel_rad = wrapToPi(std::atan2(R(1, 0), R(0, 0)) - M_PI / 2);
    row.forward_flow_ref_px_s = o_.scenario.road_following.forwardFlowAt(row.t_s);
    row.engaged =
        o_.scenario.road_following.enabled && row.t_s >= o_.scenario.road_following.engage_s;
    road_log_->push_back(row);
  }
  static double wrapToPi(double a) { return std::remainder(a, 2.0 * M_PI); }
  bool haveAttitude() const { return have_attitude_; }
  int frames() const { return frames_; }
  double meanFeatures() const { return frames_ ? feature_sum_ / frames_ : 0.0; }
  const control::AttitudeState& attitude() const { return attitude_; }

 private:
  const ClosedLoopOptions& o_;
  AslWriter* writer_;
  sim::FeatureCamera* features_;
  const sim::StereoRenderer* renderer_;
  StackRunner* stack_;
  std::vector<EstimatePair>* pairs_;
  const sim::Renderer* down_;
  SE3 T_B_down_;
  int frames_ = 0;
  double feature_sum_ = 0.0;
  control::AttitudeState attitude_;
  bool have_attitude_ = false;
  AttitudeSample last_attitude_;  // the previous reading (frozen-sensor test)
  bool attitude_frozen_ = false;
  int attitude_freezes_ = 0;
  Timestamp last_gyro_ns_ = 0;
  std::deque<std::pair<Timestamp, StateEstimate>> pending_;
  std::deque<std::pair<Timestamp, RoadState>> pending_road_;
  std::optional<RoadState> road_now_;
  const sim::RoadInfo* road_ = nullptr;
  std::vector<RoadLogRow>* road_log_ = nullptr;
  std::vector<RangeSample> ranges_;  // valid ones, in time order
  StateEstimate current_;            // kNotInitialised until the first one arrives
  sim::FaultInjector* faults_ = nullptr;
  sim::SensorSink* input_ = nullptr;
  int nonfinite_ = 0;
};

// The two ways the vehicle moves: flown by the controller in the Bullet world, or replaying a
// recorded trajectory (no controller). The loop below serves both.
struct ClosedLoopPlant {
  sim::Simulator sim;
  control::FlightController controller;
  sim::RotorSpeeds cmd;
  ClosedLoopPlant(const sim::SimulatorConfig& sc, const control::FlightControllerConfig& cc)
      : sim(sc), controller(cc, sc.vehicle), cmd(sim.rotorSpeeds()) {}
  Timestamp now() const { return sim.now(); }
  sim::GroundTruthRecord groundTruth() const { return sim.groundTruth(); }
  double thrust() const { return sim.lastWrench().thrust_N; }
  Vec3 torque() const { return sim.lastWrench().torque_B_Nm; }
  bool crashed() const { return sim.crashed(); }
  // Road following (§6.3.5): the truth flies the take-off (the book's manual take-off), the road
  // laws take over at engage_s once the road estimator's state is ok, then fly on it alone.
  std::unique_ptr<control::RoadFlightController> road;
  const sim::RoadFollowingPlan* plan = nullptr;
  control::RoadSetpoint road_sp;
  double engaged_at_s = -1.0;
  void step(LoopSink& sink, const control::PositionSetpoint& sp, std::vector<StampedPose>* log) {
    if (sink.haveAttitude()) {
      const StateEstimate& est = sink.estimateAt(sim.now(), log);
      if (road) {
        const double t_s = toSeconds(sim.now());
        const std::optional<RoadState>& rs = sink.roadAt(sim.now());
        if (engaged_at_s < 0 && t_s >= plan->engage_s && rs && rs->status == VisionStatus::kOk) {
          engaged_at_s = t_s;
          road_sp.inv_omega_1_px = rs->inv_omega_1_px;  // hold the altitude found (§6.3.5)
        }
        if (engaged_at_s >= 0) {
          road_sp.forward_flow_px_s = plan->forwardFlowAt(t_s);
          cmd = road->update(sim.now(), *rs, sink.attitude(), road_sp).rotor_speed_rad_s;
        } else {
          const sim::GroundTruthRecord gt = sim.groundTruth();
          StateEstimate pilot;
          pilot.t_ns = sim.now();
          pilot.T_W_B = gt.state.T_W_B;
          pilot.v_W_m_s = gt.state.v_W_m_s;
          pilot.status = StateEstimate::Status::kTracking;
          cmd = controller.update(sim.now(), pilot, sink.attitude(), sp).rotor_speed_rad_s;
        }
      } else {
        cmd = controller.update(sim.now(), est, sink.attitude(), sp).rotor_speed_rad_s;
      }
    }
    sim.step(cmd, sink.input());
  }
};

struct ReplayPlant {
  std::unique_ptr<sim::TrajectorySpline> spline;
  std::unique_ptr<sim::ReplaySimulator> sim;
  Timestamp now() const { return sim->now(); }
  sim::GroundTruthRecord groundTruth() const { return sim->groundTruth(); }
  double thrust() const { return 0.0; }
  Vec3 torque() const { return Vec3::Zero(); }
  bool crashed() const { return false; }
  void step(LoopSink& sink, const control::PositionSetpoint&, std::vector<StampedPose>* log) {
    sink.estimateAt(sim->now(), log);
    sim->step(sink.input());
  }
};

template <typename Plant>
void runLoop(const ClosedLoopOptions& o, Plant& plant, LoopSink& sink, AslWriter* writer,
             double duration, ClosedLoopResult* r) {
  const Timestamp end_ns = fromSeconds(duration);
  Timestamp next_log = 0, next_progress = kNsPerSecond;
  while (plant.now() < end_ns) {
    const Timestamp t = plant.now();
    const sim::ScenarioSetpoint& sp = o.scenario.setpointAt(toSeconds(t));
    control::PositionSetpoint setpoint;
    setpoint.p_W_m = sp.p_W_m;
    setpoint.yaw_rad = sp.yaw_rad;
    if (t >= next_log) {
      const sim::GroundTruthRecord gt = plant.groundTruth();
      r->ground_truth.push_back(
          {t, gt.state.T_W_B, gt.state.v_W_m_s, gt.bias_gyro_rad_s, gt.bias_accel_m_s2});
      if (writer) {
        GroundTruthSample g;
        g.t_ns = t;
        g.T_W_B = gt.state.T_W_B;
        g.v_W_m_s = gt.state.v_W_m_s;
        g.bias_gyro_rad_s = gt.bias_gyro_rad_s;
        g.bias_accel_m_s2 = gt.bias_accel_m_s2;
        writer->writeGroundTruth(g);
      }
      control::FlightSample fs;
      fs.t_ns = t;
      fs.p_W_m = gt.state.T_W_B.translation();
      fs.rpy_rad = rollPitchYawFromRotation(gt.state.T_W_B.rotationMatrix());
      fs.setpoint = setpoint;
      fs.thrust_N = plant.thrust();
      fs.torque_B_N_m = plant.torque();
      r->samples.push_back(fs);
      next_log += o.log_period_ns;
    }
    plant.step(sink, setpoint, &r->estimate);
    if (plant.crashed() && !r->crashed) {
      r->crashed = true;
      r->crashed_at_s = toSeconds(plant.now());
    }
    if (o.progress && plant.now() >= next_progress) {
      o.progress(toSeconds(plant.now()), duration);
      next_progress += kNsPerSecond;
    }
  }
  r->sim_s = toSeconds(plant.now());
  // The estimates the stack finished after the last due one (the stack's thread stops here):
  // before anything reads the pairs, the road log or the stack's figures.
  sink.finish();
}

}  // namespace

namespace {
constexpr std::pair<CameraMode, const char*> kCameraModeNames[] = {
    {CameraMode::kFeatures, "features"},
    {CameraMode::kImages, "images"},
    {CameraMode::kNone, "none"}};
}  // namespace

std::string cameraModeName(CameraMode mode) {
  for (const auto& [m, name] : kCameraModeNames) {
    if (m == mode) return name;
  }
  return "none";
}

CameraMode parseCameraMode(const std::string& name) {
  for (const auto& [m, n] : kCameraModeNames) {
    if (name == n) return m;
  }
  throw Error("camera mode '" + name + "': expected features, images or none");
}

std::string frontendConfigPath(const std::string& config_dir, const std::string& frontend_config,
                               CameraMode camera_mode) {
  if (!frontend_config.empty()) return frontend_config;
  // Features carry the sensor file's pixel noise (0.5 px), rendered images KLT's ~0.05 px: each
  // mode has its own file (docs/frontend.md, "Settings per input").
  const std::string file =
      camera_mode == CameraMode::kImages ? "book_376x240.yaml" : "sim_features.yaml";
  return config_dir + "/frontend/" + file;
}

namespace {

double meanOf(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}
double stdOf(const std::vector<double>& v) {
  const double m = meanOf(v);
  double s = 0.0;
  for (double x : v) s += (x - m) * (x - m);
  return v.size() > 1 ? std::sqrt(s / static_cast<double>(v.size() - 1)) : 0.0;
}

/// The figures of the "Done when" from the truth, after engagement + settle_s.
RoadStats roadStats(const sim::RoadFollowingPlan& plan, double engaged_at_s,
                    const sim::RoadInfo& road, const sim::DownCameraSimParams& cam,
                    const ClosedLoopResult& r) {
  RoadStats st;
  st.engaged_at_s = engaged_at_s;
  if (engaged_at_s < 0) return st;
  const double from = engaged_at_s + plan.settle_s;
  const SE3 T_road_W = road.T_W_road.inverse();
  std::vector<double> lateral, z, forward, flow, cam_z;
  double along0 = 0.0, along1 = 0.0, t0 = -1.0, t1 = 0.0;
  for (const GroundTruthRow& g : r.ground_truth) {
    const double t = toSeconds(g.t_ns);
    if (t < from) continue;
    const Vec3 p = T_road_W * g.T_W_B.translation();
    const Vec3 pc = T_road_W * (g.T_W_B * cam.T_B_C).translation();
    const double v = (T_road_W.quaternion() * g.v_W_m_s).y();
    lateral.push_back(p.x() - 0.5 * road.pattern.width_m);
    z.push_back(g.T_W_B.translation().z());
    forward.push_back(v);
    cam_z.push_back(pc.z());
    flow.push_back(cam.camera.fx * v / pc.z());
    if (t0 < 0) {
      t0 = t;
      along0 = p.y();
    }
    t1 = t;
    along1 = p.y();
  }
  st.window_s = t0 < 0 ? 0.0 : t1 - t0;
  st.lateral_mean_m = meanOf(lateral);
  st.lateral_std_m = stdOf(lateral);
  st.altitude_mean_m = meanOf(z);
  st.altitude_std_m = stdOf(z);
  st.forward_speed_m_s = meanOf(forward);
  st.forward_flow_px_s = meanOf(flow);
  st.forward_flow_ref_px_s = plan.forwardFlowAt(t1);
  st.forward_speed_ref_m_s = st.forward_flow_ref_px_s * meanOf(cam_z) / cam.camera.fx;
  st.forward_speed_error_pct =
      st.forward_flow_ref_px_s != 0.0
          ? 100.0 * (st.forward_flow_px_s - st.forward_flow_ref_px_s) / st.forward_flow_ref_px_s
          : 0.0;
  st.along_drift_m = along1 - along0;
  for (const RoadLogRow& row : r.road_log) {
    if (row.t_s < from) continue;
    ++st.frames;
    if (row.state.status == VisionStatus::kOk) ++st.frames_ok;
    if (row.state.status == VisionStatus::kDegraded) ++st.frames_degraded;
    if (row.state.status == VisionStatus::kLost) ++st.frames_lost;
  }
  return st;
}

}  // namespace

ClosedLoopResult runClosedLoop(const ClosedLoopOptions& o) {
  const bool downward = estimatorUsesDownward(o.estimator);
  if (o.camera_mode == CameraMode::kNone && estimatorKind(o.estimator) != EstimatorKind::kTruth &&
      !downward) {
    throw Error("estimator '" + o.estimator + "' needs camera data: use features or images mode");
  }
  const auto wall0 = std::chrono::steady_clock::now();
  sim::SimulatorConfig sc = o.scenario.simulatorConfig(o.seed);
  if (downward) sc.sensors.down_camera.enabled = true;  // the estimator's only camera
  const sim::Scene scene = sim::makeIndoorRoom(o.scenario.scene);
  for (const sim::SceneBox& b : scene.collisionBoxes()) {
    sc.scene_boxes.push_back({b.T_W_box, b.half_extents_m});
  }
  const calib::StereoRig rig = calib::loadStereoRig(sc.sensors.camera.rig_file);
  std::unique_ptr<sim::FeatureCamera> features;
  std::unique_ptr<sim::StereoRenderer> renderer;
  if (o.camera_mode == CameraMode::kFeatures) {
    sim::FeatureCameraOptions fo;
    fo.pixel_noise_px = sc.sensors.camera.pixel_noise_px;
    features = std::make_unique<sim::FeatureCamera>(scene, rig, fo,
                                                    sim::sensorSeed(o.seed, "cam_features"));
  } else if (o.camera_mode == CameraMode::kImages) {
    renderer =
        std::make_unique<sim::StereoRenderer>(scene, rig, sim::RenderOptions{}, o.render_threads);
  }

  std::unique_ptr<AslWriter> writer;
  std::unique_ptr<sim::Renderer> down;  // rendered to be saved or for a downward estimator
  if (downward) down = std::make_unique<sim::Renderer>(scene, sc.sensors.down_camera.camera);
  if (!o.save_dataset_dir.empty()) {
    AslWriterOptions wo;
    AslImuCalibration imu;
    imu.rate_hz = sc.sensors.imu.rate_hz;
    imu.noise = sc.sensors.imu.noise;
    wo.imu = imu;
    wo.range = true;
    if (renderer) {
      // The rig as ASL calibration files (4-coefficient radtan: the rig's k3 must be 0).
      const auto camCalib = [&](const calib::PinholeRadtan& c, const SE3& T_B_C) {
        AslCameraCalibration a;
        a.camera_model = "pinhole";
        a.distortion_model = "radial-tangential";
        a.intrinsics = {c.fx, c.fy, c.cx, c.cy};
        a.distortion = {c.k1, c.k2, c.p1, c.p2};
        a.width = c.width;
        a.height = c.height;
        a.rate_hz = sc.sensors.camera.rate_hz;
        a.T_B_C = T_B_C;
        return a;
      };
      wo.cam0 = camCalib(rig.cam0, rig.T_B_C0);
      wo.cam1 = camCalib(rig.cam1, rig.T_B_C1());
    }
    if (sc.sensors.down_camera.enabled) {
      if (!down) down = std::make_unique<sim::Renderer>(scene, sc.sensors.down_camera.camera);
      wo.extra_cameras.push_back({"cam2", sim::aslCalibration(sc.sensors.down_camera)});
    }
    writer = std::make_unique<AslWriter>(o.save_dataset_dir, wo);
  }
  // A replay's motion, fitted before the estimators start: its first pose is their gauge.
  std::unique_ptr<sim::TrajectorySpline> replay_spline;
  if (o.scenario.kind == "replay") {
    replay_spline = std::make_unique<sim::TrajectorySpline>(sim::replayPoses(o.scenario),
                                                            o.scenario.knot_spacing_s);
  }
  // Every estimator starts from the same gauge, the pose at the first frame (§7.2.4): the take-off
  // pose, or the replay's first pose (its heading is the recording's, not 0).
  const SE3 T_W_B0 =
      replay_spline ? replay_spline->pose(replay_spline->startNs()) : sc.initial_T_W_B;
  std::optional<DownwardSetup> down_setup;
  if (downward && o.estimator == "road") {
    if (!scene.road()) {
      throw Error("estimator 'road' needs a road: scenario '" + o.scenario.name +
                  "' has scene.road.enabled false");
    }
    down_setup = DownwardSetup{sc.sensors.down_camera.camera,
                               sc.sensors.down_camera.T_B_C,
                               SE3(),
                               o.config_dir + "/frontend/down_camera.yaml",
                               scene.road()->T_W_road,
                               scene.road()->pattern.width_m,
                               o.config_dir + "/frontend/road.yaml"};
  } else if (downward) {
    if (!scene.landingPad()) {
      throw Error("estimator '" + o.estimator + "' needs a landing pad: scenario '" +
                  o.scenario.name + "' has scene.landing_pad.enabled false");
    }
    DownwardSetup d;
    d.camera = sc.sensors.down_camera.camera;
    d.T_B_C = sc.sensors.down_camera.T_B_C;
    d.T_W_pad = scene.landingPad()->T_W_pad;
    d.tracker_config = o.config_dir + "/frontend/down_camera.yaml";
    down_setup = d;
  }
  if (o.scenario.road_following.enabled && o.estimator != "road") {
    throw Error("scenario '" + o.scenario.name + "' flies the road laws: use --estimator road");
  }
  EstimatorStack stack(o.estimator, rig, T_W_B0, o.config_dir,
                       frontend::FrontendOptions::loadFile(
                           frontendConfigPath(o.config_dir, o.frontend_config, o.camera_mode)),
                       down_setup);
  ClosedLoopResult r;
  StackRunner runner(&stack, o.threads, o.estimate_latency_ns);
  LoopSink sink(o, writer.get(), features.get(), renderer.get(), &runner, &r.estimate_vs_truth,
                down.get(), sc.sensors.down_camera.T_B_C);
  std::unique_ptr<sim::FaultInjector> faults;
  std::unique_ptr<sim::FaultSink> fault_sink;
  if (!o.scenario.faults.empty()) {
    faults = std::make_unique<sim::FaultInjector>(o.scenario.faults, o.seed, sc.sensors.imu);
    fault_sink =
        std::make_unique<sim::FaultSink>(faults.get(), &sink, sc.sensors.ultrasonic.min_range_m);
    sink.setFaults(faults.get(), fault_sink.get());
  }
  if (o.estimator == "road") sink.setRoadLog(&*scene.road(), &r.road_log);

  double duration = o.duration_s > 0 ? o.duration_s : o.scenario.duration_s;
  if (o.scenario.kind == "replay") {
    ReplayPlant plant;
    plant.spline = std::move(replay_spline);
    plant.sim = std::make_unique<sim::ReplaySimulator>(
        *plant.spline, sc.sensors, o.seed,
        [&scene](const Vec3& from, const Vec3& dir, double max_m) {
          const auto hit = scene.intersect(from, dir, max_m);
          return hit ? hit->range_m : -1.0;
        });
    duration = std::min(duration, toSeconds(plant.sim->durationNs()));
    runLoop(o, plant, sink, writer.get(), duration, &r);
  } else {
    control::FlightControllerConfig controller = o.controller;
    // The position loop runs at the rate of its feedback: the downward camera's 15 Hz (§6.1.5).
    if (downward) controller.position_rate_hz = sc.sensors.down_camera.rate_hz;
    ClosedLoopPlant plant(sc, controller);
    if (o.scenario.road_following.enabled) {
      plant.plan = &o.scenario.road_following;
      plant.road = std::make_unique<control::RoadFlightController>(
          control::RoadLawParams::loadFile(o.scenario.road_following.controller_file), sc.vehicle);
    }
    runLoop(o, plant, sink, writer.get(), duration, &r);
    if (o.scenario.road_following.enabled) {
      r.road_stats = roadStats(o.scenario.road_following, plant.engaged_at_s, *scene.road(),
                               sc.sensors.down_camera, r);
    }
  }
  if (writer) writer->close();
  r.camera_frames = sink.frames();
  r.update_ms = stack.updateMs();
  r.frontend_ms = stack.frontendMs();
  r.gyro_prior_frames = stack.gyroPriorFrames();
  r.backend_stage_ms = stack.backendStageMs();
  r.mean_features = sink.meanFeatures();
  r.nonfinite_withheld = sink.nonfiniteWithheld();
  r.attitude_freezes = sink.attitudeFreezes();
  if (faults) r.fault_intervals = faults->intervals();
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return r;
}

double defaultLatencyS(const sim::Scenario& scenario, const std::string& estimator) {
  return 1.0 / (estimatorUsesDownward(estimator) ? scenario.sensors.down_camera.rate_hz
                                                 : scenario.sensors.camera.rate_hz);
}

std::vector<control::FlightSample> estimateFlightSamples(const std::vector<EstimatePair>& pairs,
                                                         const sim::Scenario& scenario) {
  std::vector<control::FlightSample> out;
  for (const EstimatePair& p : pairs) {
    if (p.estimate.status == StateEstimate::Status::kNotInitialised) continue;
    control::FlightSample fs;
    fs.t_ns = p.truth.t_ns;
    fs.p_W_m = p.estimate.T_W_B.translation();
    fs.rpy_rad = rollPitchYawFromRotation(p.estimate.T_W_B.rotationMatrix());
    const sim::ScenarioSetpoint& sp = scenario.setpointAt(toSeconds(p.truth.t_ns));
    fs.setpoint.p_W_m = sp.p_W_m;
    fs.setpoint.yaw_rad = sp.yaw_rad;
    out.push_back(fs);
  }
  return out;
}

}  // namespace quadvio::apps
