// quadvio calibrate: chessboard calibration of one camera or a stereo pair (book §5.1-5.2),
// writing a rig file every other quadvio command reads (docs/calibration.md).
#include <glob.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "commands.hpp"
#include "evaluation.hpp"
#include "quadvio/calib/calibration.hpp"
#include "quadvio/calib/chessboard.hpp"
#include "quadvio/calib/rectify.hpp"
#include "quadvio/calib/report.hpp"
#include "quadvio/calib/rig_io.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::apps {

namespace {

namespace fs = std::filesystem;
using namespace quadvio::calib;

struct CalibrateOptions {
  std::string left, right, board, out, model = "radtan4", report_dir, json_path;
  double square_m = 0.0;
  double alpha = 0.0;
};

std::vector<std::string> expand(const std::string& pattern, const char* which) {
  glob_t g{};
  const int rc = ::glob(pattern.c_str(), 0, nullptr, &g);
  std::vector<std::string> out;
  if (rc == 0) {
    for (size_t i = 0; i < g.gl_pathc; ++i) out.emplace_back(g.gl_pathv[i]);
  }
  globfree(&g);
  if (out.empty()) throw Error(std::string("--") + which + " '" + pattern + "': no file matches");
  std::sort(out.begin(), out.end());
  return out;
}

std::string base(const std::string& p) {
  return fs::path(p).filename().string();
}

std::string pm(double v, double sd, const char* f = "%.4f") {
  char a[64], b[64];
  std::snprintf(a, sizeof(a), f, v);
  std::snprintf(b, sizeof(b), f, sd);
  return std::string(a) + " +- " + b;
}

void printCamera(const char* title, const PinholeRadtan& c,
                 const Eigen::Matrix<double, kNumIntrinsics, 1>& sd, DistortionModel model) {
  std::cout << title << " (+- 1 sigma):\n"
            << "  fx " << pm(c.fx, sd[0], "%.3f") << "  fy " << pm(c.fy, sd[1], "%.3f") << " px\n"
            << "  cx " << pm(c.cx, sd[2], "%.3f") << "  cy " << pm(c.cy, sd[3], "%.3f") << " px\n"
            << "  k1 " << pm(c.k1, sd[5], "%.5f") << "  k2 " << pm(c.k2, sd[6], "%.5f") << "\n"
            << "  p1 " << pm(c.p1, sd[7], "%.6f") << "  p2 " << pm(c.p2, sd[8], "%.6f") << "\n";
  if (model == DistortionModel::Radtan5) std::cout << "  k3 " << pm(c.k3, sd[9], "%.5f") << "\n";
}

std::vector<BoardDetection> detectAll(const std::vector<std::string>& images,
                                      const BoardSpec& board) {
  std::vector<BoardDetection> out;
  for (const auto& p : images) {
    out.push_back(detectChessboard(p, board));
    const BoardDetection& d = out.back();
    if (d.found) {
      std::cout << base(p) << ": board found (" << d.corners.size() << " corners, " << d.width
                << "x" << d.height << ")\n";
    } else {
      std::cout << base(p) << ": " << d.reason << "\n";
    }
  }
  return out;
}

// All found images must share one size: the first one found sets it.
void checkSizes(const std::vector<std::string>& images, const std::vector<BoardDetection>& det,
                int* w, int* h) {
  for (size_t i = 0; i < det.size(); ++i) {
    if (!det[i].found) continue;
    if (*w == 0) {
      *w = det[i].width;
      *h = det[i].height;
    } else if (det[i].width != *w || det[i].height != *h) {
      throw Error(images[i] + ": image is " + std::to_string(det[i].width) + "x" +
                  std::to_string(det[i].height) + ", the others " + std::to_string(*w) + "x" +
                  std::to_string(*h));
    }
  }
}

nlohmann::ordered_json viewsJson(const std::vector<ViewResult>& views) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (const auto& v : views) {
    nlohmann::ordered_json e;
    e["image"] = v.name;
    e["used"] = v.used;
    e["rms_px"] = v.rms_px;
    e["tilt_deg"] = v.tilt_deg;
    if (!v.used) e["reason"] = v.reason;
    a.push_back(e);
  }
  return a;
}

