#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <utility>
#include <vector>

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

void expectMessageHas(const std::string& msg, std::initializer_list<std::string> parts) {
  for (const std::string& part : parts) {
    EXPECT_NE(msg.find(part), std::string::npos) << "'" << part << "' not in: " << msg;
  }
}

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
  expectMessageHas(test::errorOf<ConfigError>([&] { imu.getDouble("accel_noise"); }),
                   {"test.yaml", "imu.accel_noise", "missing"});
}

TEST(Config, MistypedValueNamesTheLine) {
  const ConfigNode imu = ConfigNode::fromString(kYaml, "test.yaml").child("imu");
  expectMessageHas(test::errorOf<ConfigError>([&] { imu.getDouble("bad_number"); }),
                   {"test.yaml:6", "imu.bad_number", "'fast'"});
  const std::vector<std::pair<std::function<void()>, std::string>> cases = {
      {[&] { imu.getInt("gyro_noise"); }, "integer"},
      {[&] { imu.getBool("name"); }, "true or false"},
      {[&] { imu.getDoubleList("bad_list"); }, "element 2"},
      {[&] { imu.getDouble("inf"); }, "finite"},
      {[&] {
         imu.getChoice("name", {"a", "b"});
       },
       "one of a, b"},
      {[&] {
         imu.getChoiceOr("name", "a", {"a", "b"});
       },
       "one of a, b"},
      {[&] { imu.child("rate_hz"); }, "mapping"},
      {[&] { imu.childOrEmpty("rate_hz"); }, "mapping"},
  };
  for (const auto& [read, expected] : cases) {
    expectMessageHas(test::errorOf<ConfigError>(read), {expected});
  }
}

TEST(Config, OutOfRangeSaysTheRange) {
  const ConfigNode imu = ConfigNode::fromString(kYaml, "test.yaml").child("imu");
  expectMessageHas(test::errorOf<ConfigError>([&] { imu.getDouble("rate_hz", 1.0, 100.0); }),
                   {"[1, 100]", "200"});
  expectMessageHas(test::errorOf<ConfigError>([&] { imu.getInt("rate_hz", 0, 10); }),
                   {"in [0, 10]"});
}

// The option readers' key policy (docs/config.md, "Key policy") rests on these: an omitted key or
// section reads as the caller's default, a present one is checked in full.
TEST(Config, OmittedKeysAndSectionsTakeTheDefault) {
  const ConfigNode root = ConfigNode::fromString(kYaml, "test.yaml");
  const ConfigNode imu = root.child("imu");
  EXPECT_EQ(imu.getChoiceOr("missing", "b", {"a", "b"}), "b");
  EXPECT_EQ(imu.getChoiceOr("name", "x", {"adis16448", "x"}), "adis16448");
  const ConfigNode none = imu.childOrEmpty("filter");
  EXPECT_EQ(none.path(), "imu.filter");
  EXPECT_TRUE(none.keys().empty());
  EXPECT_NO_THROW(none.requireOnlyKeys({"cutoff_hz"}));
  EXPECT_EQ(none.getDoubleOr("cutoff_hz", 0.5, 0.0, 1.0), 0.5);
  expectMessageHas(test::errorOf<ConfigError>([&] { none.getDouble("cutoff_hz"); }),
                   {"imu.filter.cutoff_hz", "missing"});
  EXPECT_EQ(root.childOrEmpty("imu").getInt("rate_hz"), 200);

  const auto dir = test::scratchDir("section");
  const std::string path = (dir / "f.yaml").string();
  test::writeFile(path, "frontend:\n  tracker: {}\n");
  EXPECT_EQ(ConfigNode::loadFileSection(path, "frontend").keys(),
            std::vector<std::string>{"tracker"});
  EXPECT_TRUE(ConfigNode::loadFileSection(path, "frontend").child("tracker").keys().empty());
  test::writeFile(path, "# nothing set\n{}\n");
  EXPECT_TRUE(ConfigNode::loadFileSection(path, "frontend").keys().empty());
  test::writeFile(path, "frontend: {}\nfrontnd: {}\n");
  expectMessageHas(
      test::errorOf<ConfigError>([&] { ConfigNode::loadFileSection(path, "frontend"); }),
      {path + ":2", "'frontnd'", "unknown key"});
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
  expectMessageHas(test::errorOf<ConfigError>([&] { root.requireOnlyKeys({"rate_hz"}); }),
                   {"typo.yaml:2", "rtae_hz"});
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
