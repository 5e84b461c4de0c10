#include "closed_loop.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "dataset_runner.hpp"
#include "estimator_stack.hpp"
#include "quadvio/calib/rig_io.hpp"
#include "quadvio/core/asl_writer.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/sim/faults.hpp"
#include "quadvio/sim/feature_camera.hpp"
#include "quadvio/sim/renderer.hpp"
#include "quadvio/sim/replay.hpp"

namespace quadvio::apps {

namespace {

// Routes the simulator's measurements: attitude to the controller, truth-derived estimates
// (delayed by the latency) at the vision rate, everything to the dataset writer if any.
class LoopSink : public sim::SensorSink {
 public:
  LoopSink(const ClosedLoopOptions& o, AslWriter* writer, sim::FeatureCamera* features,
           const sim::StereoRenderer* renderer, EstimatorStack* stack,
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
    collect();
  }
  void onAttitude(const AttitudeSample& s) override {
    stack_->addAttitude(s);
    collect();
    attitude_.t_ns = s.t_ns;
    attitude_.q_W_B = s.q_W_B;
    attitude_.omega_B_rad_s = s.omega_B_rad_s;
    have_attitude_ = true;
  }
  void onRange(const RangeSample& r) override {
    if (writer_) writer_->writeRange(r);
    if (r.valid) ranges_.push_back(r);
    stack_->addRange(r);
    collect();
  }
  void onCameraTrigger(const sim::TrueState& s) override {
    ++frames_;
    if (stack_->usesDownward()) {
      // The estimator flies on the downward camera: the stereo pair is only recorded.
      if (writer_ && renderer_) writer_->writeStereo(renderer_->render(s.t_ns, s.T_W_B));
      return;
    }
    // The exact state at the exposure: what "truth" delivers, and the reference for the others.
    StateEstimate truth;
    truth.t_ns = s.t_ns;
    truth.T_W_B = s.T_W_B;
    truth.v_W_m_s = s.v_W_m_s;
    truth.omega_B_rad_s = s.omega_B_rad_s;
    truth.status = StateEstimate::Status::kTracking;
    if (features_) {
      FrameTracks tracks = features_->observe(s);
      if (faults_) tracks = faults_->tracks(tracks);
      feature_sum_ += static_cast<double>(tracks.features.size());
      stack_->addTracks(tracks, truth);
    } else if (renderer_ && (writer_ || stack_->name() != "truth")) {
      StereoFrame f = renderer_->render(s.t_ns, s.T_W_B);
      if (faults_) f = faults_->images(f);
      if (writer_) writer_->writeStereo(f);
      if (stack_->name() != "truth") {
        stack_->addImages(f, truth);
      } else {
        stack_->addTracks(FrameTracks{s.t_ns, {}}, truth);
      }
    } else {
      // No camera data needed (truth, nothing saved): the images would be rendered for nobody.
      stack_->addTracks(FrameTracks{s.t_ns, {}}, truth);
    }
    collect();
  }
  // The downward camera (§5.4): recorded, and given to the estimators that use it (chapter 6).
  void onDownCameraTrigger(const sim::TrueState& s) override {
    if (!down_ || (!writer_ && !stack_->usesDownward())) return;
    DownwardFrame f;
    f.t_ns = s.t_ns;
    f.gray = down_->render(s.T_W_B * T_B_down_);
    if (writer_) writer_->writeCamera("cam2", s.t_ns, f.gray);
    if (!stack_->usesDownward()) return;
    StateEstimate truth;
    truth.t_ns = s.t_ns;
    truth.T_W_B = s.T_W_B;
    truth.v_W_m_s = s.v_W_m_s;
    truth.omega_B_rad_s = s.omega_B_rad_s;
    truth.status = StateEstimate::Status::kTracking;
    stack_->addDownward(f, truth);
    collect();
  }

