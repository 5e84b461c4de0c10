// libFuzzer target: rig import (calib/src/rig_io.cpp). The first byte picks the reader:
// 0 EuRoC (two sensor.yaml sections separated by a "===" line: cam0, cam1), 1 Kalibr camchain,
// 2 Kalibr camchain with body_is_cam0_if_no_imu, 3 quadvio's own rig YAML (stereoRigFromYaml).
// A quadvio::Error is a clean rejection; anything else escaping is a finding.
#include "fuzz_util.hpp"
#include "quadvio/calib/rig_io.hpp"
#include "quadvio/core/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const int mode = data[0] % 4;
  const std::string dir = quadvio::fuzz::scratchDir();
  try {
    if (mode == 0) {
      const std::vector<std::string> parts = quadvio::fuzz::sections(data + 1, size - 1);
      quadvio::fuzz::writeFile(dir + "/cam0.yaml", parts[0]);
      quadvio::fuzz::writeFile(dir + "/cam1.yaml", parts.size() > 1 ? parts[1] : parts[0]);
      (void)quadvio::calib::importEurocRig(dir + "/cam0.yaml", dir + "/cam1.yaml");
    } else if (mode == 3) {
      const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
      (void)quadvio::calib::stereoRigFromYaml(text, "fuzz_rig.yaml");
    } else {
      quadvio::fuzz::writeFile(dir + "/camchain.yaml",
                               std::string(reinterpret_cast<const char*>(data + 1), size - 1));
      (void)quadvio::calib::importKalibrCamchain(dir + "/camchain.yaml", mode == 2);
    }
  } catch (const quadvio::Error&) {
  }
  return 0;
}
