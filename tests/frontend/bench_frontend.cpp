// Frontend speed on the real EuRoC frames (752x480) and on the same frames resized to 376x240:
// detection + temporal tracking + stereo matching per stereo frame, and the same plus the VO.
// Run on one core: taskset -c 1 build/bench/bench_frontend
// `--config FILE` (a YAML file with a `frontend:` mapping) also runs that configuration at both
// sizes (BM_Config/width:...), for trying settings without rebuilding.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <iostream>
#include <map>
#include <opencv2/core/utility.hpp>

#include "frontend_fixtures.hpp"
#include "quadvio/core/allocator.hpp"
#include "quadvio/core/imu_rotation.hpp"
#include "quadvio/frontend/stereo_frontend.hpp"

using namespace quadvio;
using namespace quadvio::frontend;

namespace {

struct Frames {
  calib::StereoRig rig;
  std::vector<StereoFrame> frames;
  /// Per frame: the gyro's rotation since the previous one (bias measured at rest over the IMU's
  /// first 0.5 s), as quadvio run passes it; the first frame's (and the snippet's wrap-around)
  /// is identity.
  std::vector<Quat> q_Bprev_B;
};

// Decoded (and resized) once per resolution, outside the timed loops.
const Frames& framesAt(int width) {
  static std::map<int, Frames> cache;
  auto it = cache.find(width);
  if (it != cache.end()) return it->second;
  const AslDataset ds = AslDataset::open(std::string(QUADVIO_DATA_DIR) + "/euroc_v1_01_micro");
  Frames f;
  f.rig = test::eurocRig(ds);
  const double scale = static_cast<double>(width) / f.rig.cam0.width;
  if (scale != 1.0) f.rig = test::scaledRig(f.rig, scale);
  for (size_t i = 0; i < ds.stereoPairs().size(); ++i) {
    StereoFrame s = ds.loadStereoFrame(i);
    if (scale != 1.0) {
      s.left = test::resized(s.left, scale);
      s.right = test::resized(s.right, scale);
    }
    f.frames.push_back(s);
  }
  const auto& imu = ds.imu();
  Vec3 bias = Vec3::Zero();
  int n = 0;
  for (const auto& s : imu) {
    if (s.t_ns > imu.front().t_ns + 500'000'000) break;
    bias += s.gyro_rad_s;
    ++n;
  }
  bias /= std::max(n, 1);
  f.q_Bprev_B.push_back(Quat::Identity());
  for (size_t k = 1; k < f.frames.size(); ++k) {
    f.q_Bprev_B.push_back(gyroRotationBetween(imu, f.frames[k - 1].t_ns, f.frames[k].t_ns, bias)
                              .value_or(Quat::Identity()));
  }
  return cache.emplace(width, std::move(f)).first->second;
}

// Args: image width, features kept per quadrant (0: every one of the book's 150 candidates), LK
// window, LK pyramid levels, re-detect threshold.
FrontendOptions optionsFor(const benchmark::State& state) {
  FrontendOptions o;
  o.tracker.detector.max_features_per_quadrant = static_cast<int>(state.range(1));
  o.tracker.lk_window_px = static_cast<int>(state.range(2));
  o.tracker.lk_pyramid_levels = static_cast<int>(state.range(3));
  o.tracker.min_tracked = static_cast<int>(state.range(4));
  return o;
}

template <bool kWithVo, bool kGyroPrior = false>
void runFrontendWith(benchmark::State& state, const FrontendOptions& o) {
  const Frames& data = framesAt(static_cast<int>(state.range(0)));
  StereoTracker tracker(data.rig, o.tracker);
  StereoVo vo(data.rig, o.vo);
  size_t i = 0;
  double features = 0, matched = 0, rejected_fb = 0, rejected_epi = 0, detect = 0, temporal = 0,
         stereo = 0, vo_ms = 0;
  for (auto _ : state) {
    // The snippet loops; times keep increasing as the tracker demands.
    StereoFrame f = data.frames[i % data.frames.size()];
    if (kGyroPrior) f.q_Bprev_B = data.q_Bprev_B[i % data.frames.size()];
    f.t_ns = static_cast<Timestamp>(i + 1) * 50'000'000;
    ++i;
    const FrameTracks tracks = tracker.process(f);
    benchmark::DoNotOptimize(tracks.features.data());
    if constexpr (kWithVo) {
      const StereoVoResult r = vo.process(tracks);
      benchmark::DoNotOptimize(r.measurement.T_W_B);
      vo_ms += r.vo_ms;
    }
    features += static_cast<double>(tracks.features.size());
    matched += tracker.lastStats().stereo_matched;
    rejected_fb += tracker.lastStats().rejected_forward_backward;
    rejected_epi += tracker.lastStats().rejected_epipolar;
    detect += tracker.lastTiming().detect_ms;
    temporal += tracker.lastTiming().temporal_track_ms;
    stereo += tracker.lastTiming().stereo_match_ms;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["frames_per_s"] = benchmark::Counter(n, benchmark::Counter::kIsRate);
  state.counters["features"] = features / n;
  state.counters["stereo_matched"] = matched / n;
  state.counters["rejected_fb"] = rejected_fb / n;
  state.counters["rejected_epipolar"] = rejected_epi / n;
  state.counters["detect_ms"] = detect / n;
  state.counters["temporal_ms"] = temporal / n;
  state.counters["stereo_ms"] = stereo / n;
  if (kWithVo) state.counters["vo_ms"] = vo_ms / n;
}

template <bool kWithVo>
void runFrontend(benchmark::State& state) {
  runFrontendWith<kWithVo>(state, optionsFor(state));
}

void BM_TrackStereo(benchmark::State& state) {
  runFrontend<false>(state);
}
void BM_TrackStereoVo(benchmark::State& state) {
  runFrontend<true>(state);
}
// As quadvio run tracks: with the gyro's rotation (lk_predicted_levels).
void BM_TrackStereoGyroPrior(benchmark::State& state) {
  runFrontendWith<false, true>(state, optionsFor(state));
}

// 150-300 features: 40 or 60 kept per quadrant (out of the book's 150 candidates; 60 is the
// default); every candidate (about 370 features on these frames) for reference. At 376x240 the LK
// window and pyramid shrink with the image as well (11 px, 2 levels: the same field of view as
// 21 px, 3 levels at full size). min_tracked 100000 forces detection on every frame (the worst
// case).
const std::vector<std::string> kArgNames = {"width", "per_quadrant", "lk_window", "lk_levels",
                                            "min_tracked"};
void frontendArgs(benchmark::internal::Benchmark* b) {
  b->ArgNames(kArgNames);
  for (int width : {752, 376}) {
    for (int per_quadrant : {40, 60, 0}) b->Args({width, per_quadrant, 15, 3, 150});
    b->Args({width, 60, 21, 3, 150});
    b->Args({width, 60, 15, 3, 100000});
  }
  b->Args({376, 60, 11, 2, 150});
  b->Unit(benchmark::kMillisecond);
}

BENCHMARK(BM_TrackStereo)->Apply(frontendArgs);
BENCHMARK(BM_TrackStereoGyroPrior)
    ->Args({752, 60, 15, 3, 150})
    ->Args({376, 60, 15, 3, 150})
    ->Args({376, 60, 11, 2, 150})
    ->ArgNames(kArgNames)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TrackStereoVo)
    ->Args({752, 60, 15, 3, 150})
    ->Args({376, 60, 15, 3, 150})
    ->ArgNames(kArgNames)
    ->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  if (!std::filesystem::exists(std::string(QUADVIO_DATA_DIR) + "/euroc_v1_01_micro")) {
    std::cerr << "bench_frontend: " << QUADVIO_DATA_DIR << "/euroc_v1_01_micro not found\n";
    return 1;
  }
  cv::setNumThreads(1);                         // one core: OpenCV's own thread pool off as well
  quadvio::configureAllocatorForSteadyState();  // as the command line (core/allocator.hpp)
  // --config FILE: the defaults of that file's `frontend:` mapping, at both sizes, with the VO.
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--config" && i + 1 < argc) {
      const FrontendOptions o = FrontendOptions::loadFile(argv[++i]);
      benchmark::RegisterBenchmark("BM_Config",
                                   [o](benchmark::State& st) { runFrontendWith<true>(st, o); })
          ->ArgName("width")
          ->Arg(752)
          ->Arg(376)
          ->Unit(benchmark::kMillisecond);
    } else {
      args.push_back(argv[i]);
    }
  }
  argc = static_cast<int>(args.size());
  argv = args.data();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
