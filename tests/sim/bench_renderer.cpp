// Rendering throughput: stereo pairs per second of the default room seen by the book's rig
// (376 x 240, (5.31)-(5.34)) along a hover-and-turn path; the target is 200 pairs/s on
// one core. Run with `taskset -c 1 build/bench/bench_renderer`.
#include <benchmark/benchmark.h>

#include <cmath>

#include "book_cameras.hpp"
#include "quadvio/calib/rig_io.hpp"
#include "quadvio/sim/renderer.hpp"
#include "quadvio/sim/scenario.hpp"
#include "quadvio/sim/scene.hpp"
#include "quadvio/sim/sensors.hpp"

#include "bench_main.hpp"

namespace quadvio::sim {
namespace {

calib::StereoRig bookRig() {
  calib::StereoRig rig = test::bookStereoRig();
  Mat3 R_B_C;  // body x forward, z up; cameras look along x_B
  R_B_C.col(0) = -Vec3::UnitY();
  R_B_C.col(1) = -Vec3::UnitZ();
  R_B_C.col(2) = Vec3::UnitX();
  rig.T_B_C0 = SE3(R_B_C, Vec3::Zero());
  return rig;
}

/// 64 poses turning once around at 1.5 m while drifting over the flight area.
std::vector<SE3> path() {
  std::vector<SE3> poses;
  for (int i = 0; i < 64; ++i) {
    const double a = 2.0 * 3.14159265358979 * i / 64.0;
    poses.emplace_back(
        Quat(Eigen::AngleAxisd(a, Vec3::UnitZ())),
        Vec3(0.75 + 0.7 * std::cos(a), -1.5 + 1.2 * std::sin(a), 1.0 + 0.5 * std::sin(2 * a)));
  }
  return poses;
}

/// The timed loop of the stereo benchmarks: one pair per iteration along `poses`, cyclically.
void renderPairs(benchmark::State& state, const StereoRenderer& renderer,
                 const std::vector<SE3>& poses) {
  size_t i = 0;
  for (auto _ : state) {
    StereoFrame f = renderer.render(0, poses[i++ % poses.size()]);
    benchmark::DoNotOptimize(f.left.pixels->data());
    benchmark::DoNotOptimize(f.right.pixels->data());
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
  state.SetLabel("items/s = stereo pairs/s");
}

void BM_RenderStereoPairBookRig(benchmark::State& state) {
  SceneOptions options;
  options.landing_pad = state.range(0) != 0;
  const Scene scene = makeIndoorRoom(options);
  const StereoRenderer renderer(scene, bookRig());
  const std::vector<SE3> poses = path();
  renderPairs(state, renderer, poses);
}
BENCHMARK(BM_RenderStereoPairBookRig)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_RenderMonoWithDepth(benchmark::State& state) {
  const Scene scene = makeIndoorRoom(SceneOptions{});
  const calib::StereoRig rig = bookRig();
  const Renderer renderer(scene, rig.cam0);
  const std::vector<SE3> poses = path();
  size_t i = 0;
  DepthImage depth;
  for (auto _ : state) {
    GrayImage img = renderer.render(poses[i++ % poses.size()] * rig.T_B_C0, &depth);
    benchmark::DoNotOptimize(img.pixels->data());
    benchmark::DoNotOptimize(depth.z_m.data());
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
}
BENCHMARK(BM_RenderMonoWithDepth)->Unit(benchmark::kMillisecond);

// EuRoC's cam0 (752 x 480, radial-tangential): the distorted path reads the bearing table.
void BM_RenderMonoEurocCamera(benchmark::State& state) {
  const Scene scene = makeIndoorRoom(SceneOptions{});
  calib::PinholeRadtan cam;
  cam.fx = 458.654;
  cam.fy = 457.296;
  cam.cx = 367.215;
  cam.cy = 248.375;
  cam.k1 = -0.28340811;
  cam.k2 = 0.07395907;
  cam.p1 = 0.00019359;
  cam.p2 = 1.76187114e-05;
  cam.width = 752;
  cam.height = 480;
  const Renderer renderer(scene, cam);
  const SE3 T_B_C = bookRig().T_B_C0;
  const std::vector<SE3> poses = path();
  size_t i = 0;
  for (auto _ : state) {
    GrayImage img = renderer.render(poses[i++ % poses.size()] * T_B_C);
    benchmark::DoNotOptimize(img.pixels->data());
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
}
BENCHMARK(BM_RenderMonoEurocCamera)->Unit(benchmark::kMillisecond);

// The `hover` scenario's view: the shipped rig file (T_B_C0 of (7.4)), body level at 1.5 m facing
// the far wall, small rocking as in flight. Arg: 1 = also the 640 x 480 downward camera (5.19) in
// gray, 2 = the downward camera in colour with its gray beside it (what the closed loop renders).
void BM_RenderHoverView(benchmark::State& state) {
  const Scene scene = makeIndoorRoom(SceneOptions{});
  const calib::StereoRig rig =
      calib::loadStereoRig(std::string(QUADVIO_SOURCE_DIR) + "/config/rigs/book_uEye_stereo.yaml");
  const StereoRenderer renderer(scene, rig);
  const SensorSuiteParams sensors =
      loadSensorSuite(std::string(QUADVIO_SOURCE_DIR) + "/config/sensors/book.yaml");
  const Renderer down(scene, sensors.down_camera.camera);
  const bool with_down = state.range(0) != 0;
  std::vector<SE3> poses;
  for (int i = 0; i < 64; ++i) {
    const double a = 2.0 * M_PI * i / 64.0;
    poses.emplace_back(expSO3(Vec3(0.02 * std::sin(a), 0.02 * std::cos(2 * a), 0.05 * std::sin(a))),
                       Vec3(0.05 * std::cos(a), 0.05 * std::sin(a), 1.5));
  }
  size_t i = 0;
  for (auto _ : state) {
    const SE3& T_W_B = poses[i++ % poses.size()];
    StereoFrame f = renderer.render(0, T_W_B);
    benchmark::DoNotOptimize(f.left.pixels->data());
    if (state.range(0) == 1) {
      GrayImage d = down.render(T_W_B * sensors.down_camera.T_B_C);
      benchmark::DoNotOptimize(d.pixels->data());
    } else if (with_down) {
      GrayImage g;
      RgbImage d = down.renderRgb(T_W_B * sensors.down_camera.T_B_C, &g);
      benchmark::DoNotOptimize(d.pixels->data());
      benchmark::DoNotOptimize(g.pixels->data());
    }
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
}
BENCHMARK(BM_RenderHoverView)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

// The downward camera alone over config/scenes/road.yaml's road at 2.4 m, rocking and drifting
// across it as in road_follow. Arg: 0 = gray (render), 1 = colour and its gray (renderRgb).
void BM_RenderDownwardRoad(benchmark::State& state) {
  const Scene scene = makeIndoorRoom(
      loadSceneOptions(std::string(QUADVIO_SOURCE_DIR) + "/config/scenes/road.yaml"));
  const SensorSuiteParams sensors =
      loadSensorSuite(std::string(QUADVIO_SOURCE_DIR) + "/config/sensors/book.yaml");
  const Renderer down(scene, sensors.down_camera.camera);
  const Vec3 o = scene.road()->T_W_road.translation();
  const double half = 0.5 * scene.road()->pattern.width_m;
  std::vector<SE3> poses;
  for (int i = 0; i < 64; ++i) {
    const double a = 2.0 * M_PI * i / 64.0;
    poses.emplace_back(expSO3(Vec3(0.03 * std::sin(a), 0.03 * std::cos(a), M_PI / 2)),
                       Vec3(o.x() + half + 0.1 * std::sin(a), o.y() + 1.0 + 0.2 * i, 2.4));
  }
  size_t i = 0;
  for (auto _ : state) {
    const SE3 T_W_C = poses[i++ % poses.size()] * sensors.down_camera.T_B_C;
    if (state.range(0) == 0) {
      GrayImage d = down.render(T_W_C);
      benchmark::DoNotOptimize(d.pixels->data());
    } else {
      GrayImage g;
      RgbImage d = down.renderRgb(T_W_C, &g);
      benchmark::DoNotOptimize(d.pixels->data());
      benchmark::DoNotOptimize(g.pixels->data());
    }
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
}
BENCHMARK(BM_RenderDownwardRoad)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// The hall of config/scenes/hall.yaml seen by the shipped rig along `hall_loop`'s rectangle
// (18 x 7 m at 1.5 m, facing along each leg, small rocking as in flight): 128 poses. The
// issue's target is 100 stereo pairs/s at 376 x 240 on one core.
void BM_RenderHallLoop(benchmark::State& state) {
  const Scene scene = makeIndoorRoom(
      loadSceneOptions(std::string(QUADVIO_SOURCE_DIR) + "/config/scenes/hall.yaml"));
  const calib::StereoRig rig =
      calib::loadStereoRig(std::string(QUADVIO_SOURCE_DIR) + "/config/rigs/book_uEye_stereo.yaml");
  const StereoRenderer renderer(scene, rig);
  // Corners of the loop and the yaw along each leg.
  const Vec3 c[4] = {Vec3(0, -3.5, 1.5), Vec3(18, -3.5, 1.5), Vec3(18, 3.5, 1.5),
                     Vec3(0, 3.5, 1.5)};
  const double yaw[4] = {0.0, M_PI / 2, M_PI, -M_PI / 2};
  const double len[4] = {18.0, 7.0, 18.0, 7.0};
  std::vector<SE3> poses;
  for (int i = 0; i < 128; ++i) {
    double s = 50.0 * i / 128.0;
    int leg = 0;
    while (s > len[leg]) s -= len[leg++];
    const Vec3 p = c[leg] + s / len[leg] * (c[(leg + 1) % 4] - c[leg]);
    const double a = 2.0 * M_PI * i / 16.0;
    poses.emplace_back(expSO3(Vec3(0.03 * std::sin(a), 0.03 * std::cos(a), yaw[leg])), p);
  }
  renderPairs(state, renderer, poses);
}
BENCHMARK(BM_RenderHallLoop)->Unit(benchmark::kMillisecond);

void BM_BuildHall(benchmark::State& state) {
  const SceneOptions o =
      loadSceneOptions(std::string(QUADVIO_SOURCE_DIR) + "/config/scenes/hall.yaml");
  for (auto _ : state) {
    Scene scene = makeIndoorRoom(o);
    benchmark::DoNotOptimize(scene.landmarks().data());
  }
}
BENCHMARK(BM_BuildHall)->Unit(benchmark::kMillisecond);

void BM_BuildIndoorRoom(benchmark::State& state) {
  for (auto _ : state) {
    Scene scene = makeIndoorRoom(SceneOptions{});
    benchmark::DoNotOptimize(scene.landmarks().data());
  }
}
BENCHMARK(BM_BuildIndoorRoom)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace quadvio::sim

QUADVIO_BENCHMARK_MAIN()
