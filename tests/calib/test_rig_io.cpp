#include <gtest/gtest.h>

#include "quadvio/calib/epipolar.hpp"
#include "quadvio/calib/rectify.hpp"
#include "quadvio/calib/rig_io.hpp"
#include "quadvio/core/error.hpp"
#include "test_util.hpp"

using namespace quadvio;
using namespace quadvio::calib;

namespace {

std::string rigDir() {
  return std::string(QUADVIO_SOURCE_DIR) + "/config/rigs";
}
std::string eurocCam(int i) {
  return quadvio::test::microDataset() + "/mav0/cam" + std::to_string(i) + "/sensor.yaml";
}

StereoRig sampleRig() {
  StereoRig r;
  r.cam0.fx = 400.125, r.cam0.fy = 401.5, r.cam0.cx = 320.25, r.cam0.cy = 241.0, r.cam0.skew = 0.5;
  r.cam0.k1 = -0.2, r.cam0.k2 = 0.05, r.cam0.p1 = 1e-4, r.cam0.p2 = -2e-4, r.cam0.k3 = 0.001;
  r.cam0.width = 640, r.cam0.height = 480;
  r.cam1 = r.cam0;
  r.cam1.fx = 399.0;
  r.T_C0_C1 = SE3(expSO3(Vec3(0.01, -0.02, 0.003)), Vec3(0.12, 0.001, -0.002));
  r.T_B_C0 = SE3(expSO3(Vec3(1.2, -0.3, 0.7)), Vec3(0.05, -0.01, 0.02));
  return r;
}

void expectSameCamera(const PinholeRadtan& a, const PinholeRadtan& b, double tol) {
  EXPECT_LE((a.intrinsics() - b.intrinsics()).norm(), tol);
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
}

std::string replaceOnce(std::string s, const std::string& from, const std::string& to) {
  const size_t p = s.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  if (p != std::string::npos) s.replace(p, from.size(), to);
  return s;
}

}  // namespace

TEST(RigIo, SaveThenLoadIsExact) {
  StereoRig r = sampleRig();
  r.rectification = rectifyBouguet(r, 0.3);
  const auto dir = quadvio::test::scratchDir("rig");
  const std::string path = (dir / "rig.yaml").string();
  saveStereoRig(path, r);
  const StereoRig b = loadStereoRig(path);
  expectSameCamera(r.cam0, b.cam0, 0.0);
  expectSameCamera(r.cam1, b.cam1, 0.0);
  EXPECT_TRUE(b.T_C0_C1.isApprox(r.T_C0_C1, 1e-15));
  EXPECT_TRUE(b.T_B_C0.isApprox(r.T_B_C0, 1e-15));
  ASSERT_TRUE(b.rectification.has_value());
  EXPECT_EQ((b.rectification->P1 - r.rectification->P1).norm(), 0.0);
  EXPECT_EQ((b.rectification->Q - r.rectification->Q).norm(), 0.0);
  EXPECT_EQ(b.rectification->roi1.width, r.rectification->roi1.width);
  EXPECT_DOUBLE_EQ(b.rectification->alpha, 0.3);
}