std::string noBoardMessage(const std::vector<std::string>& images,
                           const std::vector<BoardDetection>& det, size_t found) {
  std::string m = "only " + std::to_string(found) + " of " + std::to_string(images.size()) +
                  " images show the board; calibration needs at least 3:";
  for (size_t i = 0; i < images.size(); ++i) {
    m += "\n  " + images[i] + ": " + (det[i].found ? "board found" : det[i].reason);
  }
  return m;
}

int runMono(const CalibrateOptions& o, const BoardSpec& board, const CalibrationOptions& co,
            const std::vector<std::string>& images) {
  const auto det = detectAll(images, board);
  std::vector<ViewObservation> views;
  std::vector<size_t> index;
  for (size_t i = 0; i < det.size(); ++i) {
    if (!det[i].found) continue;
    views.push_back({base(images[i]), det[i].corners});
    index.push_back(i);
  }
  if (views.size() < 3) throw Error(noBoardMessage(images, det, views.size()));
  int w = 0, h = 0;
  checkSizes(images, det, &w, &h);
  const MonoCalibration m = calibrateMono(board, views, w, h, co);
  std::cout << "Per view:\n";
  int rejected = 0;
  for (const auto& v : m.views) {
    std::printf("  %s: RMS %.4f px, tilt %.1f deg%s%s\n", v.name.c_str(), v.rms_px, v.tilt_deg,
                v.used ? "" : " - rejected: ", v.used ? "" : v.reason.c_str());
    rejected += !v.used;
  }
  printCamera("Camera", m.camera, m.stddev, co.model);
  std::printf("Overall RMS %.4f px over %d views (%d rejected, %zu images without a board)\n",
              m.rms_px, m.views_used, rejected, images.size() - views.size());
  saveCamera(o.out, m.camera);
  std::cout << "Wrote " << o.out << "\n";
  if (!o.report_dir.empty()) {
    fs::create_directories(o.report_dir);
    std::vector<ViewErrorBar> bars;
    for (size_t k = 0; k < m.views.size(); ++k) {
      bars.push_back({m.views[k].name, m.views[k].rms_px, -1.0, m.views[k].used});
      writeUndistortedPng(
          o.report_dir + "/undistorted_" + fs::path(images[index[k]]).stem().string() + ".png",
          images[index[k]], m.camera);
    }
    writeViewErrorsPng(o.report_dir + "/view_errors.png", bars);
    std::cout << "Wrote the report to " << o.report_dir << "\n";
  }
  if (!o.json_path.empty()) {
    nlohmann::ordered_json j;
    j["views_used"] = m.views_used;
    j["views_rejected"] = rejected;
    j["images_without_board"] = images.size() - views.size();
    j["left_rms_px"] = m.rms_px;
    j["right_rms_px"] = nullptr;
    j["stereo_rms_px"] = nullptr;
    j["rect_median_abs_dy_px"] = nullptr;
    j["views"] = viewsJson(m.views);
    writeJsonFile(o.json_path, j);
  }
  return 0;
}

