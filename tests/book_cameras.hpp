#pragma once
// The book's cameras as the tests of several modules use them, written once.
#include <string>

#include "quadvio/calib/rig.hpp"
#include "quadvio/calib/rig_io.hpp"

namespace quadvio::test {

/// The book's uEye pair as printed: K_l, K_r (5.31)-(5.32); Bouguet's R, T (5.33)-(5.34) map
/// left-camera points into the right camera (T in mm), i.e. they are T_C1_C0. No distortion is
/// given; T_B_C0 is left at identity (the shipped rig file, loadBookRig(), has the body mounting
/// and the nearest rotation to the printed R).
inline calib::StereoRig bookStereoRig() {
  calib::StereoRig rig;
  rig.cam0.fx = 369.30485;
  rig.cam0.fy = 372.40078;
  rig.cam0.cx = 173.42147;
  rig.cam0.cy = 139.26367;
  rig.cam1.fx = 368.41268;
  rig.cam1.fy = 369.24829;
  rig.cam1.cx = 200.22282;
  rig.cam1.cy = 138.03250;
  rig.cam0.width = rig.cam1.width = 376;
  rig.cam0.height = rig.cam1.height = 240;
  Mat3 R;
  R << 0.9969, 0.0057, -0.0778, -0.0072, 0.9998, -0.0185, 0.07775, 0.0191, 0.9967;
  const Vec3 T_mm(-354.9561, 9.3886, -19.6539);
  rig.T_C0_C1 = SE3(Quat(R).normalized(), 1e-3 * T_mm).inverse();
  return rig;
}

/// config/rigs/book_uEye_stereo.yaml.
inline calib::StereoRig loadBookRig() {
  return calib::loadStereoRig(std::string(QUADVIO_SOURCE_DIR) +
                              "/config/rigs/book_uEye_stereo.yaml");
}

/// The downward camera: K of (5.19) at 640 x 480 (config/sensors/book.yaml), no distortion.
inline calib::PinholeRadtan bookDownCamera() {
  calib::PinholeRadtan c;
  c.fx = 615.33303;
  c.fy = 614.07367;
  c.cx = 377.68498;
  c.cy = 289.88436;
  c.width = 640;
  c.height = 480;
  return c;
}

}  // namespace quadvio::test
