#include "dataset_runner.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

#include "evaluation.hpp"
#include "pipeline.hpp"
#include "quadvio/backend/estimator.hpp"
#include "quadvio/backend/filters/book_filters.hpp"
#include "quadvio/backend/sliding_window.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/core/imu_rotation.hpp"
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

namespace {

// Calls on_imu / on_range for every sample up to frame time t, in time order (IMU first on
// ties), then for the IMU samples after t that the estimator holds back before it processes the
// frame (with the ranges between). The cursors advance; the same cursors give the same samples.
template <class OnImu, class OnRange>
void advanceSamples(const std::vector<ImuSample>& imu, const std::vector<RangeSample>& ranges,
                    Timestamp t, int hold_back, size_t* next_imu, size_t* next_range, OnImu on_imu,
                    OnRange on_range) {
  int after_frame = 0;
  while (*next_imu < imu.size() || *next_range < ranges.size()) {
    const bool imu_next =
        *next_imu < imu.size() &&
        (*next_range >= ranges.size() || imu[*next_imu].t_ns <= ranges[*next_range].t_ns);
    const Timestamp ts = imu_next ? imu[*next_imu].t_ns : ranges[*next_range].t_ns;
    if (ts > t) {
      if (after_frame >= hold_back || *next_imu >= imu.size()) break;
      if (imu_next) ++after_frame;
    }
    if (imu_next) {
      on_imu(imu[(*next_imu)++]);
    } else {
      on_range(ranges[(*next_range)++]);
    }
  }
}

// One stereo pair on its way through the stages: read (levelling, decode), track (frontend),
// estimate (the estimator, in the caller's thread).
struct FrameWork {
  enum class Kind { kProcessed, kWaitingForImu, kUnreadable, kDropped };
  size_t index = 0;
  Kind kind = Kind::kProcessed;
  std::string unreadable_reason;
  StereoFrame frame;
  double decode_ms = 0.0;
  double frontend_ms = 0.0;
  frontend::FrontendOutput out;
  /// Set on the first frame that starts the frontend: the gravity used to level the VO world.
  std::optional<Vec3> gravity_accel_B_m_s2;
  bool starts_frontend = false;
  SE3 T_W_B0;
};

// Stage 1: waits for enough IMU samples to level the VO world with gravity, then decodes.
class FrameReader {
 public:
  FrameReader(const AslDataset& ds, const DatasetRunOptions& o, int hold_back)
      : ds_(ds), o_(o), hold_back_(hold_back) {}

  /// A frame --realtime drops: its samples are passed, nothing else.
  void skip(size_t i) {
    advanceSamples(
        ds_.imu(), ds_.ranges(), ds_.stereoPairs()[i].t_ns, hold_back_, &next_imu_, &next_range_,
        [](const ImuSample&) {}, [](const RangeSample&) {});
  }

  FrameWork read(size_t i) {
    FrameWork w;
    w.index = i;
    const Timestamp t = ds_.stereoPairs()[i].t_ns;
    const auto& imu = ds_.imu();
    advanceSamples(
        imu, ds_.ranges(), t, hold_back_, &next_imu_, &next_range_, [](const ImuSample&) {},
        [](const RangeSample&) {});
    if (!started_) {
      // Level the VO world with gravity: mean specific force of the last samples before t.
      Vec3 sum = Vec3::Zero();
      int n = 0;
      for (size_t k = next_imu_; k-- > 0;) {
        if (imu[k].t_ns < t - fromSeconds(o_.gravity_window_s)) break;
        sum += imu[k].accel_m_s2;
        ++n;
      }
      if (imu.empty()) {
        spdlog::warn("{}: no IMU samples: the VO world is the first body frame, not levelled",
                     ds_.root());
      } else if (n < o_.gravity_min_samples) {
        w.kind = FrameWork::Kind::kWaitingForImu;
        return w;
      } else {
        w.gravity_accel_B_m_s2 = sum / n;
        // The same samples at rest give the gyro's bias for the frontend's rotation prior
        // (EuRoC's, up to ~0.08 rad/s, would move a feature by ~2 px per 20 Hz frame).
        Vec3 rate = Vec3::Zero();
        for (size_t k = next_imu_ - static_cast<size_t>(n); k < next_imu_; ++k)
          rate += imu[k].gyro_rad_s;
        gyro_bias_rad_s_ = rate / n;
        // q_W_B maps the measured "up" (specific force at rest) onto +z_W; yaw is that of the
        // smallest such rotation.
        w.T_W_B0 = SE3(Quat::FromTwoVectors(*w.gravity_accel_B_m_s2, Vec3::UnitZ()), Vec3::Zero());
      }
      started_ = true;
      w.starts_frontend = true;
    }
    const Clock::time_point d0 = Clock::now();
    try {
      w.frame = ds_.loadStereoFrame(i, &png_reader_);
    } catch (const DatasetError& e) {
      w.kind = FrameWork::Kind::kUnreadable;
      w.unreadable_reason = e.what();
      return w;
    }
    w.decode_ms = msSince(d0);
    // The gyro's rotation since the previous frame the frontend got (its temporal search starts
    // there); the frames before it were skipped or did not decode.
    if (last_tracked_t_ns_)
      w.frame.q_Bprev_B = gyroRotationBetween(ds_.imu(), *last_tracked_t_ns_, t, gyro_bias_rad_s_);
    last_tracked_t_ns_ = t;
    return w;
  }

