// Speed of one sliding-window update (one frame: IMU span, landmarks, solve, covariance, keyframe
// decision, marginalisation when the window is full) for 5/10/20 keyframes x 100/200/400
// landmarks, on simulated streams recorded beforehand (sim::ReplaySimulator + sim::FeatureCamera
// in sim::makeIndoorRoom, the book rig and sensors). The camera gives as many features per frame
// as the landmark count and the window keeps at most that many landmarks (max_landmarks). Every
// frame is made a keyframe, so each update in the loop marginalises (the worst case). Counters:
// landmarks and residuals in the problem, mean ms of the update's parts (wall clock).
//   build-sw2/bench/bench_sliding_window
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <variant>
#include <vector>

#include "quadvio/backend/sliding_window.hpp"
#include "quadvio/calib/rig_io.hpp"
#include "quadvio/sim/feature_camera.hpp"
#include "quadvio/sim/replay.hpp"
#include "quadvio/sim/scene.hpp"
#include "quadvio/sim/trajectory_spline.hpp"

#include "bench_main.hpp"

namespace {

using namespace quadvio;
using namespace quadvio::backend;

std::string sourcePath(const std::string& rel) {
  return std::string(QUADVIO_SOURCE_DIR) + "/" + rel;
}

using Event = std::variant<ImuSample, RangeSample, FrameTracks>;

class Recorder final : public sim::SensorSink {
 public:
  explicit Recorder(sim::FeatureCamera* cam) : cam_(cam) {}
  void onImu(const ImuSample& s) override { events.emplace_back(s); }
  void onRange(const RangeSample& s) override { events.emplace_back(s); }
  void onCameraTrigger(const sim::TrueState& t) override { events.emplace_back(cam_->observe(t)); }
  std::vector<Event> events;