TEST(RigIo, StrictKeysNameFileLineAndKey) {
  const std::string good = stereoRigToYaml(sampleRig());
  EXPECT_NO_THROW(stereoRigFromYaml(good, "rig.yaml"));
  auto message = [](const std::string& text) {
    try {
      stereoRigFromYaml(text, "bad_rig.yaml");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // A misspelt key.
  std::string m = message(replaceOnce(good, "skew:", "skwe:"));
  EXPECT_NE(m.find("bad_rig.yaml"), std::string::npos) << m;
  EXPECT_NE(m.find("skwe"), std::string::npos) << m;
  // A missing key.
  m = message(replaceOnce(good, "T_B_C0:", "T_B_CX:"));
  EXPECT_NE(m.find("T_B"), std::string::npos) << m;
  // A wrong-length distortion list.
  m = message(replaceOnce(good, "distortion: [-0.2, 0.05, 0.0001,", "distortion: ["));
  EXPECT_NE(m.find("cam0.distortion"), std::string::npos) << m;
  // A non-rigid transform.
  m = message(replaceOnce(good, "T_C0_C1: [", "T_C0_C1: [2.0, "));
  EXPECT_NE(m.find("T_C0_C1"), std::string::npos) << m;
  // A negative focal length.
  m = message(replaceOnce(good, "intrinsics: [400.125", "intrinsics: [-400.125"));
  EXPECT_NE(m.find("cam0.intrinsics"), std::string::npos) << m;
  EXPECT_NE(m.find("bad_rig.yaml:6"), std::string::npos) << m;  // file:line
  // An unknown model.
  m = message(replaceOnce(good, "model: pinhole-radtan", "model: fisheye"));
  EXPECT_NE(m.find("cam0.model"), std::string::npos) << m;
}

TEST(RigIo, ShippedRigsLoad) {
  const StereoRig book = loadStereoRig(rigDir() + "/book_uEye_stereo.yaml");
  EXPECT_EQ(book.cam0.width, 376);
  EXPECT_EQ(book.cam0.height, 240);
  EXPECT_DOUBLE_EQ(book.cam0.fx, 369.30485);    // (5.31)
  EXPECT_DOUBLE_EQ(book.cam1.cx, 200.22282);    // (5.32)
  EXPECT_NEAR(book.baselineM(), 0.3555, 1e-3);  // |T| of (5.34), 35 cm
  // The file's rig gives the book's E (5.35) (T in mm) to R's printed precision.
  const SE3 T_C1_C0 = book.T_C0_C1.inverse();
  const Mat3 E = essentialMatrixBook(T_C1_C0.rotationMatrix(), 1000.0 * T_C1_C0.translation());
  Mat3 Eb;
  Eb << 0.6175, 47.2370, 11.4110, -19.4754, 6.4582, 354.8174, -9.7339, -352.2883, 7.5109;
  EXPECT_LT((E - Eb).cwiseAbs().maxCoeff(), 0.04);
  // (7.4): the left camera 17.5 cm left of and 10 cm above the body centre, looking forward.
  EXPECT_TRUE(book.T_B_C0.translation().isApprox(Vec3(0, 0.175, 0.10), 1e-12));
  EXPECT_TRUE((book.T_B_C0.rotationMatrix() * Vec3::UnitZ()).isApprox(Vec3::UnitX(), 1e-12));
  // The right camera sits to the right (-y_B) of the left one.
  EXPECT_LT(book.T_B_C1().translation().y(), -0.15);

  const StereoRig euroc = loadStereoRig(rigDir() + "/euroc.yaml");
  EXPECT_EQ(euroc.cam0.width, 752);
  EXPECT_NEAR(euroc.baselineM(), 0.110, 0.001);
}

TEST(RigIo, EurocImportMatchesShippedFile) {
  QUADVIO_REQUIRE_DATA(eurocCam(0));
  const StereoRig r = importEurocRig(eurocCam(0), eurocCam(1));
  const StereoRig shipped = loadStereoRig(rigDir() + "/euroc.yaml");
  expectSameCamera(r.cam0, shipped.cam0, 1e-12);
  expectSameCamera(r.cam1, shipped.cam1, 1e-12);
  EXPECT_TRUE(r.T_C0_C1.isApprox(shipped.T_C0_C1, 1e-12));
  EXPECT_TRUE(r.T_B_C0.isApprox(shipped.T_B_C0, 1e-12));
  EXPECT_DOUBLE_EQ(r.cam1.fx, 457.587);
  // T_B_C1 back through the rig equals cam1's T_BS.
  SE3 T_B_C1;
  cameraFromAslYaml(eurocCam(1), &T_B_C1);
  EXPECT_TRUE(r.T_B_C1().isApprox(T_B_C1, 1e-12));
}

TEST(RigIo, AslAndKalibrExportImportRoundTrip) {
  StereoRig r = sampleRig();
  r.cam0.skew = r.cam0.k3 = r.cam1.skew = r.cam1.k3 = 0.0;
  const auto dir = quadvio::test::scratchDir("export");
  exportAslCameraYaml((dir / "cam0.yaml").string(), r.cam0, r.T_B_C0, 20.0, "left");
  exportAslCameraYaml((dir / "cam1.yaml").string(), r.cam1, r.T_B_C1(), 20.0, "right");
  const StereoRig a = importEurocRig((dir / "cam0.yaml").string(), (dir / "cam1.yaml").string());
  expectSameCamera(a.cam0, r.cam0, 1e-12);
  EXPECT_TRUE(a.T_C0_C1.isApprox(r.T_C0_C1, 1e-12));
  EXPECT_TRUE(a.T_B_C0.isApprox(r.T_B_C0, 1e-12));

  exportKalibrCamchain((dir / "camchain.yaml").string(), r);
  const StereoRig k = importKalibrCamchain((dir / "camchain.yaml").string());
  expectSameCamera(k.cam1, r.cam1, 1e-12);
  EXPECT_TRUE(k.T_C0_C1.isApprox(r.T_C0_C1, 1e-12));
  EXPECT_TRUE(k.T_B_C0.isApprox(r.T_B_C0, 1e-12));

  // Formats that cannot hold skew or k3 refuse instead of dropping them.
  EXPECT_THROW(exportKalibrCamchain((dir / "x.yaml").string(), sampleRig()), Error);
}

TEST(RigIo, KalibrCamchainWithoutImu) {
  const auto dir = quadvio::test::scratchDir("kalibr");
  // A camera-only camchain as kalibr_calibrate_cameras writes it (T_cn_cnm1 = T_C1_C0).
  quadvio::test::writeFile(dir / "camchain.yaml", R"(cam0:
  cam_overlaps: [1]
  camera_model: pinhole
  distortion_coeffs: [-0.28, 0.07, 0.0002, 0.00002]
  distortion_model: radtan
  intrinsics: [458.6, 457.3, 367.2, 248.4]
  resolution: [752, 480]
  rostopic: /cam0/image_raw
cam1:
  T_cn_cnm1:
  - [1.0, 0.0, 0.0, -0.11]
  - [0.0, 1.0, 0.0, 0.0]
  - [0.0, 0.0, 1.0, 0.0]
  - [0.0, 0.0, 0.0, 1.0]
  cam_overlaps: [0]
  camera_model: pinhole
  distortion_coeffs: [-0.28, 0.07, -0.0001, -0.00003]
  distortion_model: radtan
  intrinsics: [457.6, 456.1, 380.0, 255.2]
  resolution: [752, 480]
  rostopic: /cam1/image_raw
)");
  const std::string p = (dir / "camchain.yaml").string();
  try {
    importKalibrCamchain(p);
    FAIL() << "expected an error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("T_cam_imu"), std::string::npos) << e.what();
  }
  const StereoRig r = importKalibrCamchain(p, true);
  EXPECT_TRUE(r.T_C0_C1.translation().isApprox(Vec3(0.11, 0, 0), 1e-12));
  EXPECT_TRUE(r.T_B_C0.isApprox(SE3::Identity()));
  EXPECT_DOUBLE_EQ(r.cam1.cx, 380.0);
}

// Found while fuzzing the readers (tests/fuzz/fuzz_rig, docs/results/reliability_fuzz.md): a
// Kalibr resolution or a rectification ROI beyond int's range was converted to int (undefined
// behaviour); now each is a ConfigError naming the key.
TEST(RigIo, KalibrResolutionOutOfIntRangeIsAConfigError) {
  const auto dir = quadvio::test::scratchDir("kalibr");
  exportKalibrCamchain((dir / "ok.yaml").string(), [] {
    StereoRig r = sampleRig();
    r.cam0.skew = r.cam1.skew = r.cam0.k3 = r.cam1.k3 = 0.0;
    return r;
  }());
  const std::string ok = quadvio::test::readFile(dir / "ok.yaml");
  ASSERT_NO_THROW(importKalibrCamchain((dir / "ok.yaml").string()));
  for (const std::string res : {"[1e10, 480]", "[640, -3e9]", "[640.5, 480]"}) {
    quadvio::test::writeFile(dir / "bad.yaml", replaceOnce(ok, "[640, 480]", res));
    try {
      importKalibrCamchain((dir / "bad.yaml").string());
      FAIL() << "expected a ConfigError for " << res;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("key 'cam0.resolution'"), std::string::npos) << e.what();
    }
  }
}

TEST(RigIo, RectificationRoiOutOfIntRangeIsAConfigError) {
  StereoRig r = sampleRig();
  r.rectification = rectifyBouguet(r, 0.3);
  r.rectification->roi0 = {1, 2, 3, 4};
  const std::string ok = stereoRigToYaml(r);
  ASSERT_NO_THROW(stereoRigFromYaml(ok, "rig.yaml"));
  try {
    stereoRigFromYaml(replaceOnce(ok, "roi0: [1, 2, 3, 4]", "roi0: [1, 2, 3e12, 4]"), "rig.yaml");
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("key 'rectification.roi0'"), std::string::npos)
        << e.what();
  }
}