  // Estimates the stack has finished reach the controller `latency` after their frame.
  void collect() {
    for (FrameEstimate& f : stack_->takeReady()) {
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
  bool haveAttitude() const { return have_attitude_; }
  int frames() const { return frames_; }
  double meanFeatures() const { return frames_ ? feature_sum_ / frames_ : 0.0; }
  const control::AttitudeState& attitude() const { return attitude_; }

 private:
  const ClosedLoopOptions& o_;
  AslWriter* writer_;
  sim::FeatureCamera* features_;
  const sim::StereoRenderer* renderer_;
  EstimatorStack* stack_;
  std::vector<EstimatePair>* pairs_;
  const sim::Renderer* down_;
  SE3 T_B_down_;
  int frames_ = 0;
  double feature_sum_ = 0.0;
  control::AttitudeState attitude_;
  bool have_attitude_ = false;
  std::deque<std::pair<Timestamp, StateEstimate>> pending_;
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
  void step(LoopSink& sink, const control::PositionSetpoint& sp, std::vector<StampedPose>* log) {
    if (sink.haveAttitude()) {
      const StateEstimate& est = sink.estimateAt(sim.now(), log);
      cmd = controller.update(sim.now(), est, sink.attitude(), sp).rotor_speed_rad_s;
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
}

}  // namespace

std::string visionStatusName(VisionStatus s) {
  switch (s) {
    case VisionStatus::kOk:
      return "ok";
    case VisionStatus::kDegraded:
      return "degraded";
    case VisionStatus::kPredicted:
      return "predicted";
    default:
      return "lost";
  }
}

std::string frontendConfigPath(const std::string& config_dir, const std::string& frontend_config,
                               const std::string& camera_mode) {
  if (!frontend_config.empty()) return frontend_config;
  // Features carry the sensor file's pixel noise (0.5 px), rendered images KLT's ~0.05 px: each
  // mode has its own file (docs/frontend.md, "Settings per input").
  const std::string file = camera_mode == "images" ? "book_376x240.yaml" : "sim_features.yaml";
  return config_dir + "/frontend/" + file;
}

frontend::FrontendOptions frontendOptionsFor(const ClosedLoopOptions& o,
                                             const std::string& camera_mode) {
  return frontend::FrontendOptions::loadFile(
      frontendConfigPath(o.config_dir, o.frontend_config, camera_mode));
}

ClosedLoopResult runClosedLoop(const ClosedLoopOptions& o) {
  const bool downward = estimatorUsesDownward(o.estimator);
  if (o.camera_mode == "none" && o.estimator != "truth" && !downward) {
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
  if (o.camera_mode == "features") {
    sim::FeatureCameraOptions fo;
    fo.pixel_noise_px = sc.sensors.camera.pixel_noise_px;
    features = std::make_unique<sim::FeatureCamera>(scene, rig, fo,
                                                    sim::sensorSeed(o.seed, "cam_features"));
  } else if (o.camera_mode == "images") {
    renderer =
        std::make_unique<sim::StereoRenderer>(scene, rig, sim::RenderOptions{}, o.render_threads);
  } else if (o.camera_mode != "none") {
    throw Error("camera mode '" + o.camera_mode + "': expected features, images or none");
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
  if (downward) {
    if (!scene.landingPad()) {
      throw Error("estimator '" + o.estimator + "' needs a landing pad: scenario '" +
                  o.scenario.name + "' has scene.landing_pad.enabled false");
    }
    down_setup =
        DownwardSetup{sc.sensors.down_camera.camera, sc.sensors.down_camera.T_B_C,
                      scene.landingPad()->T_W_pad, o.config_dir + "/frontend/down_camera.yaml"};
  }
  EstimatorStack stack(o.estimator, rig, T_W_B0, o.config_dir, frontendOptionsFor(o, o.camera_mode),
                       down_setup);
  ClosedLoopResult r;
  LoopSink sink(o, writer.get(), features.get(), renderer.get(), &stack, &r.estimate_vs_truth,
                down.get(), sc.sensors.down_camera.T_B_C);
  std::unique_ptr<sim::FaultInjector> faults;
  std::unique_ptr<sim::FaultSink> fault_sink;
  if (!o.scenario.faults.empty()) {
    faults = std::make_unique<sim::FaultInjector>(o.scenario.faults, o.seed, sc.sensors.imu);
    fault_sink =
        std::make_unique<sim::FaultSink>(faults.get(), &sink, sc.sensors.ultrasonic.min_range_m);
    sink.setFaults(faults.get(), fault_sink.get());
  }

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
    runLoop(o, plant, sink, writer.get(), duration, &r);
  }
  if (writer) writer->close();
  r.camera_frames = sink.frames();
  r.update_ms = stack.updateMs();
  r.frontend_ms = stack.frontendMs();
  r.backend_stage_ms = stack.backendStageMs();
  r.mean_features = sink.meanFeatures();
  r.nonfinite_withheld = sink.nonfiniteWithheld();
  if (faults) r.fault_intervals = faults->intervals();
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return r;
}

void writeRunOutputs(const std::string& dir, const ClosedLoopResult& r) {
  std::filesystem::create_directories(dir);
  std::vector<StampedPose> gt;
  for (const auto& g : r.ground_truth) gt.push_back({g.t_ns, g.T_W_B});
  writeTum(dir + "/groundtruth.tum", gt);
  if (!r.estimate.empty()) writeTum(dir + "/estimate.tum", r.estimate);
  // EuRoC's 17-column ground-truth layout (timestamp [ns], p, q w x y z, v, b_g, b_a), so that
  // `quadvio eval --gt groundtruth.csv` and the tools of the field read it as EuRoC ground truth.
  std::ofstream csv(dir + "/groundtruth.csv");
  csv << "#timestamp [ns],p_x [m],p_y [m],p_z [m],q_w,q_x,q_y,q_z,v_x [m s^-1],v_y [m s^-1],"
         "v_z [m s^-1],b_w_x [rad s^-1],b_w_y [rad s^-1],b_w_z [rad s^-1],b_a_x [m s^-2],"
         "b_a_y [m s^-2],b_a_z [m s^-2]\n";
  csv.precision(17);
  for (const auto& g : r.ground_truth) {
    const Vec3& p = g.T_W_B.translation();
    const Quat& q = g.T_W_B.quaternion();
    csv << g.t_ns;
    for (double v :
         {p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z(), g.v_W_m_s.x(), g.v_W_m_s.y(),
          g.v_W_m_s.z(), g.bias_gyro_rad_s.x(), g.bias_gyro_rad_s.y(), g.bias_gyro_rad_s.z(),
          g.bias_accel_m_s2.x(), g.bias_accel_m_s2.y(), g.bias_accel_m_s2.z()})
      csv << "," << v;
    csv << "\n";
  }
  if (!csv) throw Error(dir + "/groundtruth.csv: write failed");
  // Per camera frame: what the estimator said, what was true and what the VO measured.
  std::ofstream fr(dir + "/frames.csv");
  fr << "t_s,status,p_x_m,p_y_m,p_z_m,v_x_m_s,v_y_m_s,v_z_m_s,true_p_x_m,true_p_y_m,true_p_z_m,"
        "true_v_x_m_s,true_v_y_m_s,true_v_z_m_s,vo_status,vo_p_x_m,vo_p_y_m,vo_p_z_m,"
        "roll_deg,pitch_deg,yaw_deg,true_roll_deg,true_pitch_deg,true_yaw_deg,vo_roll_deg,"
        "vo_pitch_deg,vo_yaw_deg,ultrasonic_z_m,pad_status\n";
  fr.precision(9);
  // Euler angles (roll, pitch, yaw of R = Rz Ry Rx) in degrees: Fig. 7.9 compares the VO's with
  // the IMU's (the book filters' estimate carries the attitude sensor's).
  const auto rpyDeg = [](const SE3& T) {
    return Vec3(rollPitchYawFromRotation(T.rotationMatrix()) * 180.0 / M_PI);
  };
  for (const EstimatePair& p : r.estimate_vs_truth) {
    fr << toSeconds(p.truth.t_ns) << "," << toString(p.estimate.status);
    const Vec3 pe = p.estimate.T_W_B.translation(), pt = p.truth.T_W_B.translation();
    for (const Vec3* v : {&pe, &p.estimate.v_W_m_s, &pt, &p.truth.v_W_m_s})
      fr << "," << v->x() << "," << v->y() << "," << v->z();
    if (p.vo) {
      const Vec3 pv = p.vo->T_W_B.translation();
      fr << ","
         << (p.vo->status == VoMeasurement::Status::kOk         ? "ok"
             : p.vo->status == VoMeasurement::Status::kDegraded ? "degraded"
                                                                : "lost")
         << "," << pv.x() << "," << pv.y() << "," << pv.z();
    } else {
      fr << ",none,,,";
    }
    const Vec3 re = rpyDeg(p.estimate.T_W_B), rt = rpyDeg(p.truth.T_W_B);
    fr << "," << re.x() << "," << re.y() << "," << re.z() << "," << rt.x() << "," << rt.y() << ","
       << rt.z();
    if (p.vo) {
      const Vec3 rv = rpyDeg(p.vo->T_W_B);
      fr << "," << rv.x() << "," << rv.y() << "," << rv.z();
    } else {
      fr << ",,,";
    }
    fr << ",";
    if (p.ultrasonic_z_m) fr << *p.ultrasonic_z_m;
    fr << ",";
    if (p.pad_status) fr << visionStatusName(*p.pad_status);
    fr << "\n";
  }
  if (!fr) throw Error(dir + "/frames.csv: write failed");
  nlohmann::ordered_json j;
  j["sim_s"] = r.sim_s;
  j["wall_s"] = r.wall_s;
  j["realtime_factor"] = r.wall_s > 0 ? r.sim_s / r.wall_s : 0.0;
  j["camera_frames"] = r.camera_frames;
  j["mean_features"] = r.mean_features;
  j["crashed"] = r.crashed;
  j["nonfinite_withheld"] = r.nonfinite_withheld;
  // Health (issue 18): frames per status, and the first frame of each status change with its
  // reason (at most 50).
  {
    nlohmann::ordered_json counts, changes = nlohmann::json::array();
    for (const char* k : {"not_initialised", "tracking", "degraded", "lost", "reinitialising"})
      counts[k] = 0;
    std::string last;
    for (const EstimatePair& p : r.estimate_vs_truth) {
      const std::string st = toString(p.estimate.status);
      counts[st] = counts[st].get<int>() + 1;
      const std::string key = st + ":" + p.estimate.status_reason.substr(0, 20);
      if (key != last && changes.size() < 50) {
        changes.push_back({{"t_s", toSeconds(p.truth.t_ns)},
                           {"status", st},
                           {"reason", p.estimate.status_reason}});
      }
      last = key;
    }
    j["status_frames"] = counts;
    j["status_changes"] = changes;
  }
  if (r.crashed) j["crashed_at_s"] = r.crashed_at_s;
  // Estimator timing: the update's wall time per frame, and the sliding window's own parts
  // (thread CPU time per update), median and 99th percentile.
  const auto [upd_med, upd_p99] = medianAndP99(r.update_ms);
  j["update_ms"] = {{"median", upd_med}, {"p99", upd_p99}};
  if (!r.backend_stage_ms.empty()) {
    nlohmann::ordered_json stages;
    for (const char* k : {"build", "solve", "covariance", "marginalisation", "update"}) {
      const auto it = r.backend_stage_ms.find(k);
      if (it == r.backend_stage_ms.end()) continue;
      const auto [med, p99] = medianAndP99(it->second);
      stages[k] = {{"median", med}, {"p99", p99}};
    }
    j["backend_stage_ms"] = stages;
  }
  std::ofstream f(dir + "/stats.json");
  f << j.dump(2) << "\n";
  if (!f) throw Error(dir + "/stats.json: write failed");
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
