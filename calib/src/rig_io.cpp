#include "quadvio/calib/rig_io.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/config.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::calib {

namespace {

// The shortest decimal that reads back to the same double.
std::string num(double v) {
  char buf[40];
  for (int digits = 15; digits <= 17; ++digits) {
    std::snprintf(buf, sizeof(buf), "%.*g", digits, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

template <typename M>
std::string flatList(const M& m) {
  std::string s = "[";
  for (int r = 0; r < m.rows(); ++r) {
    for (int c = 0; c < m.cols(); ++c) {
      if (r || c) s += (c == 0) ? ",\n      " : ", ";
      s += num(m(r, c));
    }
  }
  return s + "]";
}

SE3 readTransform(const ConfigNode& n, const std::string& key) {
  const Eigen::MatrixXd m = n.getMatrix(key, 4, 4);
  try {
    return SE3::fromMatrix(Mat4(m), 1e-6);
  } catch (const Error& e) {
    throw ConfigError(n.where(key) + ": not a rigid transform: " + e.what());
  }
}

PinholeRadtan readCamera(const ConfigNode& n) {
  n.requireOnlyKeys({"model", "resolution", "intrinsics", "skew", "distortion"});
  n.getChoice("model", {"pinhole-radtan"});
  PinholeRadtan c;
  const std::vector<double> res = n.getDoubleList("resolution", 2);
  for (double v : res) {
    if (v < 1 || v > 100000 || v != std::floor(v)) {
      throw ConfigError(n.where("resolution") + ": expected two positive integers [width, height]");
    }
  }
  c.width = static_cast<int>(res[0]);
  c.height = static_cast<int>(res[1]);
  const std::vector<double> in = n.getDoubleList("intrinsics", 4);
  if (!(in[0] > 0 && in[1] > 0)) {
    throw ConfigError(n.where("intrinsics") + ": fx and fy must be positive");
  }
  c.fx = in[0], c.fy = in[1], c.cx = in[2], c.cy = in[3];
  c.skew = n.getDouble("skew");
  const std::vector<double> d = n.getDoubleList("distortion");
  if (d.size() != 4 && d.size() != 5) {
    throw ConfigError(n.where("distortion") +
                      ": expected [k1, k2, p1, p2] or [k1, k2, p1, p2, k3], got " +
                      std::to_string(d.size()) + " values");
  }
  c.k1 = d[0], c.k2 = d[1], c.p1 = d[2], c.p2 = d[3], c.k3 = d.size() == 5 ? d[4] : 0.0;
  return c;
}

PixelRect readRect(const ConfigNode& n, const std::string& key) {
  const std::vector<double> v = n.getDoubleList(key, 4);
  for (double x : v) {
    if (x != std::floor(x) || x < 0 || x > 100000) {  // also keeps the int conversion defined
      throw ConfigError(n.where(key) + ": expected non-negative integers [x, y, width, height]");
    }
  }
  return {static_cast<int>(v[0]), static_cast<int>(v[1]), static_cast<int>(v[2]),
          static_cast<int>(v[3])};
}

StereoRectification readRectification(const ConfigNode& n) {
  n.requireOnlyKeys({"alpha", "resolution", "R_R0_C0", "R_R1_C1", "P0", "P1", "Q", "roi0", "roi1"});
  StereoRectification r;
  r.alpha = n.getDouble("alpha", 0.0, 1.0);
  const std::vector<double> res = n.getDoubleList("resolution", 2);
  if (res[0] < 1 || res[1] < 1 || res[0] != std::floor(res[0]) || res[1] != std::floor(res[1])) {
    throw ConfigError(n.where("resolution") + ": expected two positive integers [width, height]");
  }
  r.width = static_cast<int>(res[0]);
  r.height = static_cast<int>(res[1]);
  auto rotation = [&](const std::string& key) {
    const Mat3 R = n.getMatrix(key, 3, 3);
    if ((R * R.transpose() - Mat3::Identity()).norm() > 1e-6 || R.determinant() < 0) {
      throw ConfigError(n.where(key) + ": not a rotation matrix");
    }
    return R;
  };
  r.R_R0_C0 = rotation("R_R0_C0");
  r.R_R1_C1 = rotation("R_R1_C1");
  r.P0 = n.getMatrix("P0", 3, 4);
  r.P1 = n.getMatrix("P1", 3, 4);
  r.Q = n.getMatrix("Q", 4, 4);
  r.roi0 = readRect(n, "roi0");
  r.roi1 = readRect(n, "roi1");
  return r;
}

StereoRig readRig(const ConfigNode& root) {
  root.requireOnlyKeys({"cam0", "cam1", "T_C0_C1", "T_B_C0", "rectification"});
  StereoRig rig;
  rig.cam0 = readCamera(root.child("cam0"));
  rig.cam1 = readCamera(root.child("cam1"));
  rig.T_C0_C1 = readTransform(root, "T_C0_C1");
  rig.T_B_C0 = readTransform(root, "T_B_C0");
  if (rig.baselineM() <= 0.0) throw ConfigError(root.where("T_C0_C1") + ": zero baseline");
  if (root.has("rectification")) rig.rectification = readRectification(root.child("rectification"));
  return rig;
}

std::string cameraYaml(const PinholeRadtan& c) {
  std::ostringstream o;
  o << "  model: pinhole-radtan\n"
    << "  resolution: [" << c.width << ", " << c.height << "]\n"
    << "  intrinsics: [" << num(c.fx) << ", " << num(c.fy) << ", " << num(c.cx) << ", " << num(c.cy)
    << "]  # fx, fy, cx, cy (pixels)\n"
    << "  skew: " << num(c.skew) << "  # pixels, K(0,1) of (5.14)\n"
    << "  distortion: [" << num(c.k1) << ", " << num(c.k2) << ", " << num(c.p1) << ", " << num(c.p2)
    << ", " << num(c.k3) << "]  # k1, k2, p1, p2, k3 (OpenCV order)\n";
  return o.str();
}

void writeText(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw Error(path + ": cannot open for writing");
  f << text;
  f.close();
  if (!f) throw Error(path + ": write failed");
}

void requireRadtan4(const PinholeRadtan& c, const std::string& format) {
  if (c.skew != 0.0 || c.k3 != 0.0) {
    throw Error(format +
                " holds pinhole/radtan with 4 coefficients and no skew; this camera has skew " +
                num(c.skew) + " and k3 " + num(c.k3));
  }
}

PinholeRadtan kalibrCamera(const ConfigNode& n) {
  const std::string model = n.getString("camera_model");
  if (model != "pinhole")
    throw ConfigError(n.where("camera_model") + ": only 'pinhole' is supported, got '" + model +
                      "'");
  const std::string dist = n.getString("distortion_model");
  if (dist != "radtan")
    throw ConfigError(n.where("distortion_model") + ": only 'radtan' is supported, got '" + dist +
                      "'");
  PinholeRadtan c;
  const auto in = n.getDoubleList("intrinsics", 4);
  c.fx = in[0], c.fy = in[1], c.cx = in[2], c.cy = in[3];
  const auto d = n.getDoubleList("distortion_coeffs", 4);
  c.k1 = d[0], c.k2 = d[1], c.p1 = d[2], c.p2 = d[3];
  const auto res = n.getDoubleList("resolution", 2);
  // Checked before the conversion to int (UB out of int's range; found by tests/fuzz/fuzz_rig).
  for (double v : res) {
    if (!(v >= 1 && v <= 100000) || v != std::floor(v)) {
      throw ConfigError(n.where("resolution") + ": expected two positive integers [width, height]");
    }
  }
  c.width = static_cast<int>(res[0]);
  c.height = static_cast<int>(res[1]);
  if (c.fx <= 0 || c.fy <= 0) {
    throw ConfigError(n.where("intrinsics") + ": non-positive focal length or image size");
  }
  return c;
}

std::string kalibrMatrix(const Mat4& T) {
  std::ostringstream o;
  for (int r = 0; r < 4; ++r) {
    o << "  - [" << num(T(r, 0)) << ", " << num(T(r, 1)) << ", " << num(T(r, 2)) << ", "
      << num(T(r, 3)) << "]\n";
  }
  return o.str();
}

std::string kalibrCamera(const PinholeRadtan& c) {
  std::ostringstream o;
  o << "  camera_model: pinhole\n  intrinsics: [" << num(c.fx) << ", " << num(c.fy) << ", "
    << num(c.cx) << ", " << num(c.cy) << "]\n  distortion_model: radtan\n  distortion_coeffs: ["
    << num(c.k1) << ", " << num(c.k2) << ", " << num(c.p1) << ", " << num(c.p2)
    << "]\n  resolution: [" << c.width << ", " << c.height << "]\n";
  return o.str();
}

}  // namespace

StereoRig stereoRigFromYaml(const std::string& text, const std::string& source_name) {
  return readRig(ConfigNode::fromString(text, source_name));
}

StereoRig loadStereoRig(const std::string& path) {
  return readRig(ConfigNode::loadFile(path));
}

std::string stereoRigToYaml(const StereoRig& rig) {
  std::ostringstream o;
  o << "# quadvio stereo rig (keys and units: docs/config.md, \"Rig files\").\n"
    << "# C0 = left, C1 = right, B = body (IMU). T_A_B maps points from B into A; metres.\n"
    << "cam0:\n"
    << cameraYaml(rig.cam0) << "cam1:\n"
    << cameraYaml(rig.cam1) << "T_C0_C1: " << flatList(rig.T_C0_C1.matrix()) << "\n"
    << "T_B_C0: " << flatList(rig.T_B_C0.matrix()) << "\n";
  if (const auto& r = rig.rectification) {
    auto rect = [](const PixelRect& p) {
      return "[" + std::to_string(p.x) + ", " + std::to_string(p.y) + ", " +
             std::to_string(p.width) + ", " + std::to_string(p.height) + "]";
    };
    o << "rectification:  # Bouguet (5.26)-(5.30)\n"
      << "  alpha: " << num(r->alpha) << "\n"
      << "  resolution: [" << r->width << ", " << r->height << "]\n"
      << "  R_R0_C0: " << flatList(r->R_R0_C0) << "\n"
      << "  R_R1_C1: " << flatList(r->R_R1_C1) << "\n"
      << "  P0: " << flatList(r->P0) << "\n"
      << "  P1: " << flatList(r->P1) << "\n"
      << "  Q: " << flatList(r->Q) << "\n"
      << "  roi0: " << rect(r->roi0) << "  # x, y, width, height (pixels)\n"
      << "  roi1: " << rect(r->roi1) << "\n";
  }
  return o.str();
}

void saveStereoRig(const std::string& path, const StereoRig& rig) {
  writeText(path, stereoRigToYaml(rig));
}

void saveCamera(const std::string& path, const PinholeRadtan& cam) {
  writeText(path, "# quadvio camera (keys and units: docs/config.md, \"Rig files\").\ncam0:\n" +
                      cameraYaml(cam));
}

PinholeRadtan loadCamera(const std::string& path) {
  const ConfigNode root = ConfigNode::loadFile(path);
  root.requireOnlyKeys({"cam0"});
  return readCamera(root.child("cam0"));
}

PinholeRadtan cameraFromAslYaml(const std::string& path, SE3* T_B_C) {
  const AslCameraCalibration a = readAslCameraYaml(path);
  if (a.camera_model != "pinhole") {
    throw ConfigError(path + ": camera_model '" + a.camera_model + "' is not supported (pinhole)");
  }
  if (a.distortion_model != "radial-tangential" && a.distortion_model != "radtan") {
    throw ConfigError(path + ": distortion_model '" + a.distortion_model +
                      "' is not supported (radial-tangential)");
  }
  if (a.intrinsics.size() != 4 || a.distortion.size() < 4 || a.distortion.size() > 5) {
    throw ConfigError(path + ": expected 4 intrinsics and 4 or 5 distortion coefficients");
  }
  PinholeRadtan c;
  c.fx = a.intrinsics[0], c.fy = a.intrinsics[1], c.cx = a.intrinsics[2], c.cy = a.intrinsics[3];
  c.k1 = a.distortion[0], c.k2 = a.distortion[1], c.p1 = a.distortion[2], c.p2 = a.distortion[3];
  if (a.distortion.size() == 5) c.k3 = a.distortion[4];
  c.width = a.width;
  c.height = a.height;
  if (T_B_C) *T_B_C = a.T_B_C;
  return c;
}

StereoRig importEurocRig(const std::string& cam0_yaml, const std::string& cam1_yaml) {
  StereoRig rig;
  SE3 T_B_C1;
  rig.cam0 = cameraFromAslYaml(cam0_yaml, &rig.T_B_C0);
  rig.cam1 = cameraFromAslYaml(cam1_yaml, &T_B_C1);
  rig.T_C0_C1 = rig.T_B_C0.inverse() * T_B_C1;
  return rig;
}

void exportAslCameraYaml(const std::string& path, const PinholeRadtan& c, const SE3& T_B_C,
                         double rate_hz, const std::string& comment) {
  requireRadtan4(c, "ASL sensor.yaml");
  std::ostringstream o;
  const Mat4 T = T_B_C.matrix();
  o << "%YAML:1.0\n# General sensor definitions.\nsensor_type: camera\ncomment: " << comment
    << "\n\n# Sensor extrinsics wrt. the body-frame.\nT_BS:\n  cols: 4\n  rows: 4\n  data: [";
  for (int i = 0; i < 16; ++i) o << (i ? ", " : "") << num(T(i / 4, i % 4));
  o << "]\n\n# Camera specific definitions.\nrate_hz: " << num(rate_hz) << "\nresolution: ["
    << c.width << ", " << c.height << "]\ncamera_model: pinhole\nintrinsics: [" << num(c.fx) << ", "
    << num(c.fy) << ", " << num(c.cx) << ", " << num(c.cy)
    << "] #fu, fv, cu, cv\ndistortion_model: radial-tangential\ndistortion_coefficients: ["
    << num(c.k1) << ", " << num(c.k2) << ", " << num(c.p1) << ", " << num(c.p2) << "]\n";
  writeText(path, o.str());
}

StereoRig importKalibrCamchain(const std::string& path, bool body_is_cam0_if_no_imu) {
  const ConfigNode root = ConfigNode::loadFile(path);
  const ConfigNode c0 = root.child("cam0");
  const ConfigNode c1 = root.child("cam1");
  StereoRig rig;
  rig.cam0 = kalibrCamera(c0);
  rig.cam1 = kalibrCamera(c1);
  if (c0.has("T_cam_imu")) {
    rig.T_B_C0 = readTransform(c0, "T_cam_imu").inverse();  // Kalibr: T_C_B
  } else if (!body_is_cam0_if_no_imu) {
    throw ConfigError(
        c0.where("T_cam_imu") +
        ": missing (camera-only calibration): the camera-to-body transform is unknown");
  }
  rig.T_C0_C1 = readTransform(c1, "T_cn_cnm1").inverse();  // Kalibr: T_C1_C0
  if (rig.baselineM() <= 0.0) throw ConfigError(c1.where("T_cn_cnm1") + ": zero baseline");
  return rig;
}

void exportKalibrCamchain(const std::string& path, const StereoRig& rig) {
  requireRadtan4(rig.cam0, "Kalibr camchain.yaml");
  requireRadtan4(rig.cam1, "Kalibr camchain.yaml");
  std::ostringstream o;
  o << "cam0:\n  T_cam_imu:\n"
    << kalibrMatrix(rig.T_B_C0.inverse().matrix()) << "  cam_overlaps: [1]\n"
    << kalibrCamera(rig.cam0) << "  rostopic: /cam0/image_raw\n"
    << "cam1:\n  T_cam_imu:\n"
    << kalibrMatrix(rig.T_B_C1().inverse().matrix()) << "  T_cn_cnm1:\n"
    << kalibrMatrix(rig.T_C0_C1.inverse().matrix()) << "  cam_overlaps: [0]\n"
    << kalibrCamera(rig.cam1) << "  rostopic: /cam1/image_raw\n";
  writeText(path, o.str());
}

}  // namespace quadvio::calib
