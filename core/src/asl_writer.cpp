#include "quadvio/core/asl_writer.hpp"

#include <charconv>
#include <filesystem>
#include <map>
#include <set>

#include "quadvio/core/error.hpp"
#include "quadvio/core/image_io.hpp"

namespace fs = std::filesystem;

namespace quadvio {

namespace {

std::string num(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

std::string matrixYaml(const Mat4& T) {
  std::string s = "T_BS:\n  cols: 4\n  rows: 4\n  data: [";
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) s += num(T(r, c)) + (r == 3 && c == 3 ? "]\n" : ", ");
  return s;
}

void writeText(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << text;
  if (!f) throw Error(path + ": cannot write");
}

std::string list(const std::vector<double>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + num(v[i]);
  return s + "]";
}

/// One image of an extra camera: <mav0>/<cam>/data/<t_ns>.png and its row in the camera's csv.
template <typename Image>
void writeExtraCamera(std::map<std::string, std::ofstream>* extra, const std::string& mav0,
                      const std::string& cam, Timestamp t_ns, const Image& image,
                      void (*write_png)(const std::string&, const Image&)) {
  const auto it = extra->find(cam);
  if (it == extra->end() || !it->second.is_open()) {
    throw Error("AslWriter: no extra camera '" + cam + "' configured");
  }
  const std::string name = std::to_string(t_ns) + ".png";
  write_png(mav0 + "/" + cam + "/data/" + name, image);
  it->second << t_ns << "," << name << "\n";
}

}  // namespace

struct AslWriter::Files {
  std::ofstream cam0, cam1, imu, gt, range;
  std::map<std::string, std::ofstream> extra;  // AslWriterOptions::extra_cameras by name
};

AslWriter::AslWriter(const std::string& dir, const AslWriterOptions& o)
    : opt_(o), files_(std::make_unique<Files>()) {
  std::set<std::string> names{"cam0", "cam1"};  // checked before anything is created
  for (const auto& extra : o.extra_cameras) {
    const std::string& cam = extra.first;
    if (cam.empty() || cam.find('/') != std::string::npos || !names.insert(cam).second) {
      throw Error("AslWriter: extra camera name '" + cam +
                  "' is empty, has a '/', or repeats another camera's");
    }
  }
  if (fs::exists(dir) && !fs::is_empty(dir)) {
    throw Error(dir + ": exists and is not empty (refusing to overwrite a dataset)");
  }
  mav0_ = (fs::path(dir) / "mav0").string();
  auto open = [&](std::ofstream& f, const std::string& sub, const std::string& header) {
    fs::create_directories(mav0_ + "/" + sub);
    f.open(mav0_ + "/" + sub + "/data.csv", std::ios::binary | std::ios::trunc);
    if (!f) throw Error(mav0_ + "/" + sub + "/data.csv: cannot create");
    f << header << "\n";
  };
  auto camYaml = [&](const std::string& cam, const AslCameraCalibration& c) {
    fs::create_directories(mav0_ + "/" + cam + "/data");
    writeText(mav0_ + "/" + cam + "/sensor.yaml",
              "%YAML:1.0\n# Written by quadvio (simulated camera).\nsensor_type: camera\n" +
                  matrixYaml(c.T_B_C.matrix()) + "rate_hz: " + num(c.rate_hz) + "\nresolution: [" +
                  std::to_string(c.width) + ", " + std::to_string(c.height) +
                  "]\ncamera_model: " + c.camera_model + "\nintrinsics: " + list(c.intrinsics) +
                  "\ndistortion_model: " + c.distortion_model +
                  "\ndistortion_coefficients: " + list(c.distortion) + "\n");
  };
  if (o.cam0) {
    camYaml("cam0", *o.cam0);
    open(files_->cam0, "cam0", "#timestamp [ns],filename");
  }
  if (o.cam1) {
    camYaml("cam1", *o.cam1);
    open(files_->cam1, "cam1", "#timestamp [ns],filename");
  }
  for (const auto& [cam, calib] : o.extra_cameras) {
    camYaml(cam, calib);
    open(files_->extra[cam], cam, "#timestamp [ns],filename");
  }
  if (o.imu) {
    fs::create_directories(mav0_ + "/imu0");
    const auto& n = o.imu->noise;
    writeText(mav0_ + "/imu0/sensor.yaml",
              "%YAML:1.0\n# Written by quadvio (simulated IMU).\nsensor_type: imu\n" +
                  matrixYaml(o.imu->T_B_S.matrix()) + "rate_hz: " + num(o.imu->rate_hz) +
                  "\ngyroscope_noise_density: " + num(n.gyro_noise_density) +
                  "\ngyroscope_random_walk: " + num(n.gyro_random_walk) +
                  "\naccelerometer_noise_density: " + num(n.accel_noise_density) +
                  "\naccelerometer_random_walk: " + num(n.accel_random_walk) + "\n");
    open(files_->imu, "imu0",
         "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
         "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]");
  }
  if (o.ground_truth) {
    open(files_->gt, "state_groundtruth_estimate0",
         "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
         "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x "
         "[rad s^-1], b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], "
         "b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]");
  }
  if (o.range) open(files_->range, "range0", "#timestamp [ns],range [m],valid");
}

AslWriter::~AslWriter() = default;

void AslWriter::writeImu(const ImuSample& s) {
  if (!files_->imu.is_open()) throw Error("AslWriter: no imu0 folder configured");
  std::string l = std::to_string(s.t_ns);
  for (double v : {s.gyro_rad_s.x(), s.gyro_rad_s.y(), s.gyro_rad_s.z(), s.accel_m_s2.x(),
                   s.accel_m_s2.y(), s.accel_m_s2.z()})
    l += "," + num(v);
  files_->imu << l << "\n";
}

void AslWriter::writeStereo(const StereoFrame& f) {
  if (!files_->cam0.is_open() || !files_->cam1.is_open()) {
    throw Error("AslWriter: no cam0/cam1 folders configured");
  }
  const std::string name = std::to_string(f.t_ns) + ".png";
  writePngGray(mav0_ + "/cam0/data/" + name, f.left);
  writePngGray(mav0_ + "/cam1/data/" + name, f.right);
  files_->cam0 << f.t_ns << "," << name << "\n";
  files_->cam1 << f.t_ns << "," << name << "\n";
}

void AslWriter::writeCamera(const std::string& cam, Timestamp t_ns, const GrayImage& image) {
  writeExtraCamera(&files_->extra, mav0_, cam, t_ns, image, writePngGray);
}

void AslWriter::writeCamera(const std::string& cam, Timestamp t_ns, const RgbImage& image) {
  writeExtraCamera(&files_->extra, mav0_, cam, t_ns, image, writePngRgb);
}

void AslWriter::writeGroundTruth(const GroundTruthSample& g) {
  if (!files_->gt.is_open()) throw Error("AslWriter: no ground-truth folder configured");
  if (!g.v_W_m_s || !g.bias_gyro_rad_s || !g.bias_accel_m_s2) {
    throw Error("AslWriter: ground truth needs velocity and biases for the 17-column form");
  }
  const Vec3& p = g.T_W_B.translation();
  const Quat& q = g.T_W_B.quaternion();
  std::string l = std::to_string(g.t_ns);
  for (double v :
       {p.x(), p.y(), p.z(), q.w(), q.x(), q.y(), q.z(), g.v_W_m_s->x(), g.v_W_m_s->y(),
        g.v_W_m_s->z(), g.bias_gyro_rad_s->x(), g.bias_gyro_rad_s->y(), g.bias_gyro_rad_s->z(),
        g.bias_accel_m_s2->x(), g.bias_accel_m_s2->y(), g.bias_accel_m_s2->z()})
    l += "," + num(v);
  files_->gt << l << "\n";
}

void AslWriter::writeRange(const RangeSample& r) {
  if (!files_->range.is_open()) throw Error("AslWriter: no range0 folder configured");
  files_->range << r.t_ns << "," << num(r.valid ? r.range_m : 0.0) << "," << (r.valid ? 1 : 0)
                << "\n";
}

void AslWriter::close() {
  std::vector<std::ofstream*> all{&files_->cam0, &files_->cam1, &files_->imu, &files_->gt,
                                  &files_->range};
  for (auto& [cam, f] : files_->extra) all.push_back(&f);
  for (std::ofstream* f : all) {
    if (f->is_open()) {
      f->flush();
      if (!*f) throw Error(mav0_ + ": a write failed (disk full?)");
      f->close();
    }
  }
}

}  // namespace quadvio
