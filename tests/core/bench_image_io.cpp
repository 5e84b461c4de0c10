// PNG decoding of one real EuRoC image (752x480, 8-bit gray, stored uncompressed with Paeth and
// Average rows): PngGrayReader's fast path against libpng's simplified API (readPngGray), the
// fast path one-shot, and the reader on a zlib-compressed file (our writer, as in the sim's
// datasets).
// Run on one core: taskset -c 1 build/bench/bench_image_io
#include <benchmark/benchmark.h>

#include <filesystem>

#include "quadvio/core/image_io.hpp"

#include "bench_main.hpp"

using namespace quadvio;

namespace {

std::string eurocImage() {
  const std::filesystem::path dir =
      std::filesystem::path(QUADVIO_DATA_DIR) / "euroc_v1_01_micro/mav0/cam0/data";
  for (const auto& e : std::filesystem::directory_iterator(dir)) return e.path().string();
  return {};
}

// As quadvio run decodes: one reader for the whole stream.
void BM_PngGrayReader(benchmark::State& state) {
  const std::string path = eurocImage();
  PngGrayReader reader;
  for (auto _ : state) benchmark::DoNotOptimize(reader.read(path));
}
BENCHMARK(BM_PngGrayReader)->Unit(benchmark::kMillisecond);

// The fast path without a reader: fresh buffers every time (why readPngGray stays libpng).
void BM_ReadPngGrayFastOneShot(benchmark::State& state) {
  const std::string path = eurocImage();
  for (auto _ : state) benchmark::DoNotOptimize(readPngGrayFast(path));
}
BENCHMARK(BM_ReadPngGrayFastOneShot)->Unit(benchmark::kMillisecond);

void BM_ReadPngGray(benchmark::State& state) {  // libpng
  const std::string path = eurocImage();
  for (auto _ : state) benchmark::DoNotOptimize(readPngGray(path));
}
BENCHMARK(BM_ReadPngGray)->Unit(benchmark::kMillisecond);

void BM_ReadPngGrayCompressed(benchmark::State& state) {
  const GrayImage img = readPngGray(eurocImage());
  const std::string path =
      (std::filesystem::temp_directory_path() / "quadvio_bench_image_io.png").string();
  writePngGray(path, img);
  PngGrayReader reader;
  for (auto _ : state) benchmark::DoNotOptimize(reader.read(path));
  state.counters["file_kb"] = static_cast<double>(std::filesystem::file_size(path)) / 1024.0;
}
BENCHMARK(BM_ReadPngGrayCompressed)->Unit(benchmark::kMillisecond);

}  // namespace

QUADVIO_BENCHMARK_MAIN()
