#include <gtest/gtest.h>

#include "quadvio/core/error.hpp"
#include "quadvio/core/trajectory_io.hpp"
#include "test_util.hpp"

using namespace quadvio;

TEST(TrajectoryIo, TumRoundTripIsExactAndDeterministic) {
  std::vector<StampedPose> poses;
  for (int i = 0; i < 20; ++i) {
    const double a = 0.1 * i;
    poses.push_back({1403715273262142976 + i * 50000000LL,
                     SE3(expSO3(Vec3(0.1 * a, -0.2 * a, a)), Vec3(a, 1.0 / (i + 1), -a * a))});
  }
  const auto dir = quadvio::test::scratchDir("tum");
  writeTum((dir / "a.tum").string(), poses);
  writeTum((dir / "b.tum").string(), poses);
  EXPECT_EQ(quadvio::test::readFile(dir / "a.tum"), quadvio::test::readFile(dir / "b.tum"));
  const auto back = readTum((dir / "a.tum").string());
  ASSERT_EQ(back.size(), poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    EXPECT_EQ(back[i].t_ns, poses[i].t_ns);
    EXPECT_EQ(back[i].T_W_B.translation(), poses[i].T_W_B.translation());  // bit-exact
    EXPECT_TRUE(back[i].T_W_B.isApprox(poses[i].T_W_B, 1e-15));
  }
  // evo's layout: "t x y z qx qy qz qw", seconds first.
  const std::string text = quadvio::test::readFile(dir / "a.tum");
  EXPECT_NE(text.find("\n1403715273.262142976 0 1 -0 0 -0 0 1\n"), std::string::npos) << text;
}

TEST(TrajectoryIo, ReadsOtherToolsFiles) {
  const auto dir = quadvio::test::scratchDir("tum_other");
  quadvio::test::writeFile(dir / "x.tum",
                           "# comment\n"
                           "1.5   0 0 0   0 0 0 1\n"
                           "2 1 2 3 0 0 0.7071067811865476 0.7071067811865476\n");
  const auto p = readTum((dir / "x.tum").string());
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0].t_ns, 1500000000);
  EXPECT_EQ(p[1].t_ns, 2000000000);  // integer seconds in TUM are seconds
  EXPECT_TRUE((p[1].T_W_B.quaternion() * Vec3::UnitX()).isApprox(Vec3::UnitY(), 1e-12));
}

TEST(TrajectoryIo, BadRowsNameTheLine) {
  const auto dir = quadvio::test::scratchDir("tum_bad");
  const auto expectError = [&](const std::string& text, const std::string& needle) {
    quadvio::test::writeFile(dir / "bad.tum", text);
    const std::string msg =
        quadvio::test::errorOf<DatasetError>([&] { readTum((dir / "bad.tum").string()); });
    EXPECT_NE(msg.find(needle), std::string::npos) << "for: " << text << "\n" << msg;
  };
  expectError("1 0 0 0 0 0 0 1\n2 0 0 0 0 0 1\n", "bad.tum:2: expected 8 columns");
  expectError("1 0 0 nan 0 0 0 1\n", "bad.tum:1: column 4");
  expectError("1 0 0 0 0 0 0 2\n", "bad.tum:1: quaternion is not unit");
  expectError("2 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n", "bad.tum:2: timestamp does not increase");
  expectError("x 0 0 0 0 0 0 1\n", "bad.tum:1: expected a time");
  EXPECT_THROW(readTum((dir / "none.tum").string()), DatasetError);
}
