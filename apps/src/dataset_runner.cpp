#include "dataset_runner.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

#include "evaluation.hpp"
#include "quadvio/backend/estimator.hpp"
#include "quadvio/backend/filters/book_filters.hpp"
#include "quadvio/backend/sliding_window.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/frontend/stereo_vo.hpp"

namespace quadvio::apps {

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// `vo`: the book VO's pose as the estimate (status ok -> tracking, degraded, lost).
class VoEstimator : public backend::Estimator {
 public:
  std::string name() const override { return "vo"; }
  void addImu(const ImuSample& s) override { omega_B_rad_s_ = s.gyro_rad_s; }
  void addRange(const RangeSample&) override {}
  void addAttitude(const AttitudeSample&) override {}
  void addTracks(const FrameTracks&) override {}
  void addVo(const VoMeasurement& vo) override { vo_ = vo; }
  StateEstimate estimate() const override {
    StateEstimate e;
    e.omega_B_rad_s = omega_B_rad_s_;
    if (!vo_) return e;
    e.t_ns = vo_->t_ns;
    e.T_W_B = vo_->T_W_B;
    switch (vo_->status) {
      case VoMeasurement::Status::kOk:
        e.status = StateEstimate::Status::kTracking;
        break;
      case VoMeasurement::Status::kDegraded:
        e.status = StateEstimate::Status::kDegraded;
        break;
      case VoMeasurement::Status::kLost:
        e.status = StateEstimate::Status::kLost;
        break;
    }
    return e;
  }

 private:
  std::optional<VoMeasurement> vo_;
  Vec3 omega_B_rad_s_ = Vec3::Zero();
};

bool isBookFilter(const std::string& name) {
  const auto names = backend::bookFilterVariantNames();
  return std::find(names.begin(), names.end(), name) != names.end();
}

std::unique_ptr<backend::Estimator> makeEstimator(const DatasetRunOptions& o, const AslDataset& ds,
                                                  const calib::StereoRig& rig) {
  if (o.estimator == "vo") return std::make_unique<VoEstimator>();
  const auto names = runEstimatorNames();
  if (std::find(names.begin(), names.end(), o.estimator) == names.end()) {
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    throw Error("estimator '" + o.estimator + "': expected one of " + list);
  }
  if (o.estimator_config.empty()) {
    throw Error("estimator '" + o.estimator + "' needs its configuration file (--config)");
  }
  if (o.estimator == "sliding_window" || o.estimator == "full_batch") {
    backend::SlidingWindowOptions swo = backend::loadSlidingWindowOptions(o.estimator_config);
    if (o.estimator == "full_batch" && !swo.window.full_batch) {
      throw Error(o.estimator_config + ": estimator 'full_batch' needs window.full_batch: true");
    }
    if (const auto& imu = ds.imuCalibration()) {
      // The recording's own IMU noise densities (imu0/sensor.yaml) replace the file's.
      swo.imu.noise = imu->noise;
      spdlog::info("sliding_window: IMU noise from {}/imu0/sensor.yaml", ds.root());
    }
    swo.solver.covariance = o.covariance;
    return std::make_unique<backend::SlidingWindowEstimator>(swo, rig);
  }
  return backend::makeBookFilter(o.estimator, ConfigNode::loadFile(o.estimator_config));
}

}  // namespace

std::vector<std::string> runEstimatorNames() {
  // The sliding window (the default) first, then the book's filters and the bare VO.
  std::vector<std::string> names = {"sliding_window", "full_batch"};
  for (const auto& n : backend::bookFilterVariantNames()) names.push_back(n);
  names.push_back("vo");
  return names;
}

std::string defaultRunEstimator() {
  return runEstimatorNames().front();
}