int runStereo(const CalibrateOptions& o, const BoardSpec& board, const CalibrationOptions& co,
              const std::vector<std::string>& left, const std::vector<std::string>& right) {
  if (left.size() != right.size()) {
    std::string m = "--left matches " + std::to_string(left.size()) + " images but --right " +
                    std::to_string(right.size()) + "; pairs are formed in sorted order:";
    for (size_t i = 0; i < std::max(left.size(), right.size()); ++i) {
      m += "\n  " + (i < left.size() ? base(left[i]) : std::string("(none)")) + "  " +
           (i < right.size() ? base(right[i]) : std::string("(none)"));
    }
    throw Error(m);
  }
  const auto dl = detectAll(left, board);
  const auto dr = detectAll(right, board);
  std::vector<StereoViewObservation> views;
  std::vector<size_t> index;
  std::string missing;
  for (size_t i = 0; i < left.size(); ++i) {
    if (dl[i].found && dr[i].found) {
      views.push_back({base(left[i]) + "+" + base(right[i]), dl[i].corners, dr[i].corners});
      index.push_back(i);
    } else {
      missing += "\n  " + left[i] + " + " + right[i] + ": " +
                 (dl[i].found ? "right " + dr[i].reason : "left " + dl[i].reason);
    }
  }
  if (views.size() < 3) {
    for (const auto& v : views) missing += "\n  " + v.name + ": board found in both";
    throw Error("only " + std::to_string(views.size()) + " of " + std::to_string(left.size()) +
                " pairs show the board in both images; calibration needs at least 3:" + missing);
  }
  int w = 0, h = 0;
  checkSizes(left, dl, &w, &h);
  checkSizes(right, dr, &w, &h);
  const StereoCalibration st = calibrateStereo(board, views, w, h, co);
  StereoRig rig = st.rig;
  rig.rectification = rectifyBouguet(rig, o.alpha);

  // Rectified rows: median |y_left - y_right| of the matched corners of the used pairs.
  std::vector<double> dy;
  for (size_t k = 0; k < views.size(); ++k) {
    if (!st.views[k].used) continue;
    for (size_t c = 0; c < views[k].left.size(); ++c) {
      const auto a = rectifyPixel(rig, 0, views[k].left[c]);
      const auto b = rectifyPixel(rig, 1, views[k].right[c]);
      if (a && b) dy.push_back(std::abs(a->y() - b->y()));
    }
  }
  std::nth_element(dy.begin(), dy.begin() + dy.size() / 2, dy.end());
  const double rect_dy = dy.empty() ? NAN : dy[dy.size() / 2];

  std::cout << "Per view (stereo RMS of both cameras):\n";
  int rejected = 0;
  for (const auto& v : st.views) {
    std::printf("  %s: RMS %.4f px, tilt %.1f deg%s%s\n", v.name.c_str(), v.rms_px, v.tilt_deg,
                v.used ? "" : " - rejected: ", v.used ? "" : v.reason.c_str());
    rejected += !v.used;
  }
  printCamera("Left camera", rig.cam0, st.stddev0, co.model);
  printCamera("Right camera", rig.cam1, st.stddev1, co.model);
  const SE3 T_C1_C0 = rig.T_C0_C1.inverse();
  const Vec3 rv = logSO3(T_C1_C0.quaternion());
  const Vec3& t = T_C1_C0.translation();
  std::cout << "Right camera from left, X_r = R X_l + T (5.24)-(5.25) (+- 1 sigma):\n"
            << "  R as rotation vector (rad): " << pm(rv.x(), st.stddev_rot_C1_C0_rad.x(), "%.5f")
            << ", " << pm(rv.y(), st.stddev_rot_C1_C0_rad.y(), "%.5f") << ", "
            << pm(rv.z(), st.stddev_rot_C1_C0_rad.z(), "%.5f") << "\n"
            << "  T (m): " << pm(t.x(), st.stddev_t_C1_C0_m.x(), "%.5f") << ", "
            << pm(t.y(), st.stddev_t_C1_C0_m.y(), "%.5f") << ", "
            << pm(t.z(), st.stddev_t_C1_C0_m.z(), "%.5f") << "  (baseline " << rig.baselineM()
            << " m)\n";
  const StereoRectification& r = *rig.rectification;
  std::printf(
      "Rectification (alpha %.2f): f %.2f px, ROI left %dx%d+%d+%d, right %dx%d+%d+%d, median "
      "|dy| %.4f px\n",
      r.alpha, r.P0(0, 0), r.roi0.width, r.roi0.height, r.roi0.x, r.roi0.y, r.roi1.width,
      r.roi1.height, r.roi1.x, r.roi1.y, rect_dy);
  std::printf(
      "Overall RMS: stereo %.4f px (left %.4f, right %.4f) over %d pairs (%d rejected, %zu "
      "without the board in both)\n",
      st.rms_px, st.left_rms_px, st.right_rms_px, st.views_used, rejected,
      left.size() - views.size());
  saveStereoRig(o.out, rig);
  std::cout << "Wrote " << o.out
            << " (T_B_C0 is the identity: a chessboard does not see the body; set it from your "
               "camera-IMU calibration)\n";

  if (!o.report_dir.empty()) {
    fs::create_directories(o.report_dir);
    std::vector<ViewErrorBar> bars;
    const SE3 T10 = rig.T_C0_C1.inverse();
    for (size_t k = 0; k < views.size(); ++k) {
      // Per-camera RMS of this pair in the joint solution.
      double s0 = 0, s1 = 0;
      const auto P = board.corners();
      for (size_t c = 0; c < P.size(); ++c) {
        const Vec3 p0 = st.views[k].T_C_board * P[c];
        s0 += (rig.cam0.project(p0) - views[k].left[c]).squaredNorm();
        s1 += (rig.cam1.project(T10 * p0) - views[k].right[c]).squaredNorm();
      }
      const bool used = st.views[k].used;
      // Rejected pairs: their single-camera RMS.
      bars.push_back({base(left[index[k]]),
                      used ? std::sqrt(s0 / P.size()) : st.left.views[k].rms_px,
                      used ? std::sqrt(s1 / P.size()) : st.right.views[k].rms_px, used});
      writeRectifiedPairPng(
          o.report_dir + "/rectified_" + fs::path(left[index[k]]).stem().string() + ".png",
          left[index[k]], right[index[k]], rig);
    }
    writeViewErrorsPng(o.report_dir + "/view_errors.png", bars);
    std::cout << "Wrote the report to " << o.report_dir << "\n";
  }
  if (!o.json_path.empty()) {
    nlohmann::ordered_json j;
    j["views_used"] = st.views_used;
    j["views_rejected"] = rejected;
    j["pairs_without_board"] = left.size() - views.size();
    j["left_rms_px"] = st.left_rms_px;
    j["right_rms_px"] = st.right_rms_px;
    j["stereo_rms_px"] = st.rms_px;
    j["rect_median_abs_dy_px"] = rect_dy;
    j["left_mono_rms_px"] = st.left.rms_px;
    j["right_mono_rms_px"] = st.right.rms_px;
    j["baseline_m"] = rig.baselineM();
    j["views"] = viewsJson(st.views);
    writeJsonFile(o.json_path, j);
  }
  return 0;
}

