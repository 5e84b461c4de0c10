// The road's frontend per 640 x 480 downward frame (issue 19's target: road detection + flow
// <= 3 ms on one core): RoadDetector::detect on the colour image and OpticalFlowVelocity::process
// on its gray, on 64 frames rendered along road_follow's path (2.4 m over the barrier, 0.45 m/s
// along the road at 15 Hz, rocking as in flight). Run with
// `taskset -c 1 build/bench/bench_road`.
#include <benchmark/benchmark.h>

#include <cmath>

#include "quadvio/frontend/landing_pad.hpp"
#include "quadvio/frontend/optical_flow.hpp"
#include "quadvio/frontend/road_detector.hpp"
#include "quadvio/sim/renderer.hpp"
#include "quadvio/sim/scenario.hpp"
#include "quadvio/sim/sensors.hpp"

#include "bench_main.hpp"

namespace quadvio::frontend {
namespace {

struct Frames {
  sim::DownCameraSimParams cam;
  std::vector<RgbImage> rgb;
  std::vector<GrayImage> gray;
  std::vector<SE3> T_W_B;
};

const Frames& frames() {
  static const Frames f = [] {
    Frames out;
    out.cam = sim::loadSensorSuite(std::string(QUADVIO_SOURCE_DIR) + "/config/sensors/book.yaml")
                  .down_camera;
    const sim::Scene scene = sim::makeIndoorRoom(
        sim::loadSceneOptions(std::string(QUADVIO_SOURCE_DIR) + "/config/scenes/road.yaml"));
    const sim::Renderer r(scene, out.cam.camera);
    for (int i = 0; i < 64; ++i) {
      const double a = 2.0 * M_PI * i / 32.0;
      const SE3 T_W_B(expSO3(Vec3(0.02 * std::sin(a), 0.02 * std::cos(a), M_PI / 2)),
                      Vec3(0.05 * std::sin(a), 1.0 + 0.03 * i, 2.4));
      GrayImage g;
      out.rgb.push_back(r.renderRgb(T_W_B * out.cam.T_B_C, &g));
      out.gray.push_back(g);
      out.T_W_B.push_back(T_W_B);
    }
    return out;
  }();
  return f;
}

// Arg 0: road detection alone; 1: road detection + flow (what the `road` estimator's stack runs).
void BM_RoadFrontend(benchmark::State& state) {
  const Frames& f = frames();
  RoadDetector det(f.cam.camera, RoadDetectorOptions::loadFile(std::string(QUADVIO_SOURCE_DIR) +
                                                               "/config/frontend/road.yaml"));
  OpticalFlowVelocity flow(f.cam.camera, f.cam.T_B_C,
                           LandingPadTrackerOptions::loadFile(std::string(QUADVIO_SOURCE_DIR) +
                                                              "/config/frontend/down_camera.yaml")
                               .flow);
  const bool with_flow = state.range(0) != 0;
  size_t i = 0;
  int ok = 0;
  Timestamp t = 0;
  for (auto _ : state) {
    const size_t k = i++ % f.rgb.size();
    if (k == 0 && with_flow) {
      state.PauseTiming();  // the path starts again: a fresh first frame, not timed
      flow.reset();
      flow.process(f.gray[0], t += 66666667);
      state.ResumeTiming();
      continue;
    }
    const Mat3 R_L_C =
        RoadDetector::levelRotation(f.T_W_B[k].rotationMatrix(), f.cam.T_B_C.rotationMatrix());
    const RoadObservation o = det.detect(t, f.rgb[k], R_L_C);
    ok += o.status == VisionStatus::kOk ? 1 : 0;
    if (with_flow) {
      FlowInput in;
      in.omega_B_rad_s = Vec3::Zero();
      const FlowMeasurement m = flow.process(f.gray[k], t += 66666667, in);
      benchmark::DoNotOptimize(m.pseudo_speed_C_1_s);
    }
    benchmark::DoNotOptimize(o.omega_px);
  }
  state.counters["road_ok_fraction"] =
      benchmark::Counter(static_cast<double>(ok) / static_cast<double>(state.iterations()));
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
}
BENCHMARK(BM_RoadFrontend)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace quadvio::frontend

QUADVIO_BENCHMARK_MAIN()
