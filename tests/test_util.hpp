#pragma once
// Helpers shared by the test suites.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

namespace quadvio::test {

inline std::string dataDir() {
  return QUADVIO_DATA_DIR;
}
inline std::string microDataset() {
  return dataDir() + "/euroc_v1_01_micro";
}
inline std::string imuGtDataset() {
  return dataDir() + "/euroc_v1_02_imu_gt";
}
inline std::string opencvSamples() {
  return QUADVIO_OPENCV_SAMPLES;
}

/// A fresh scratch folder under the build tree, removed at the start of each use.
inline std::filesystem::path scratchDir(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::filesystem::path p =
      std::filesystem::temp_directory_path() / "quadvio_tests" /
      (std::string(info->test_suite_name()) + "." + info->name() + "." + name);
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

inline std::string readFile(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

inline void writeFile(const std::filesystem::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f << text;
}

/// The message of the E that f() throws; "" and a test failure when it throws nothing (an
/// exception of another type propagates and fails the test).
template <typename E, typename F>
std::string errorOf(F f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected an exception, none was thrown";
  return "";
}

}  // namespace quadvio::test

#define QUADVIO_REQUIRE_DATA(path)                                               \
  if (!std::filesystem::exists(path)) {                                          \
    GTEST_SKIP() << "data not found: " << (path) << " (set -DQUADVIO_DATA_DIR)"; \
  }
