#include <gtest/gtest.h>

#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"
#include "test_util.hpp"

using namespace quadvio;

namespace {

const char* kYaml = R"(imu:
  rate_hz: 200
  gyro_noise: 1.7e-4
  name: adis16448
  enabled: true
  bad_number: fast
  bad_list: [1, 2, x]
  inf: .inf
list: [1, 2, 3]
matrix:
  rows: 2
  cols: 2
  data: [1, 2, 3, 4]
nested: [[1, 0], [0, 1]]
)";

}  // namespace

TEST(Config, ReadsTypedValues) {
  const ConfigNode root = ConfigNode::fromString(kYaml, "test.yaml");
  const ConfigNode imu = root.child("imu");
  EXPECT_EQ(imu.getInt("rate_hz", 1, 10000), 200);
  EXPECT_DOUBLE_EQ(imu.getDouble("rate_hz"), 200.0);
  EXPECT_DOUBLE_EQ(imu.getDouble("gyro_noise", 0.0, 1.0), 1.7e-4);
  EXPECT_EQ(imu.getString("name"), "adis16448");
  EXPECT_EQ(imu.getChoice("name", {"bmi088", "adis16448"}), "adis16448");
  EXPECT_TRUE(imu.getBool("enabled"));
  EXPECT_EQ(root.getDoubleList("list", 3), (std::vector<double>{1, 2, 3}));
  EXPECT_TRUE(
      root.getMatrix("matrix", 2, 2).isApprox((Eigen::Matrix2d() << 1, 2, 3, 4).finished()));
  EXPECT_TRUE(root.getMatrix("nested", 2, 2).isIdentity());
  EXPECT_TRUE(root.getMatrix("list", 1, 3).isApprox(Eigen::RowVector3d(1, 2, 3)));
  EXPECT_EQ(imu.getIntOr("missing", 5), 5);
  EXPECT_EQ(imu.path(), "imu");
}

TEST(Config, MissingKeyNamesFileLineAndKey) {
  const ConfigNode imu = ConfigNode::fromString(kYaml, "test.yaml").child("imu");
  const std::string msg = test::errorOf<ConfigError>([&] { imu.getDouble("accel_noise"); });
  EXPECT_NE(msg.find("test.yaml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("imu.accel_noise"), std::string::npos) << msg;
  EXPECT_NE(msg.find("missing"), std::string::npos) << msg;
}

TEST(Config, MistypedValueNamesTheLine) {
  const ConfigNode imu = ConfigNode::fromString(kYaml, "test.yaml").child("imu");
  const std::string msg = test::errorOf<ConfigError>([&] { imu.getDouble("bad_number"); });
  EXPECT_NE(msg.find("test.yaml:6"), std::string::npos) << msg;
  EXPECT_NE(msg.find("imu.bad_number"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'fast'"), std::string::npos) << msg;
  EXPECT_NE(test::errorOf<ConfigError>([&] { imu.getInt("gyro_noise"); }).find("integer"),
            std::string::npos);
  EXPECT_NE(test::errorOf<ConfigError>([&] { imu.getBool("name"); }).find("true or false"),
            std::string::npos);
  EXPECT_NE(test::errorOf<ConfigError>([&] { imu.getDoubleList("bad_list"); }).find("element 2"),
            std::string::npos);
  EXPECT_NE(test::errorOf<ConfigError>([&] { imu.getDouble("inf"); }).find("finite"),
            std::string::npos);
  EXPECT_NE(test::errorOf<ConfigError>([&] {
              imu.getChoice("name", {"a", "b"});
            }).find("one of a, b"),
            std::string::npos);
  EXPECT_NE(test::errorOf<ConfigError>([&] { imu.child("rate_hz"); }).find("mapping"),
            std::string::npos);
}

TEST(Config, OutOfRangeSaysTheRange) {
  const ConfigNode imu = ConfigNode::fromString(kYaml, "test.yaml").child("imu");
  const std::string msg = test::errorOf<ConfigError>([&] { imu.getDouble("rate_hz", 1.0, 100.0); });
  EXPECT_NE(msg.find("[1, 100]"), std::string::npos) << msg;
  EXPECT_NE(msg.find("200"), std::string::npos) << msg;
  EXPECT_NE(test::errorOf<ConfigError>([&] { imu.getInt("rate_hz", 0, 10); }).find("in [0, 10]"),
            std::string::npos);
}

TEST(Config, WrongSizesAreRejected) {
  const ConfigNode root = ConfigNode::fromString(kYaml, "test.yaml");
  EXPECT_NE(test::errorOf<ConfigError>([&] {
              root.getDoubleList("list", 4);
            }).find("expected 4 numbers, got 3"),
            std::string::npos);
  EXPECT_NE(test::errorOf<ConfigError>([&] { root.getMatrix("matrix", 3, 3); }).find("3x3"),
            std::string::npos);
}

TEST(Config, UnknownKeysAreRejected) {
  const ConfigNode root = ConfigNode::fromString("rate_hz: 1\nrtae_hz: 2\n", "typo.yaml");
  const std::string msg = test::errorOf<ConfigError>([&] { root.requireOnlyKeys({"rate_hz"}); });
  EXPECT_NE(msg.find("typo.yaml:2"), std::string::npos) << msg;
  EXPECT_NE(msg.find("rtae_hz"), std::string::npos) << msg;
}

TEST(Config, BadFilesFailLoudly) {
  EXPECT_NE(test::errorOf<ConfigError>([] {
              ConfigNode::loadFile("/nonexistent/x.yaml");
            }).find("cannot open"),
            std::string::npos);
  EXPECT_NE(test::errorOf<ConfigError>([] {
              ConfigNode::fromString("a: [1, 2\nb: 3\n", "broken.yaml");
            }).find("broken.yaml"),
            std::string::npos);
  EXPECT_NE(test::errorOf<ConfigError>([] {
              ConfigNode::fromString("- 1\n- 2\n", "list.yaml");
            }).find("mapping"),
            std::string::npos);
}

TEST(Config, AcceptsOpenCvYamlHeader) {
  const ConfigNode root = ConfigNode::fromString("%YAML:1.0\nrate_hz: 20\nbad: x\n", "cv.yaml");
  EXPECT_DOUBLE_EQ(root.getDouble("rate_hz"), 20.0);
  // Line numbers still count the header line.
  EXPECT_NE(test::errorOf<ConfigError>([&] { root.getDouble("bad"); }).find("cv.yaml:3"),
            std::string::npos);
}
