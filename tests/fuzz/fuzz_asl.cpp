// libFuzzer target: the ASL dataset reader (core/src/asl_dataset.cpp): every data.csv it reads
// (imu0, cam0, cam1, ground truth, range0) and the camera and IMU sensor.yaml files.
// Input: one flag byte (bit 0 strict, bit 1 decode_images), then the files' texts in the order of
// kFiles, separated by lines holding "===". An absent or empty section writes no file (its folder
// still exists). cam0/data/ and cam1/data/ hold two small valid PNGs, a.png and b.png, that
// data.csv rows may name. Anything but a quadvio::Error escaping open() is a finding.
#include <filesystem>

#include "fuzz_util.hpp"
#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/core/image_io.hpp"

namespace {

constexpr const char* kFiles[] = {"imu0/data.csv",
                                  "imu0/sensor.yaml",
                                  "cam0/data.csv",
                                  "cam0/sensor.yaml",
                                  "cam1/data.csv",
                                  "cam1/sensor.yaml",
                                  "state_groundtruth_estimate0/data.csv",
                                  "range0/data.csv"};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  namespace fs = std::filesystem;
  if (size < 1) return 0;
  const std::string mav0 = quadvio::fuzz::scratchDir() + "/mav0";
  fs::remove_all(mav0);
  const std::vector<std::string> parts = quadvio::fuzz::sections(data + 1, size - 1);
  quadvio::GrayImage img;
  img.width = 4;
  img.height = 3;
  img.pixels = std::make_shared<std::vector<std::uint8_t>>(12, 100);
  for (size_t i = 0; i < std::size(kFiles) && i < parts.size(); ++i) {
    const fs::path p = fs::path(mav0) / kFiles[i];
    fs::create_directories(p.parent_path());
    if (i == 2 || i == 4) {  // camera folders get their images
      fs::create_directories(p.parent_path() / "data");
      quadvio::writePngGray((p.parent_path() / "data" / "a.png").string(), img);
      quadvio::writePngGray((p.parent_path() / "data" / "b.png").string(), img);
    }
    if (!parts[i].empty()) quadvio::fuzz::writeFile(p.string(), parts[i]);
  }
  quadvio::AslReadOptions options;
  options.strict = (data[0] & 1) != 0;
  options.decode_images = (data[0] & 2) != 0;
  try {
    const quadvio::AslDataset ds = quadvio::AslDataset::open(mav0, options);
    (void)ds.cameraRateHz();
    (void)ds.imuRateHz();
    if (!ds.stereoPairs().empty()) (void)ds.loadStereoFrame(0);
  } catch (const quadvio::Error&) {
  }
  return 0;
}
