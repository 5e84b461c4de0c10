#include <gtest/gtest.h>

#include <filesystem>
#include <functional>

#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/asl_writer.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/core/image_io.hpp"
#include "test_util.hpp"

using namespace quadvio;

namespace {

AslWriterOptions options() {
  AslWriterOptions o;
  AslCameraCalibration c;
  c.camera_model = "pinhole";
  c.distortion_model = "radial-tangential";
  c.intrinsics = {400, 401, 188, 120};
  c.distortion = {-0.1, 0.01, 0.001, -0.002};
  c.width = 16;
  c.height = 8;
  c.rate_hz = 13;
  c.T_B_C = SE3(expSO3(Vec3(0.1, -0.2, 0.3)), Vec3(0.1, 0.175, 0.0));
  o.cam0 = c;
  c.T_B_C = SE3(expSO3(Vec3(0.1, -0.2, 0.3)), Vec3(0.1, -0.175, 0.0));
  o.cam1 = c;
  AslImuCalibration imu;
  imu.rate_hz = 200;
  imu.noise = {1.7e-4, 1.9e-5, 2e-3, 3e-3};
  o.imu = imu;
  o.range = true;
  return o;
}

void writeSmall(const std::string& dir, const AslWriterOptions& o = options(),
                const std::function<void(AslWriter&)>& more = {}) {
  AslWriter w(dir, o);
  for (int i = 0; i < 40; ++i) {
    ImuSample s;
    s.t_ns = i * 5000000LL;
    s.gyro_rad_s = Vec3(0.01 * i, -0.02, 1.0 / (i + 1));
    s.accel_m_s2 = Vec3(0.1, 0.2, 9.81);
    w.writeImu(s);
    GroundTruthSample g;
    g.t_ns = s.t_ns;
    g.T_W_B = SE3(expSO3(Vec3(0, 0, 0.01 * i)), Vec3(0.1 * i, 0, 1.5));
    g.v_W_m_s = Vec3(20, 0, 0);
    g.bias_gyro_rad_s = Vec3(1e-3, 0, 0);
    g.bias_accel_m_s2 = Vec3(0, 0.02, 0);
    w.writeGroundTruth(g);
    w.writeRange({s.t_ns, 1.45 + 0.001 * i, i % 7 != 3});
  }
  for (int k = 0; k < 3; ++k) {
    StereoFrame f;
    f.t_ns = k * 76923077LL;
    auto px =
        std::make_shared<std::vector<std::uint8_t>>(16 * 8, static_cast<std::uint8_t>(10 * k));
    f.left = f.right = GrayImage{16, 8, px};
    w.writeStereo(f);
  }
  if (more) more(w);
  w.close();
}

// options() with an extra camera "cam2" of width x height (cam0's calibration otherwise).
AslWriterOptions optionsWithCam2(int width, int height) {
  AslWriterOptions o = options();
  AslCameraCalibration down = *o.cam0;
  down.width = width;
  down.height = height;
  o.extra_cameras.push_back({"cam2", down});
  return o;
}

}  // namespace

TEST(AslWriter, WrittenFolderReadsBackCleanly) {
  const auto dir = quadvio::test::scratchDir("asl_out") / "ds";
  writeSmall(dir.string());
  AslReadOptions ro;
  ro.strict = true;
  ro.decode_images = true;
  const AslDataset ds = AslDataset::open(dir.string(), ro);
  EXPECT_TRUE(ds.report().problems.empty());
  EXPECT_EQ(ds.imu().size(), 40u);
  EXPECT_EQ(ds.groundTruth().size(), 40u);
  EXPECT_EQ(ds.ranges().size(), 40u);
  EXPECT_EQ(ds.stereoPairs().size(), 3u);
  EXPECT_FALSE(ds.ranges()[3].valid);
  EXPECT_DOUBLE_EQ(ds.ranges()[4].range_m, 1.45 + 0.004);
  EXPECT_EQ(ds.imu()[7].gyro_rad_s, Vec3(0.07, -0.02, 1.0 / 8));  // exact round trip
  EXPECT_TRUE(
      ds.groundTruth()[5].T_W_B.isApprox(SE3(expSO3(Vec3(0, 0, 0.05)), Vec3(0.5, 0, 1.5)), 1e-15));
  ASSERT_TRUE(ds.cam1Calibration());
  EXPECT_TRUE(ds.cam1Calibration()->T_B_C.isApprox(options().cam1->T_B_C, 1e-12));
  EXPECT_EQ(ds.cam0Calibration()->distortion, options().cam0->distortion);
  EXPECT_DOUBLE_EQ(ds.imuCalibration()->noise.accel_random_walk, 3e-3);
  EXPECT_EQ(ds.loadStereoFrame(2).left.at(3, 3), 20);
}

