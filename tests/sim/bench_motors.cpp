// The motors and ESCs (sim/quadrotor.hpp): one 1 ms physics step of the four motors, 20 ESC
// periods each, with the §4.6 loop (argument 1) and with open-loop ESCs (argument 0). Run with
// `taskset -c 1 build/bench/bench_motors`.
#include <benchmark/benchmark.h>

#include "quadvio/sim/quadrotor.hpp"

#include "bench_main.hpp"

namespace quadvio::sim {
namespace {

void BM_StepMotors(benchmark::State& state) {
  VehicleParams p =
      loadVehicleParams(std::string(QUADVIO_SOURCE_DIR) + "/config/vehicles/x_flyer_mismatch.yaml");
  p.esc.speed_equalisation = state.range(0) != 0;
  const double w = p.hoverRotorSpeed();
  MotorStates m = motorsAtSpeeds(p, {w, w, w, w});
  RotorSpeeds cmd{w, w, w, w};
  int k = 0;
  for (auto _ : state) {
    cmd[0] = w + (k++ % 7);  // a command that moves, as the attitude loop's does
    stepMotors(p, cmd, 1e-3, &m);
    benchmark::DoNotOptimize(m);
  }
}
BENCHMARK(BM_StepMotors)->Arg(0)->Arg(1);

}  // namespace
}  // namespace quadvio::sim

QUADVIO_BENCHMARK_MAIN();