 private:
  sim::FeatureCamera* cam_;
};

// A slow, smooth flight in the room, 40 s.
std::vector<Event> record(int max_features) {
  static const sim::Scene scene = sim::makeIndoorRoom(sim::SceneOptions{});
  const auto rig = calib::loadStereoRig(sourcePath("config/rigs/book_uEye_stereo.yaml"));
  const auto sensors = sim::loadSensorSuite(sourcePath("config/sensors/book.yaml"));
  std::vector<StampedPose> poses;
  for (double t = 0.0; t <= 40.0; t += 0.01) {
    const double u = std::min(1.0, t / 2.0);
    const Vec3 p(0.5 * u * std::sin(0.5 * t), 0.4 * u * (1 - std::cos(0.4 * t)), 1.0);
    poses.push_back(
        {fromSeconds(t), SE3(rotationFromRollPitchYaw(0, 0, 0.3 * u * std::sin(0.3 * t)), p)});
  }
  const sim::TrajectorySpline spline(poses, 0.05);
  sim::ReplaySimulator replay(spline, sensors, 3);
  sim::FeatureCameraOptions fo;
  fo.max_features = max_features;
  sim::FeatureCamera cam(scene, rig, fo, 4);
  Recorder rec(&cam);
  while (!replay.done()) replay.step(&rec);
  return rec.events;
}

void runUpdates(benchmark::State& state, bool covariance, SchurSolver solver,
                int max_iterations = 0) {
  const int keyframes = static_cast<int>(state.range(0));
  const int features = static_cast<int>(state.range(1));
  static std::map<int, std::vector<Event>> recordings;
  if (!recordings.count(features)) recordings[features] = record(features);
  const auto& events = recordings.at(features);
  SlidingWindowOptions o =
      loadSlidingWindowOptions(sourcePath("config/estimators/sliding_window.yaml"));
  o.window.size = keyframes;
  o.window.keyframe_min_parallax_px = 0.0;  // every frame a keyframe: each update marginalises
  o.solver.covariance = covariance;
  o.window.max_landmarks = features;
  o.solver.linear_solver = solver;
  if (max_iterations > 0) o.solver.max_iterations = max_iterations;
  SlidingWindowEstimator est(o,
                             calib::loadStereoRig(sourcePath("config/rigs/book_uEye_stereo.yaml")));
  size_t i = 0;
  auto feedFrame = [&]() {
    for (; i < events.size(); ++i) {
      if (const auto* s = std::get_if<ImuSample>(&events[i])) {
        est.addImu(*s);
      } else if (const auto* r = std::get_if<RangeSample>(&events[i])) {
        est.addRange(*r);
      } else {
        const int processed = est.stats().frames_processed;
        est.addTracks(std::get<FrameTracks>(events[i]));
        // The frame is processed once an IMU sample at or after its time arrives (the next one
        // can be older: the frame's stamp falls between samples). Feeding until then makes one
        // call one update; stopping at the first sample made some calls hold two updates and
        // others none (the p90 was twice the median).
        for (++i; i < events.size() && est.stats().frames_processed == processed; ++i) {
          if (const auto* s2 = std::get_if<ImuSample>(&events[i])) {
            est.addImu(*s2);
          } else if (const auto* r2 = std::get_if<RangeSample>(&events[i])) {
            est.addRange(*r2);
          } else {
            est.addTracks(std::get<FrameTracks>(events[i]));
          }
        }
        return true;
      }
    }
    return false;
  };
  // Fill the window first.
  while (est.stats().num_keyframes < keyframes && feedFrame()) {
  }
  double landmarks = 0, residuals = 0, build = 0, solve = 0, cov = 0, marg = 0, iters = 0;
  int n = 0;
  std::vector<double> wall_ms;  // per update: the target is the median
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const bool fed = feedFrame();
    wall_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    if (!fed) {
      state.SkipWithError("recording exhausted");
      break;
    }
    const auto& st = est.stats();
    landmarks += st.num_landmarks;
    residuals += st.num_reprojection_residuals;
    build += st.build_ms;
    solve += st.solve_ms;
    cov += st.covariance_ms;
    marg += st.marginalisation_ms;
    iters += st.solver_iterations;
    ++n;
  }
  state.counters["landmarks"] = n > 0 ? landmarks / n : 0;
  state.counters["reproj_residuals"] = n > 0 ? residuals / n : 0;
  state.counters["keyframes"] = est.stats().num_keyframes;
  const double k = n > 0 ? 1.0 / n : 0.0;
  state.counters["build_ms"] = build * k;
  state.counters["solve_ms"] = solve * k;
  state.counters["cov_ms"] = cov * k;
  state.counters["marg_ms"] = marg * k;
  state.counters["iterations"] = iters * k;
  if (!wall_ms.empty()) {  // "Time" is the mean; these are the median and 90th percentile
    std::sort(wall_ms.begin(), wall_ms.end());
    state.counters["median_ms"] = wall_ms[wall_ms.size() / 2];
    state.counters["p90_ms"] = wall_ms[wall_ms.size() * 9 / 10];
  }
}

// The shipped configuration (covariance on, DENSE_SCHUR).
void BM_SlidingWindowUpdate(benchmark::State& state) {
  runUpdates(state, true, SchurSolver::kDenseSchur);
}
void BM_SlidingWindowUpdate_NoCovariance(benchmark::State& state) {
  runUpdates(state, false, SchurSolver::kDenseSchur);
}
void BM_SlidingWindowUpdate_SparseSchur(benchmark::State& state) {
  runUpdates(state, true, SchurSolver::kSparseSchur);
}
void BM_SlidingWindowUpdate_IterativeSchur(benchmark::State& state) {
  runUpdates(state, true, SchurSolver::kIterativeSchur);
}

// Fewer solver iterations than shipped (the accuracy cost: docs/backend.md).
void BM_SlidingWindowUpdate_Iterations(benchmark::State& state) {
  runUpdates(state, true, SchurSolver::kDenseSchur, static_cast<int>(state.range(2)));
}

BENCHMARK(BM_SlidingWindowUpdate_Iterations)
    ->Args({10, 150, 3})
    ->Args({10, 150, 5})
    ->Iterations(40)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SlidingWindowUpdate)
    ->Args({10, 150})
    ->ArgsProduct({{5, 10, 20}, {100, 200, 400}})
    ->Iterations(40)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SlidingWindowUpdate_NoCovariance)
    ->Args({10, 150})
    ->Iterations(40)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SlidingWindowUpdate_SparseSchur)
    ->Args({10, 150})
    ->Iterations(40)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SlidingWindowUpdate_IterativeSchur)
    ->Args({10, 150})
    ->Iterations(40)
    ->Unit(benchmark::kMillisecond);

}  // namespace

QUADVIO_BENCHMARK_MAIN()