 private:
  const AslDataset& ds_;
  const DatasetRunOptions& o_;
  int hold_back_;
  size_t next_imu_ = 0, next_range_ = 0;
  bool started_ = false;
  std::optional<Timestamp> last_tracked_t_ns_;
  Vec3 gyro_bias_rad_s_ = Vec3::Zero();
  PngGrayReader png_reader_;  // buffers reused from pair to pair
};

// Stage 2: the stereo frontend (and the book VO where the estimator uses it).
class FrameTracker {
 public:
  FrameTracker(const calib::StereoRig& rig, const DatasetRunOptions& o, bool with_vo)
      : rig_(rig), o_(o), with_vo_(with_vo) {}

  void track(FrameWork* w) {
    if (w->kind != FrameWork::Kind::kProcessed) return;
    if (w->starts_frontend)
      fe_ = std::make_unique<frontend::StereoFrontend>(rig_, o_.frontend, w->T_W_B0);
    const Clock::time_point f0 = Clock::now();
    w->out = fe_->process(w->frame, with_vo_);
    w->frontend_ms = msSince(f0);
    w->frame = StereoFrame{};  // the images are not needed further down
  }

 private:
  const calib::StereoRig& rig_;
  const DatasetRunOptions& o_;
  bool with_vo_;
  std::unique_ptr<frontend::StereoFrontend> fe_;
};

}  // namespace

