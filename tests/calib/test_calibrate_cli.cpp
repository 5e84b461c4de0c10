// `quadvio calibrate` as a user runs it: OpenCV's sample pairs, a single camera, and the bad
// inputs of issue 3 (no board, too few views, fronto-parallel views, mismatched counts,
// unreadable files), each a message naming the images and a non-zero exit, never a signal.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "apps/cli_runner.hpp"
#include "quadvio/calib/rig_io.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using namespace quadvio;

namespace {

using Result = test::CliResult;

// `quadvio calibrate ARGS`, with the sample board's options unless ARGS give --board or --help.
Result run(const std::string& args) {
  const bool own =
      args.find("--board") != std::string::npos || args.find("--help") != std::string::npos;
  return test::runCli("calibrate " + std::string(own ? "" : "--board 9x6 --square 0.025 ") + args);
}

std::string samples() {
  return test::opencvSamples();
}

void expectFailure(const Result& r, const std::vector<std::string>& needles) {
  EXPECT_EQ(r.signal, 0) << r.output;
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("quadvio: error:"), std::string::npos) << r.output;
  for (const auto& n : needles)
    EXPECT_NE(r.output.find(n), std::string::npos) << n << "\n" << r.output;
}

// A synthetic 9x6-inner-corner board image, parallel to the image plane, shifted by (dx, dy).
void writeFlatBoard(const fs::path& p, int dx, int dy) {
  cv::Mat img(480, 640, CV_8UC1, cv::Scalar(255));
  const int s = 40, x0 = 100 + dx, y0 = 80 + dy;
  for (int r = 0; r < 7; ++r)
    for (int c = 0; c < 10; ++c)
      if ((r + c) % 2 == 0)
        cv::rectangle(img, cv::Rect(x0 + c * s, y0 + r * s, s, s), 0, cv::FILLED);
  cv::GaussianBlur(img, img, cv::Size(3, 3), 0.8);
  cv::imwrite(p.string(), img);
}

}  // namespace

TEST(CalibrateCli, BoardAndSquareAreRequired) {
  const Result r = run("--board 9x6 --left x.jpg --out x.yaml");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("--square"), std::string::npos) << r.output;
}

TEST(CalibrateCli, Help) {
  const Result r = run("--help");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  for (const char* opt : {"--left", "--right", "--board", "--square", "--out", "--model", "--alpha",
                          "--report", "--json"})
    EXPECT_NE(r.output.find(opt), std::string::npos) << opt;
}

