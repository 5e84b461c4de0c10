#pragma once
// main() of the benchmarks: the allocator settings of the quadvio command line first (so that
// the figures are the ones a run sees; core/allocator.hpp), then Google Benchmark's own main.
#include <benchmark/benchmark.h>

#include "quadvio/core/allocator.hpp"

#define QUADVIO_BENCHMARK_MAIN()                                      \
  int main(int argc, char** argv) {                                   \
    quadvio::configureAllocatorForSteadyState();                      \
    benchmark::Initialize(&argc, argv);                               \
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1; \
    benchmark::RunSpecifiedBenchmarks();                              \
    benchmark::Shutdown();                                            \
    return 0;                                                         \
  }
