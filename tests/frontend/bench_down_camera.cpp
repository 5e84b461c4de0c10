// Speed of the downward camera's frontend (issue 17: pad detection + pose + flow <= 3 ms per
// 640 x 480 frame on one core) on rendered frames of the book's downward camera at 1.5 m over the
// pad, translating at 0.2 m/s with 3 deg roll/pitch oscillations. The frames are rendered once,
// outside the timed loops, and played forwards then backwards (no jump between frames).
// Run on one core: taskset -c 1 build/bench/bench_down_camera
#include <benchmark/benchmark.h>

#include <opencv2/core/utility.hpp>

#include "bench_main.hpp"
#include "pad_fixtures.hpp"
#include "quadvio/frontend/landing_pad.hpp"

using namespace quadvio;
using namespace quadvio::frontend;

namespace {

struct Sequence {
  test::PadWorld world;
  std::vector<GrayImage> images;  // ping-pong order
  std::vector<Vec3> omega_B;      // mean rate before each frame
};

const Sequence& sequence() {
  static Sequence* s = [] {
    auto* q = new Sequence();
    test::TestTrajectory traj;
    traj.p0_W = Vec3(-0.15, -0.05, 1.58);
    traj.v_W = Vec3(0.2, 0.1, 0.0);
    traj.tilt_amplitude_rad = 3.0 * M_PI / 180.0;
    const double dt = 1.0 / 15.0;
    std::vector<SE3> poses;
    for (int k = 0; k < 15; ++k) poses.push_back(traj.T_W_B(k * dt));
    std::vector<int> order;
    for (int k = 0; k < 15; ++k) order.push_back(k);
    for (int k = 13; k > 0; --k) order.push_back(k);
    for (size_t i = 0; i < order.size(); ++i) {
      q->images.push_back(q->world.render(poses[static_cast<size_t>(order[i])], 2.0,
                                          static_cast<std::uint32_t>(i + 1)));
      const int prev = order[(i + order.size() - 1) % order.size()];
      q->omega_B.push_back(test::meanRateB(poses[static_cast<size_t>(prev)],
                                           poses[static_cast<size_t>(order[i])], dt));
    }
    return q;
  }();
  return *s;
}

LandingPadTrackerOptions shipped() {
  return LandingPadTrackerOptions::loadFile(std::string(QUADVIO_SOURCE_DIR) +
                                            "/config/frontend/down_camera.yaml");
}

// The whole frontend per frame: pad detection + pose + covariance + flow (+ prediction).
void BM_Tracker(benchmark::State& state) {
  cv::setNumThreads(1);
  const Sequence& s = sequence();
  LandingPadTracker tracker(s.world.camera, s.world.T_B_C, shipped());
  size_t i = 0;
  Timestamp t = 0;
  int detected = 0, frames = 0;
  for (auto _ : state) {
    DownwardFrame f;
    f.t_ns = t;
    f.gray = s.images[i];
    const PadTrackerOutput out = tracker.process(f, s.omega_B[i]);
    benchmark::DoNotOptimize(out);
    detected += out.pad.status == VisionStatus::kOk ? 1 : 0;
    ++frames;
    t += 66666667;
    i = (i + 1) % s.images.size();
  }
  state.counters["pad_detected_fraction"] = frames ? static_cast<double>(detected) / frames : 0.0;
}
BENCHMARK(BM_Tracker)->Unit(benchmark::kMillisecond);

void BM_PadDetector(benchmark::State& state) {
  cv::setNumThreads(1);
  const Sequence& s = sequence();
  const LandingPadDetector det(s.world.camera, shipped().pad);
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(det.detect(s.images[i], 0));
    i = (i + 1) % s.images.size();
  }
}
BENCHMARK(BM_PadDetector)->Unit(benchmark::kMillisecond);

void BM_OpticalFlow(benchmark::State& state) {
  cv::setNumThreads(1);
  const Sequence& s = sequence();
  OpticalFlowVelocity flow(s.world.camera, s.world.T_B_C, shipped().flow);
  size_t i = 0;
  Timestamp t = 0;
  for (auto _ : state) {
    FlowInput in;
    in.omega_B_rad_s = s.omega_B[i];
    in.distance_m = 1.5;
    benchmark::DoNotOptimize(flow.process(s.images[i], t, in));
    t += 66666667;
    i = (i + 1) % s.images.size();
  }
}
BENCHMARK(BM_OpticalFlow)->Unit(benchmark::kMillisecond);

}  // namespace

QUADVIO_BENCHMARK_MAIN();