DatasetRunResult runDataset(const AslDataset& ds, const calib::StereoRig& rig,
                            const DatasetRunOptions& o) {
  const auto& pairs = ds.stereoPairs();
  if (!ds.hasCam0() || !ds.hasCam1()) {
    throw Error(ds.root() + ": no " + std::string(ds.hasCam0() ? "cam1" : "cam0") +
                " folder: quadvio run needs a stereo pair (cam0 and cam1)");
  }
  if (pairs.empty()) throw Error(ds.root() + ": no stereo pairs to run on");
  std::unique_ptr<backend::Estimator> est = makeEstimator(o, ds, rig);
  const bool feed_attitude = isBookFilter(o.estimator);
  // The book VO runs only for the estimators that consume it (its time is wall time of the run,
  // issue 9's realtime factor); the sliding window uses the raw tracks.
  const bool with_vo = est->usesVo();

  DatasetRunResult r;
  r.estimator = o.estimator;
  r.frames_total = static_cast<int>(pairs.size());
  r.recording_s = toSeconds(pairs.back().t_ns - pairs.front().t_ns);
  for (const StateEstimate::Status s : kAllStatuses) r.status_counts[toString(s)] = 0;

  const auto& imu = ds.imu();
  const auto& ranges = ds.ranges();
  size_t next_imu = 0, next_range = 0;
  Vec3 last_gyro = Vec3::Zero();
  std::unique_ptr<frontend::StereoFrontend> fe;
  std::string last_init_kind;

  const Clock::time_point wall0 = Clock::now();
  const Timestamp t_first = pairs.front().t_ns;
  PngGrayReader png_reader;  // buffers reused from pair to pair
  const auto* window = dynamic_cast<const backend::SlidingWindowEstimator*>(est.get());
  const int hold_back = est->imuHoldBackSamples();
  for (size_t i = 0; i < pairs.size(); ++i) {
    const Timestamp t = pairs[i].t_ns;
    // Every sample up to this frame, in time order (IMU first on ties), and the IMU samples after
    // it that the estimator holds back before it processes the frame (with the ranges between).
    const Clock::time_point b0 = Clock::now();
    int after_frame = 0;
    while (next_imu < imu.size() || next_range < ranges.size()) {
      const bool imu_next =
          next_imu < imu.size() &&
          (next_range >= ranges.size() || imu[next_imu].t_ns <= ranges[next_range].t_ns);
      const Timestamp ts = imu_next ? imu[next_imu].t_ns : ranges[next_range].t_ns;
      if (ts > t) {
        if (after_frame >= hold_back || next_imu >= imu.size()) break;
        if (imu_next) ++after_frame;
      }
      if (imu_next) {
        last_gyro = imu[next_imu].gyro_rad_s;
        est->addImu(imu[next_imu++]);
      } else {
        est->addRange(ranges[next_range++]);
      }
    }
    double backend_ms = msSince(b0);

    if (o.realtime) {
      // Frame i arrives at wall0 + (t - t_first); a newer frame already there means this one is
      // stale: drop it. Ahead of the clock: wait.
      const auto arrival = [&](size_t k) {
        return wall0 + std::chrono::nanoseconds(static_cast<std::int64_t>(
                           static_cast<double>(pairs[k].t_ns - t_first) / o.realtime_speed));
      };
      if (i + 1 < pairs.size() && Clock::now() >= arrival(i + 1)) {
        ++r.frames_dropped;
        if (o.progress) o.progress(i + 1, pairs.size(), toSeconds(t - t_first));
        continue;
      }
      std::this_thread::sleep_until(arrival(i));
    }

    if (!fe) {
      // Level the VO world with gravity: mean specific force of the last samples before t.
      Vec3 sum = Vec3::Zero();
      int n = 0;
      for (size_t k = next_imu; k-- > 0;) {
        if (imu[k].t_ns < t - fromSeconds(o.gravity_window_s)) break;
        sum += imu[k].accel_m_s2;
        ++n;
      }
      if (imu.empty()) {
        spdlog::warn("{}: no IMU samples: the VO world is the first body frame, not levelled",
                     ds.root());
      } else if (n < o.gravity_min_samples) {
        ++r.frames_waiting_for_imu;
        if (o.progress) o.progress(i + 1, pairs.size(), toSeconds(t - t_first));
        continue;
      } else {
        r.gravity_accel_B_m_s2 = sum / n;
        r.gravity_aligned = true;
        // q_W_B maps the measured "up" (specific force at rest) onto +z_W; yaw is that of the
        // smallest such rotation.
        r.T_W_B0 = SE3(Quat::FromTwoVectors(r.gravity_accel_B_m_s2, Vec3::UnitZ()), Vec3::Zero());
      }
      fe = std::make_unique<frontend::StereoFrontend>(rig, o.frontend, r.T_W_B0);
    }

    StereoFrame frame;
    const Clock::time_point d0 = Clock::now();
    try {
      frame = ds.loadStereoFrame(i, &png_reader);
    } catch (const DatasetError& e) {
      ++r.frames_unreadable;
      spdlog::warn("skipping frame {}: {}", formatSeconds(t), e.what());
      if (o.progress) o.progress(i + 1, pairs.size(), toSeconds(t - t_first));
      continue;
    }
    r.decode_ms.push_back(msSince(d0));
    const Clock::time_point f0 = Clock::now();
    const frontend::FrontendOutput out = fe->process(frame, with_vo);
    r.frontend_ms.push_back(msSince(f0));
    ++r.frames;
    if (with_vo) ++r.vo_status_counts[frontend::toString(out.vo.measurement.status)];

    const Clock::time_point b1 = Clock::now();
    const VoMeasurement& vo = out.vo.measurement;
    if (feed_attitude && vo.status != VoMeasurement::Status::kLost) {
      // The book's filters take attitude from an attitude sensor (§7.2); a recording has none, so
      // the VO's attitude (levelled with gravity at the start) stands in for it.
      AttitudeSample a;
      a.t_ns = t;
      a.q_W_B = vo.T_W_B.quaternion();
      a.omega_B_rad_s = last_gyro;
      est->addAttitude(a);
    }
    est->addTracks(out.tracks);
    if (with_vo) est->addVo(vo);
    StateEstimate e = est->estimate();
    // The window's output at the frame is the frame's own state (estimate() runs on through the
    // samples fed after it).
    if (window != nullptr && window->initialised()) e = window->frameEstimate();
    backend_ms += msSince(b1);
    r.backend_ms.push_back(backend_ms);
    ++r.status_counts[toString(e.status)];
    if (const auto* sw = dynamic_cast<const backend::SlidingWindowEstimator*>(est.get())) {
      // Say why initialisation has not happened yet, each new kind of reason once (kinds differ
      // in their words, not their numbers).
      const std::string& why = sw->lastInitialisationFailure();
      const auto kind = [](const std::string& m) {
        std::string k;
        for (char c : m) {
          if (!std::isdigit(static_cast<unsigned char>(c)) && c != '.') k += c;
        }
        return k;
      };
      if (sw->initialised()) {
        const auto& st = sw->stats();
        r.backend_stage_ms["build"].push_back(st.build_ms);
        r.backend_stage_ms["solve"].push_back(st.solve_ms);
        r.backend_stage_ms["covariance"].push_back(st.covariance_ms);
        r.backend_stage_ms["marginalisation"].push_back(st.marginalisation_ms);
        r.backend_stage_ms["update"].push_back(st.update_ms);
      }
      if (!sw->initialised() && !why.empty() && kind(why) != last_init_kind) {
        last_init_kind = kind(why);
        r.init_failures.push_back(formatSeconds(t) + " s: " + why);
        spdlog::info("{} s: not initialised yet: {}", formatSeconds(t), why);
      }
    }
    if (e.status != StateEstimate::Status::kNotInitialised) {
      if (!r.init_t_s) r.init_t_s = toSeconds(t - t_first);
      r.trajectory.push_back({t, e.T_W_B});
      if (o.covariance) r.covariances.push_back(e.covariance);
    }
    if (o.progress) o.progress(i + 1, pairs.size(), toSeconds(t - t_first));
  }
  r.wall_s = std::chrono::duration<double>(Clock::now() - wall0).count();
  return r;
}

}  // namespace quadvio::apps