TEST(CalibrateCli, OpenCvSamplePairs) {
  QUADVIO_REQUIRE_DATA(samples() + "/left01.jpg");
  const fs::path dir = test::scratchDir("stereo");
  const Result r =
      run("--left '" + samples() + "/left*[0-9].jpg' --right '" + samples() +
          "/right*[0-9].jpg' --board 9x6 --square 0.025 --out " + (dir / "rig.yaml").string() +
          " --report " + (dir / "report").string() + " --json " + (dir / "cal.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("left01.jpg: board found"), std::string::npos);
  EXPECT_NE(r.output.find("Overall RMS"), std::string::npos);
  EXPECT_NE(r.output.find("+-"), std::string::npos);
  const auto j = nlohmann::json::parse(test::readFile(dir / "cal.json"));
  for (const char* k : {"views_used", "views_rejected", "left_rms_px", "right_rms_px",
                        "stereo_rms_px", "rect_median_abs_dy_px"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["views_used"].get<int>() + j["views_rejected"].get<int>(), 13);
  EXPECT_LT(j["stereo_rms_px"].get<double>(), 0.5);
  EXPECT_LT(j["rect_median_abs_dy_px"].get<double>(), 0.2);
  std::printf(
      "calibrate on the OpenCV samples: views_used %d, stereo_rms_px %.5f, "
      "rect_median_abs_dy_px %.5f\n",
      j["views_used"].get<int>(), j["stereo_rms_px"].get<double>(),
      j["rect_median_abs_dy_px"].get<double>());
  const calib::StereoRig rig = calib::loadStereoRig((dir / "rig.yaml").string());
  ASSERT_TRUE(rig.rectification.has_value());
  EXPECT_EQ(rig.cam0.width, 640);
  EXPECT_TRUE(fs::exists(dir / "report" / "view_errors.png"));
  EXPECT_TRUE(fs::exists(dir / "report" / "rectified_left01.png"));
  const cv::Mat pair = cv::imread((dir / "report" / "rectified_left01.png").string());
  EXPECT_EQ(pair.cols, 1280);
  EXPECT_GT(cv::mean(pair)[0], 20.0);  // not a black image
}

TEST(CalibrateCli, SingleCamera) {
  QUADVIO_REQUIRE_DATA(samples() + "/left01.jpg");
  const fs::path dir = test::scratchDir("mono");
  const Result r = run("--left '" + samples() + "/left0*.jpg' --model radtan5 --out " +
                       (dir / "cam.yaml").string() + " --json " + (dir / "cal.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("k3"), std::string::npos);
  const calib::PinholeRadtan c = calib::loadCamera((dir / "cam.yaml").string());
  EXPECT_NEAR(c.fx, 535.0, 15.0);
  const auto j = nlohmann::json::parse(test::readFile(dir / "cal.json"));
  EXPECT_TRUE(j["stereo_rms_px"].is_null());
}

TEST(CalibrateCli, NoBoardInAnyImage) {
  QUADVIO_REQUIRE_DATA(samples() + "/baboon.jpg");
  const Result r = run("--left '" + samples() + "/b[au]*.jpg' --out /tmp/never.yaml");
  expectFailure(r, {"baboon.jpg: board not found", "butterfly.jpg", "at least 3"});
}

TEST(CalibrateCli, TooFewUsableViews) {
  QUADVIO_REQUIRE_DATA(samples() + "/left01.jpg");
  const Result r = run("--left '" + samples() + "/left0[12].jpg' --right '" + samples() +
                       "/right0[12].jpg' --out /tmp/never.yaml");
  expectFailure(r, {"only 2 of 2 pairs", "left01.jpg+right01.jpg"});
}

TEST(CalibrateCli, FrontoParallelViews) {
  const fs::path dir = test::scratchDir("flat");
  for (int i = 0; i < 5; ++i)
    writeFlatBoard(dir / ("flat" + std::to_string(i) + ".png"), 7 * i, 5 * i);
  const Result r =
      run("--left '" + (dir / "flat*.png").string() + "' --out " + (dir / "cam.yaml").string());
  expectFailure(r, {"fronto-parallel", "flat0.png"});
}

TEST(CalibrateCli, MismatchedCounts) {
  QUADVIO_REQUIRE_DATA(samples() + "/left01.jpg");
  const Result r = run("--left '" + samples() + "/left*[0-9].jpg' --right '" + samples() +
                       "/right0*.jpg' --out /tmp/never.yaml");
  expectFailure(r, {"--left matches 13 images but --right 9", "left14.jpg  (none)"});
}

TEST(CalibrateCli, UnreadableFiles) {
  QUADVIO_REQUIRE_DATA(samples() + "/left01.jpg");
  const fs::path dir = test::scratchDir("unreadable");
  test::writeFile(dir / "img0.jpg", "not a jpeg");
  test::writeFile(dir / "img1.jpg", "");
  Result r = run("--left '" + (dir / "img*.jpg").string() + "' --out /tmp/never.yaml");
  expectFailure(r, {"img0.jpg: cannot read image", "img1.jpg: cannot read image"});
  // Among good images, an unreadable one is reported and skipped.
  for (const char* n : {"left01.jpg", "left03.jpg", "left04.jpg", "left05.jpg"})
    fs::copy_file(samples() + "/" + n, dir / (std::string("img_") + n));
  r = run("--left '" + (dir / "img*.jpg").string() + "' --out " + (dir / "cam.yaml").string());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("img0.jpg: cannot read image"), std::string::npos) << r.output;
  // A pattern that matches nothing.
  expectFailure(run("--left '/nonexistent/*.jpg' --out /tmp/never.yaml"),
                {"/nonexistent/*.jpg': no file matches"});
  // A bad board size.
  expectFailure(
      run("--left '" + (dir / "img*.jpg").string() + "' --board 9by6 --square 0.025 --out x.yaml"),
      {"9by6"});
}
