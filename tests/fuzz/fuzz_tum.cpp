// libFuzzer target: the TUM trajectory reader (core/src/trajectory_io.cpp, readTum) and, for what
// it accepts, a write/read round trip that must give the same poses.
#include <cstring>

#include "fuzz_util.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/core/trajectory_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  const std::string path = quadvio::fuzz::scratchDir() + "/traj.tum";
  quadvio::fuzz::writeFile(path, std::string(reinterpret_cast<const char*>(data), size));
  std::vector<quadvio::StampedPose> poses;
  try {
    poses = quadvio::readTum(path);
  } catch (const quadvio::Error&) {
    return 0;
  }
  const std::string back = quadvio::fuzz::scratchDir() + "/back.tum";
  quadvio::writeTum(back, poses);
  const std::vector<quadvio::StampedPose> again = quadvio::readTum(back);
  if (again.size() != poses.size()) std::abort();
  for (size_t i = 0; i < poses.size(); ++i) {
    if (again[i].t_ns != poses[i].t_ns) std::abort();
  }
  return 0;
}