int run(const CalibrateOptions& o) {
  const BoardSpec board = parseBoardSize(o.board, o.square_m);
  CalibrationOptions co;
  co.model = parseDistortionModel(o.model);
  const auto left = expand(o.left, "left");
  if (o.right.empty()) return runMono(o, board, co, left);
  return runStereo(o, board, co, left, expand(o.right, "right"));
}

void declareOptions(CLI::App& sub, CalibrateOptions& o) {
  sub.add_option("--left", o.left, "Left (or only) camera images, a quoted glob: 'DIR/left*.jpg'")
      ->required();
  sub.add_option("--right", o.right,
                 "Right camera images, a quoted glob; pairs are formed in sorted order. Omit for "
                 "a single camera");
  sub.add_option("--board", o.board, "Inner corners as COLSxROWS, e.g. 9x6")->required();
  sub.add_option("--square", o.square_m, "Square side (m); it sets the baseline's scale")
      ->check(CLI::PositiveNumber)
      ->required();
  sub.add_option("--out", o.out, "Rig file to write (docs/config.md, \"Rig files\")")->required();
  sub.add_option("--model", o.model, "Distortion model")
      ->check(CLI::IsMember({"radtan4", "radtan5"}))
      ->capture_default_str();
  sub.add_option("--alpha", o.alpha, "Rectification: 0 only valid pixels, 1 every source pixel")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  sub.add_option("--report", o.report_dir,
                 "Write PNGs here: rectified pairs with lines every 20 px (or undistorted images) "
                 "and view_errors.png");
  sub.add_option("--json", o.json_path, "Also write the figures as JSON to this file");
}

}  // namespace

Command bindCalibrate(CLI::App& sub) {
  return bindCommand<CalibrateOptions>(sub, declareOptions, run);
}

}  // namespace quadvio::apps
