// Feature mode: one FeatureCamera::observe (landmark projection, occlusion rays in both cameras,
// at most 400 tracks) per iteration along a hover-and-turn path in the default room, with the
// per-frame ViewRayIndex (argument 1) and with brute-force Scene::intersect (argument 0), plus
// the ray queries alone. Run with `taskset -c 1 build/bench/bench_feature_camera`.
#include <benchmark/benchmark.h>

#include <cmath>

#include "book_cameras.hpp"
#include "quadvio/calib/rig_io.hpp"
#include "quadvio/sim/feature_camera.hpp"
#include "quadvio/sim/scene.hpp"

#include "bench_main.hpp"

namespace quadvio::sim {
namespace {

calib::StereoRig bookRig() {
  return test::loadBookRig();
}

/// 64 body poses turning once around at 1.0-1.5 m while drifting over the flight area.
std::vector<TrueState> path() {
  std::vector<TrueState> states;
  for (int i = 0; i < 64; ++i) {
    const double a = 2.0 * M_PI * i / 64.0;
    TrueState s;
    s.t_ns = i * 76923077LL;
    s.T_W_B =
        SE3(Quat(Eigen::AngleAxisd(a, Vec3::UnitZ())),
            Vec3(0.75 + 0.7 * std::cos(a), -1.5 + 1.2 * std::sin(a), 1.0 + 0.5 * std::sin(2 * a)));
    states.push_back(s);
  }
  return states;
}

void BM_FeatureCameraObserve(benchmark::State& state) {
  const Scene scene = makeIndoorRoom(SceneOptions{});
  FeatureCameraOptions o;
  o.use_ray_index = state.range(0) != 0;
  FeatureCamera cam(scene, bookRig(), o, 1);
  const std::vector<TrueState> states = path();
  size_t i = 0, features = 0;
  for (auto _ : state) {
    const FrameTracks t = cam.observe(states[i++ % states.size()]);
    features += t.features.size();
    benchmark::DoNotOptimize(t.features.data());
  }
  state.counters["features"] =
      benchmark::Counter(static_cast<double>(features) / static_cast<double>(i));
  state.SetItemsProcessed(static_cast<std::int64_t>(i));
}
BENCHMARK(BM_FeatureCameraObserve)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

/// 1000 rays from one viewpoint towards landmarks: brute force (0) or through the index (1),
/// the index's construction included.
void BM_ViewRays(benchmark::State& state) {
  const Scene scene = makeIndoorRoom(SceneOptions{});
  const calib::StereoRig rig = bookRig();
  const SE3 T_W_C = path()[5].T_W_B * rig.T_B_C0;
  std::vector<Vec3> dirs;
  for (size_t k = 0; k < scene.landmarks().size() && dirs.size() < 1000; ++k) {
    const Vec3 p_C = T_W_C.inverse() * scene.landmarks()[k].p_W;
    if (p_C.z() > 0.1 && std::abs(p_C.x() / p_C.z()) < 0.45 && std::abs(p_C.y() / p_C.z()) < 0.3) {
      dirs.push_back(scene.landmarks()[k].p_W - T_W_C.translation());
    }
  }
  const bool indexed = state.range(0) != 0;
  for (auto _ : state) {
    int hits = 0;
    if (indexed) {
      const ViewRayIndex index(scene, T_W_C.translation(), T_W_C.quaternion(),
                               Eigen::Vector2d(-0.55, -0.45), Eigen::Vector2d(0.65, 0.4));
      for (const Vec3& d : dirs) hits += index.intersect(d).has_value() ? 1 : 0;
    } else {
      for (const Vec3& d : dirs)
        hits += scene.intersect(T_W_C.translation(), d).has_value() ? 1 : 0;
    }
    benchmark::DoNotOptimize(hits);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * dirs.size()));
}
BENCHMARK(BM_ViewRays)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace quadvio::sim

QUADVIO_BENCHMARK_MAIN()