TEST(AslWriter, SameRecordsSameBytes) {
  const auto a = quadvio::test::scratchDir("asl_a") / "ds";
  const auto b = quadvio::test::scratchDir("asl_b") / "ds";
  writeSmall(a.string());
  writeSmall(b.string());
  for (const char* f :
       {"mav0/imu0/data.csv", "mav0/state_groundtruth_estimate0/data.csv", "mav0/cam0/sensor.yaml",
        "mav0/range0/data.csv", "mav0/cam1/data/76923077.png"}) {
    EXPECT_EQ(quadvio::test::readFile(a / f), quadvio::test::readFile(b / f)) << f;
  }
}

TEST(AslWriter, RefusesToOverwrite) {
  const auto dir = quadvio::test::scratchDir("asl_busy");
  quadvio::test::writeFile(dir / "something", "x");
  EXPECT_THROW(AslWriter(dir.string(), options()), Error);
}

TEST(AslWriter, ExtraCameraGetsItsOwnFolderAndTheDatasetStillReadsCleanly) {
  const auto dir = quadvio::test::scratchDir("asl_cam2") / "ds";
  const AslWriterOptions o = optionsWithCam2(4, 2);
  writeSmall(dir.string(), o, [](AslWriter& w) {
    auto px = std::make_shared<std::vector<std::uint8_t>>(
        std::vector<std::uint8_t>{0, 10, 20, 30, 40, 50, 60, 70});
    w.writeCamera("cam2", 123, GrayImage{4, 2, px});
    w.writeCamera("cam2", 456, GrayImage{4, 2, px});
    EXPECT_THROW(w.writeCamera("cam3", 1, GrayImage{4, 2, px}), Error);
  });
  EXPECT_EQ(quadvio::test::readFile(dir / "mav0/cam2/data.csv"),
            "#timestamp [ns],filename\n123,123.png\n456,456.png\n");
  const GrayImage img = readPngGray((dir / "mav0/cam2/data/456.png").string());
  ASSERT_EQ(img.width, 4);
  ASSERT_EQ(img.height, 2);
  EXPECT_EQ(img.at(3, 1), 70);  // x 3, y 1
  EXPECT_NE(quadvio::test::readFile(dir / "mav0/cam2/sensor.yaml").find("resolution: [4, 2]"),
            std::string::npos);
  AslReadOptions ro;
  ro.strict = true;
  const AslDataset ds = AslDataset::open(dir.string(), ro);
  EXPECT_TRUE(ds.report().problems.empty());
  EXPECT_EQ(ds.stereoPairs().size(), 3u);
}

// The colour downward camera (§6.3.3.1): cam2 keeps its colour (an RGB PNG, colour type 2 in
// the IHDR chunk), and the gray reader still reads it (libpng converts in linear light, so the
// gray is not the 8-bit luminance: red stays brighter than blue).
TEST(AslWriter, ColourCameraImagesStayColour) {
  const auto dir = quadvio::test::scratchDir("asl_cam2_rgb") / "ds";
  const AslWriterOptions o = optionsWithCam2(2, 1);
  writeSmall(dir.string(), o, [](AslWriter& w) {
    auto px = std::make_shared<std::vector<std::uint8_t>>(
        std::vector<std::uint8_t>{200, 20, 20, 20, 40, 200});  // red, blue
    w.writeCamera("cam2", 123, RgbImage{2, 1, px});
    EXPECT_THROW(w.writeCamera("cam2", 124, RgbImage{3, 1, px}), Error);  // inconsistent size
  });
  const std::string bytes = quadvio::test::readFile(dir / "mav0/cam2/data/123.png");
  ASSERT_GT(bytes.size(), 26u);
  EXPECT_EQ(bytes.substr(12, 4), "IHDR");
  EXPECT_EQ(static_cast<int>(bytes[24]), 8);  // bit depth
  EXPECT_EQ(static_cast<int>(bytes[25]), 2);  // colour type: RGB
  const GrayImage g = readPngGray((dir / "mav0/cam2/data/123.png").string());
  ASSERT_EQ(g.width, 2);
  EXPECT_GT(g.at(0, 0), g.at(1, 0));
  EXPECT_GT(g.at(1, 0), 20);
}

TEST(AslWriter, RejectsClashingExtraCameraNames) {
  for (const char* name : {"cam0", "", "a/b"}) {
    AslWriterOptions o = options();
    o.extra_cameras.push_back({name, *o.cam0});
    const auto dir = quadvio::test::scratchDir("asl_clash") / "ds";
    EXPECT_THROW(AslWriter(dir.string(), o), Error) << name;
    EXPECT_FALSE(std::filesystem::exists(dir)) << name;  // refused before creating anything
  }
}