DatasetRunResult runDataset(const AslDataset& ds, const calib::StereoRig& rig,
                            const DatasetRunOptions& o) {
  const auto& pairs = ds.stereoPairs();
  if (!ds.hasCam0() || !ds.hasCam1()) {
    throw Error(ds.root() + ": no " + std::string(ds.hasCam0() ? "cam1" : "cam0") +
                " folder: quadvio run needs a stereo pair (cam0 and cam1)");
  }
  if (pairs.empty()) throw Error(ds.root() + ": no stereo pairs to run on");
  if (o.threads < 1 || o.threads > 3) {
    throw Error("threads " + std::to_string(o.threads) + ": expected 1, 2 or 3");
  }
  if (o.realtime && o.threads != 1) {
    throw Error("--realtime paces and drops frames in one thread: it needs --threads 1");
  }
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
  std::string last_init_kind;

  const Clock::time_point wall0 = Clock::now();
  const Timestamp t_first = pairs.front().t_ns;
  const auto* window = dynamic_cast<const backend::SlidingWindowEstimator*>(est.get());
  const int hold_back = est->imuHoldBackSamples();
  FrameReader reader(ds, o, hold_back);
  FrameTracker tracker(rig, o, with_vo);

  // Stage 3, in this thread and in frame order: the samples up to the frame, then its tracks.
  auto estimate = [&](FrameWork& w) {
    const size_t i = w.index;
    const Timestamp t = pairs[i].t_ns;
    const Clock::time_point b0 = Clock::now();
    advanceSamples(
        imu, ranges, t, hold_back, &next_imu, &next_range,
        [&](const ImuSample& s) {
          last_gyro = s.gyro_rad_s;
          est->addImu(s);
        },
        [&](const RangeSample& s) { est->addRange(s); });
    double backend_ms = msSince(b0);
    const auto progress = [&] {
      if (o.progress) o.progress(i + 1, pairs.size(), toSeconds(t - t_first));
    };
    switch (w.kind) {
      case FrameWork::Kind::kDropped:
        ++r.frames_dropped;
        progress();
        return;
      case FrameWork::Kind::kWaitingForImu:
        ++r.frames_waiting_for_imu;
        progress();
        return;
      case FrameWork::Kind::kUnreadable:
        ++r.frames_unreadable;
        spdlog::warn("skipping frame {}: {}", formatSeconds(t), w.unreadable_reason);
        progress();
        return;
      case FrameWork::Kind::kProcessed:
        break;
    }
    if (w.gravity_accel_B_m_s2) {
      r.gravity_accel_B_m_s2 = *w.gravity_accel_B_m_s2;
      r.gravity_aligned = true;
      r.T_W_B0 = w.T_W_B0;
    }
    r.decode_ms.push_back(w.decode_ms);
    r.frontend_ms.push_back(w.frontend_ms);
    const frontend::FrontendOutput& out = w.out;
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
    if (window != nullptr) {
      // Say why initialisation has not happened yet, each new kind of reason once (kinds differ
      // in their words, not their numbers).
      const std::string& why = window->lastInitialisationFailure();
      const auto kind = [](const std::string& m) {
        std::string k;
        for (char c : m) {
          if (!std::isdigit(static_cast<unsigned char>(c)) && c != '.') k += c;
        }
        return k;
      };
      if (window->initialised()) {
        const auto& st = window->stats();
        r.backend_stage_ms["build"].push_back(st.build_ms);
        r.backend_stage_ms["solve"].push_back(st.solve_ms);
        r.backend_stage_ms["covariance"].push_back(st.covariance_ms);
        r.backend_stage_ms["marginalisation"].push_back(st.marginalisation_ms);
        r.backend_stage_ms["update"].push_back(st.update_ms);
      }
      if (!window->initialised() && !why.empty() && kind(why) != last_init_kind) {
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
    progress();
  };

  if (o.threads == 1) {
    for (size_t i = 0; i < pairs.size(); ++i) {
      if (o.realtime) {
        // Frame i arrives at wall0 + (t - t_first); a newer frame already there means this one
        // is stale: drop it. Ahead of the clock: wait.
        const auto arrival = [&](size_t k) {
          return wall0 + std::chrono::nanoseconds(static_cast<std::int64_t>(
                             static_cast<double>(pairs[k].t_ns - t_first) / o.realtime_speed));
        };
        if (i + 1 < pairs.size() && Clock::now() >= arrival(i + 1)) {
          FrameWork dropped;
          dropped.index = i;
          dropped.kind = FrameWork::Kind::kDropped;
          reader.skip(i);
          estimate(dropped);
          continue;
        }
        std::this_thread::sleep_until(arrival(i));
      }
      FrameWork w = reader.read(i);
      tracker.track(&w);
      estimate(w);
    }
  } else {
    // A pipeline of the three stages, each handling the frames in order, so the output is the
    // same for every thread count.
    constexpr size_t kQueued = 4;  // frames in flight between two stages
    BoundedQueue<FrameWork> to_tracker(kQueued), to_estimator(kQueued);
    FirstError error;
    std::vector<std::thread> threads;
    const auto stage = [&](auto body, std::initializer_list<BoundedQueue<FrameWork>*> closes) {
      return std::thread(
          [&error, body, closes_list = std::vector<BoundedQueue<FrameWork>*>(closes)] {
            try {
              body();
            } catch (...) {
              error.set(std::current_exception());
            }
            for (auto* q : closes_list) q->close();
          });
    };
    // The tracker (the costliest stage) has a thread of its own; with 2 threads this one reads
    // the frames ahead and estimates, with 3 a third thread reads.
    threads.push_back(stage(
        [&] {
          while (auto w = to_tracker.pop()) {
            tracker.track(&*w);
            if (!to_estimator.push(std::move(*w))) return;
          }
        },
        {&to_tracker, &to_estimator}));
    if (o.threads == 3) {
      threads.push_back(stage(
          [&] {
            for (size_t i = 0; i < pairs.size(); ++i) {
              if (!to_tracker.push(reader.read(i))) return;
            }
          },
          {&to_tracker}));
    }
    try {
      if (o.threads == 2) {
        // Read ahead at most kQueued frames, so neither queue ever blocks this thread's push.
        size_t next_read = 0, in_flight = 0;
        for (;;) {
          while (next_read < pairs.size() && in_flight < kQueued) {
            if (!to_tracker.push(reader.read(next_read++))) break;
            ++in_flight;
          }
          if (next_read == pairs.size()) to_tracker.close();
          auto w = to_estimator.pop();
          if (!w) break;
          --in_flight;
          estimate(*w);
        }
      } else {
        while (auto w = to_estimator.pop()) estimate(*w);
      }
    } catch (...) {
      error.set(std::current_exception());
    }
    to_tracker.close();
    to_estimator.close();
    for (auto& th : threads) th.join();
    error.rethrowIfSet();
  }
  r.wall_s = std::chrono::duration<double>(Clock::now() - wall0).count();
  return r;
}

}  // namespace quadvio::apps
