// The ASL reader on the two real recordings and on deliberately broken copies (the fault policy
// of docs/datasets.md).
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "asl_fixtures.hpp"
#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/error.hpp"
#include "test_util.hpp"

using namespace quadvio;
namespace fs = std::filesystem;
using quadvio::test::lineOf;
using quadvio::test::readFile;
using quadvio::test::replaceLine;
using quadvio::test::smallCopy;
using quadvio::test::writeFile;

namespace {

bool anyProblemContains(const AslReadReport& r, const std::string& needle) {
  for (const auto& p : r.problems)
    if (p.find(needle) != std::string::npos) return true;
  return false;
}

std::string errorOf(const std::string& dir, AslReadOptions o = {}) {
  try {
    AslDataset::open(dir, o);
  } catch (const DatasetError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(AslDataset, RealMicroRecording) {
  QUADVIO_REQUIRE_DATA(quadvio::test::microDataset());
  const AslDataset ds = AslDataset::open(quadvio::test::microDataset());
  EXPECT_EQ(ds.stereoPairs().size(), 95u);
  EXPECT_EQ(ds.imu().size(), 29120u);
  EXPECT_TRUE(ds.groundTruth().empty());
  EXPECT_FALSE(ds.hasGroundTruth());
  EXPECT_NEAR(ds.cameraRateHz(), 20.0, 0.01);
  EXPECT_NEAR(ds.imuRateHz(), 200.0, 0.1);
  EXPECT_EQ(ds.stereoPairs().front().t_ns, 1403715273262142976);
  EXPECT_EQ(ds.stereoPairs().back().t_ns, 1403715277962142976);
  // cam1/data.csv lists 4 images past the last pair that are not in the folder.
  EXPECT_EQ(ds.report().images_missing, 4);
  EXPECT_EQ(ds.report().frames_unmatched, 0);
  EXPECT_TRUE(anyProblemContains(ds.report(), "1403715278012143104.png"));
  EXPECT_TRUE(anyProblemContains(ds.report(), "cam1/data.csv: 4 listed image(s) missing"));
  // First IMU row, as written in the file.
  EXPECT_EQ(ds.imu().front().t_ns, 1403715273262142976);
  EXPECT_DOUBLE_EQ(ds.imu().front().accel_m_s2.x(), 9.0874956666666655);
  EXPECT_DOUBLE_EQ(ds.imu().front().gyro_rad_s.z(), 0.07749261878854824);
  // Calibration from sensor.yaml.
  ASSERT_TRUE(ds.cam0Calibration() && ds.cam1Calibration() && ds.imuCalibration());
  EXPECT_EQ(ds.cam0Calibration()->width, 752);
  EXPECT_DOUBLE_EQ(ds.cam0Calibration()->intrinsics[0], 458.654);
  EXPECT_DOUBLE_EQ(ds.cam0Calibration()->distortion[0], -0.28340811);
  EXPECT_NEAR(ds.cam0Calibration()->T_B_C.translation().x(), -0.0216401454975, 1e-12);
  EXPECT_DOUBLE_EQ(ds.imuCalibration()->noise.gyro_noise_density, 1.6968e-04);
  EXPECT_DOUBLE_EQ(ds.imuCalibration()->noise.accel_random_walk, 3.0e-3);
  // Images decode at their calibrated size.
  const StereoFrame f = ds.loadStereoFrame(0);
  EXPECT_EQ(f.left.width, 752);
  EXPECT_EQ(f.right.height, 480);
  EXPECT_EQ(f.left.pixels->size(), 752u * 480u);
}

TEST(AslDataset, RealMicroStrictModeStopsOnMissingImages) {
  QUADVIO_REQUIRE_DATA(quadvio::test::microDataset());
  AslReadOptions o;
  o.strict = true;
  const std::string msg = errorOf(quadvio::test::microDataset(), o);
  EXPECT_NE(msg.find("cam1/data.csv:97"), std::string::npos) << msg;
  EXPECT_NE(msg.find("missing"), std::string::npos) << msg;
}

TEST(AslDataset, RealImuWithGroundTruth) {
  QUADVIO_REQUIRE_DATA(quadvio::test::imuGtDataset());
  const AslDataset ds = AslDataset::open(quadvio::test::imuGtDataset());
  EXPECT_EQ(ds.imu().size(), 7999u);
  ASSERT_EQ(ds.groundTruth().size(), 3340u);
  EXPECT_TRUE(ds.stereoPairs().empty());
  EXPECT_NEAR(ds.imuRateHz(), 200.0, 0.1);
  EXPECT_TRUE(ds.report().imu_gaps.empty());
  const GroundTruthSample& g = ds.groundTruth().front();
  EXPECT_EQ(g.t_ns, 1403715524922140000);
  EXPECT_TRUE(g.T_W_B.translation().isApprox(Vec3(0.515292, 1.996597, 0.971028)));
  // Quaternion columns are w x y z.
  EXPECT_NEAR(g.T_W_B.quaternion().w(), 0.161869, 1e-5);
  EXPECT_NEAR(g.T_W_B.quaternion().x(), 0.790012, 1e-5);
  ASSERT_TRUE(g.v_W_m_s && g.bias_gyro_rad_s && g.bias_accel_m_s2);
  EXPECT_DOUBLE_EQ(g.v_W_m_s->x(), -0.006748);
  EXPECT_DOUBLE_EQ(g.bias_gyro_rad_s->z(), 0.075806);
  EXPECT_DOUBLE_EQ(g.bias_accel_m_s2->z(), 0.093086);
}

TEST(AslDataset, SmallCopyIsClean) {
  QUADVIO_REQUIRE_DATA(quadvio::test::microDataset());
  const fs::path dir = smallCopy("clean");
  AslReadOptions o;
  o.strict = true;
  o.decode_images = true;
  const AslDataset ds = AslDataset::open(dir.string(), o);
  EXPECT_EQ(ds.stereoPairs().size(), 4u);
  EXPECT_EQ(ds.imu().size(), 41u);
  EXPECT_TRUE(ds.report().problems.empty());
}

TEST(AslDataset, TruncatedFinalRowIsSkippedAndCounted) {
  QUADVIO_REQUIRE_DATA(quadvio::test::microDataset());
  const fs::path dir = smallCopy("trunc");
  const fs::path csv = dir / "mav0/imu0/data.csv";
  std::string text = readFile(csv);
  text.resize(text.size() - 40);  // cut the last row mid-way, as a recording stopped mid-write
  writeFile(csv, text);
  const AslDataset ds = AslDataset::open(dir.string());
  EXPECT_EQ(ds.imu().size(), 40u);
  EXPECT_EQ(ds.report().rows_truncated, 1);
  EXPECT_TRUE(anyProblemContains(ds.report(), "data.csv:42: truncated final row"));
  AslReadOptions strict;
  strict.strict = true;
  EXPECT_NE(errorOf(dir.string(), strict).find("truncated"), std::string::npos);
}

TEST(AslDataset, TruncatedRowInsideTheFileIsAnError) {
  QUADVIO_REQUIRE_DATA(quadvio::test::microDataset());
  const fs::path dir = smallCopy("trunc_mid");
  const fs::path csv = dir / "mav0/imu0/data.csv";
  replaceLine(csv, 10, lineOf(csv, 10).substr(0, 30));
  const std::string msg = errorOf(dir.string());
  EXPECT_NE(msg.find("imu0/data.csv:10: expected 7 columns, got 2"), std::string::npos) << msg;
}

TEST(AslDataset, NonFiniteValueIsSkippedAndCounted) {
  QUADVIO_REQUIRE_DATA(quadvio::test::microDataset());
  const fs::path dir = smallCopy("nan");
  const fs::path csv = dir / "mav0/imu0/data.csv";
  std::string row = lineOf(csv, 5);
  row = row.substr(0, row.rfind(',')) + ",nan";
  replaceLine(csv, 5, row);
  replaceLine(csv, 7, lineOf(csv, 7).substr(0, lineOf(csv, 7).find(',')) + ",inf,0,0,0,0,9.8");
  const AslDataset ds = AslDataset::open(dir.string());
  EXPECT_EQ(ds.imu().size(), 39u);
  EXPECT_EQ(ds.report().rows_nonfinite, 2);
  EXPECT_TRUE(anyProblemContains(ds.report(), "2 row(s) with NaN/Inf skipped (first at line 5)"));
  for (const auto& s : ds.imu()) EXPECT_TRUE(s.accel_m_s2.allFinite() && s.gyro_rad_s.allFinite());
  AslReadOptions strict;
  strict.strict = true;
  EXPECT_NE(errorOf(dir.string(), strict).find("data.csv:5: non-finite"), std::string::npos);
}

TEST(AslDataset, RowsWhoseTimeDoesNotIncreaseAreSkippedCountedAndNamed) {
  // A logger that writes a sample twice, or rows out of time order: the row is skipped and
  // counted (duplicate vs out of order), the problem names the file and line; strict: an error.
  QUADVIO_REQUIRE_DATA(quadvio::test::microDataset());
  const fs::path dir = smallCopy("backwards");
  const fs::path csv = dir / "mav0/imu0/data.csv";
  const size_t n = AslDataset::open(dir.string()).imu().size();
  const std::string l3 = lineOf(csv, 3), l4 = lineOf(csv, 4);
  replaceLine(csv, 3, l4);
  replaceLine(csv, 4, l3);
  {
    const AslDataset ds = AslDataset::open(dir.string());
    EXPECT_EQ(ds.imu().size(), n - 1);  // line 4 (now the earlier sample) is skipped
    EXPECT_EQ(ds.report().rows_out_of_order, 1);
    EXPECT_EQ(ds.report().rows_duplicate, 0);
    EXPECT_TRUE(anyProblemContains(ds.report(), "imu0/data.csv:4: timestamp"));
    EXPECT_TRUE(anyProblemContains(ds.report(), "does not increase"));
    for (size_t k = 1; k < ds.imu().size(); ++k) EXPECT_GT(ds.imu()[k].t_ns, ds.imu()[k - 1].t_ns);
  }
  AslReadOptions strict;
  strict.strict = true;
  const std::string msg = errorOf(dir.string(), strict);
  EXPECT_NE(msg.find("imu0/data.csv:4: timestamp"), std::string::npos) << msg;
  EXPECT_NE(msg.find("does not increase"), std::string::npos) << msg;
  // A row written twice: a duplicate.
  replaceLine(csv, 3, l3 + "\n" + l3);
  replaceLine(csv, 5, l4);
  {
    const AslDataset ds = AslDataset::open(dir.string());
    EXPECT_EQ(ds.imu().size(), n);
    EXPECT_EQ(ds.report().rows_duplicate, 1);
    EXPECT_EQ(ds.report().rows_out_of_order, 0);
    EXPECT_TRUE(anyProblemContains(ds.report(), "a repeated row")) << ds.report().problems.size();
  }
  EXPECT_NE(errorOf(dir.string(), strict).find("does not increase"), std::string::npos);
}

TEST(AslDataset, MissingImageSkipsThePairAndSaysWhich) {
  QUADVIO_REQUIRE_DATA(quadvio::test::microDataset());
  const fs::path dir = smallCopy("missing_img");
  const fs::path img = dir / "mav0/cam0/data/1403715273312143104.png";
  fs::remove(img);
  const AslDataset ds = AslDataset::open(dir.string());
  EXPECT_EQ(ds.stereoPairs().size(), 3u);
  EXPECT_EQ(ds.report().images_missing, 1);
  EXPECT_EQ(ds.report().frames_unmatched, 1);  // its cam1 partner is left alone
  EXPECT_TRUE(anyProblemContains(ds.report(), "1403715273312143104.png"));
  for (const auto& p : ds.stereoPairs()) EXPECT_NE(p.t_ns, 1403715273312143104);
}

TEST(AslDataset, EmptyFileIsAnError) {
  QUADVIO_REQUIRE_DATA(quadvio::test::microDataset());
  const fs::path dir = smallCopy("empty");
  writeFile(dir / "mav0/imu0/data.csv", "");
  const std::string msg = errorOf(dir.string());
  EXPECT_NE(msg.find("imu0/data.csv: empty file"), std::string::npos) << msg;
  // A header alone is not an error, but it is reported.
  writeFile(dir / "mav0/imu0/data.csv", "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n");
  const AslDataset ds = AslDataset::open(dir.string());
  EXPECT_TRUE(ds.imu().empty());
  EXPECT_TRUE(anyProblemContains(ds.report(), "imu0/data.csv: no samples"));
}

TEST(AslDataset, GarbageBytesAreAnError) {
  QUADVIO_REQUIRE_DATA(quadvio::test::microDataset());
  const fs::path dir = smallCopy("garbage");
  std::mt19937 rng(1);
  std::string junk =
      lineOf(dir / "mav0/imu0/data.csv", 1) + "\n" + lineOf(dir / "mav0/imu0/data.csv", 2) + "\n";
  for (int i = 0; i < 512; ++i) junk.push_back(static_cast<char>(rng() & 0xff));
  writeFile(dir / "mav0/imu0/data.csv", junk);
  const std::string msg = errorOf(dir.string());
  EXPECT_NE(msg.find("imu0/data.csv:3: binary data"), std::string::npos) << msg;
}

TEST(AslDataset, UndecodablePngIsSkippedAndCounted) {
  QUADVIO_REQUIRE_DATA(quadvio::test::microDataset());
  const fs::path dir = smallCopy("bad_png");
  // One image that is not a PNG at all, one whose pixel data is cut off.
  writeFile(dir / "mav0/cam1/data/1403715273362142976.png", "this is not a png file at all");
  const fs::path cut = dir / "mav0/cam0/data/1403715273412143104.png";
  std::string png = readFile(cut);
  png.resize(png.size() / 2);
  writeFile(cut, png);

  // Header check only: the fake is caught at once, the cut one when its pair is loaded.
  AslReadOptions fast;
  const AslDataset ds = AslDataset::open(dir.string(), fast);
  EXPECT_EQ(ds.report().images_undecodable, 1);
  EXPECT_TRUE(anyProblemContains(ds.report(), "not a PNG"));
  ASSERT_EQ(ds.stereoPairs().size(), 3u);
  EXPECT_THROW(ds.loadStereoFrame(2), DatasetError);
  try {
    ds.loadStereoFrame(2);
  } catch (const DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find("1403715273412143104.png"), std::string::npos);
  }
  // Full decode while opening: both are skipped.
  AslReadOptions full;
  full.decode_images = true;
  const AslDataset ds2 = AslDataset::open(dir.string(), full);
  EXPECT_EQ(ds2.report().images_undecodable, 2);
  EXPECT_EQ(ds2.stereoPairs().size(), 2u);
  for (size_t i = 0; i < ds2.stereoPairs().size(); ++i) EXPECT_NO_THROW(ds2.loadStereoFrame(i));
}

TEST(AslDataset, StereoPairsMatchWithinTolerance) {
  QUADVIO_REQUIRE_DATA(quadvio::test::microDataset());
  const fs::path dir = smallCopy("stereo_tol");
  // Move one cam1 stamp by 0.4 ms (still a pair) and another by 5 ms (no pair).
  const fs::path csv = dir / "mav0/cam1/data.csv";
  const std::string l2 = lineOf(csv, 2), l3 = lineOf(csv, 3);
  const auto shift = [](const std::string& l, long long d) {
    const long long t = std::stoll(l.substr(0, l.find(',')));
    return std::to_string(t + d) + l.substr(l.find(','));
  };
  replaceLine(csv, 2, shift(l2, 400000));
  replaceLine(csv, 3, shift(l3, 5000000));
  const AslDataset ds = AslDataset::open(dir.string());
  EXPECT_EQ(ds.stereoPairs().size(), 3u);
  EXPECT_EQ(ds.stereoPairs()[0].right_t_ns - ds.stereoPairs()[0].t_ns, 400000);
  EXPECT_EQ(ds.report().frames_unmatched, 2);
  EXPECT_TRUE(anyProblemContains(ds.report(), "1 cam0 and 1 cam1"));
}

TEST(AslDataset, ImuGapsAreFlaggedAndDataKept) {
  QUADVIO_REQUIRE_DATA(quadvio::test::microDataset());
  const fs::path dir = smallCopy("gap");
  const fs::path csv = dir / "mav0/imu0/data.csv";
  std::istringstream in(readFile(csv));
  std::string line, out;
  for (int i = 1; std::getline(in, line); ++i)
    if (i < 10 || i > 14) out += line + "\n";  // drop 5 samples: a 30 ms hole
  writeFile(csv, out);
  const AslDataset ds = AslDataset::open(dir.string());
  EXPECT_EQ(ds.imu().size(), 36u);
  ASSERT_EQ(ds.report().imu_gaps.size(), 1u);
  EXPECT_NEAR(toSeconds(ds.report().imu_gaps[0].length_ns), 0.030, 1e-4);
  EXPECT_TRUE(anyProblemContains(ds.report(), "imu0: 1 gap(s)"));
}

TEST(AslDataset, GroundTruthEightColumnsDecimalSecondsAndSpaces) {
  const fs::path dir = quadvio::test::scratchDir("gt8") / "mav0";
  fs::create_directories(dir / "state_groundtruth_estimate0");
  writeFile(dir / "state_groundtruth_estimate0/data.csv",
            "#timestamp [s], p_x, p_y, p_z, q_w, q_x, q_y, q_z\n"
            "1403715524.922140000, 1.0, 2.0, 3.0, 1.0, 0.0, 0.0, 0.0\n"
            "1403715524.947140000, 1.5, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0\r\n");
  const AslDataset ds = AslDataset::open(dir.parent_path().string());
  ASSERT_EQ(ds.groundTruth().size(), 2u);
  EXPECT_EQ(ds.groundTruth()[0].t_ns, 1403715524922140000);
  EXPECT_EQ(ds.groundTruth()[1].t_ns - ds.groundTruth()[0].t_ns, 25000000);
  EXPECT_FALSE(ds.groundTruth()[0].v_W_m_s.has_value());
  EXPECT_NEAR(ds.groundTruth()[1].T_W_B.quaternion().z(), 1.0, 1e-12);
  // A non-unit quaternion is an error naming the line.
  writeFile(dir / "state_groundtruth_estimate0/data.csv",
            "1, 0, 0, 0, 1, 0, 0, 0\n2, 0, 0, 0, 2, 0, 0, 0\n");
  EXPECT_NE(errorOf(dir.parent_path().string()).find("data.csv:2: quaternion is not unit"),
            std::string::npos);
}

TEST(AslDataset, NotADatasetIsAnError) {
  const fs::path dir = quadvio::test::scratchDir("not_asl");
  EXPECT_NE(errorOf(dir.string()).find("no ASL sensor folders"), std::string::npos);
  EXPECT_NE(errorOf((dir / "nope").string()).find("not a folder"), std::string::npos);
  // A sensor folder without its data.csv.
  fs::create_directories(dir / "mav0/imu0");
  EXPECT_NE(errorOf(dir.string()).find("imu0/data.csv: cannot open"), std::string::npos);
}

TEST(AslDataset, BadSensorYamlNamesTheKey) {
  QUADVIO_REQUIRE_DATA(quadvio::test::microDataset());
  const fs::path dir = smallCopy("bad_yaml");
  const fs::path yaml = dir / "mav0/cam0/sensor.yaml";
  std::string text = readFile(yaml);
  text.replace(text.find("rate_hz: 20"), 11, "rate_hz: twenty");
  writeFile(yaml, text);
  try {
    AslDataset::open(dir.string());
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("cam0/sensor.yaml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'rate_hz'"), std::string::npos) << e.what();
  }
}
