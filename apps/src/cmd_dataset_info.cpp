// quadvio dataset-info: what an ASL folder holds and what is wrong with it.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "commands.hpp"
#include "evaluation.hpp"
#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::apps {

namespace {

struct DatasetInfoOptions {
  std::string dir;
  std::string json_path;
  bool no_decode = false;
  bool strict = false;
  double stereo_tolerance_ms = 1.0;
};

std::string span(Timestamp a, Timestamp b) {
  char buf[128];
  std::snprintf(buf, sizeof(buf), "%s .. %s s (%.3f s)", formatSeconds(a).c_str(),
                formatSeconds(b).c_str(), toSeconds(b - a));
  return buf;
}

int run(const DatasetInfoOptions& o) {
  AslReadOptions ro;
  ro.decode_images = !o.no_decode;
  ro.strict = o.strict;
  ro.stereo_tolerance_ns = fromSeconds(o.stereo_tolerance_ms * 1e-3);
  if (ro.decode_images) std::cerr << "Reading " << o.dir << " (decoding every image)...\n";
  const AslDataset ds = AslDataset::open(o.dir, ro);
  const AslReadReport& rep = ds.report();

  std::cout << "Dataset: " << ds.root() << "\n";
  std::cout << "Sensors:";
  if (ds.hasCam0()) std::cout << " cam0";
  if (ds.hasCam1()) std::cout << " cam1";
  if (ds.hasImu()) std::cout << " imu0";
  if (ds.hasGroundTruth()) std::cout << " state_groundtruth_estimate0";
  if (ds.hasRange()) std::cout << " range0";
  std::cout << "\n";
  char line[256];
  const auto& pairs = ds.stereoPairs();
  std::snprintf(line, sizeof(line), "Stereo pairs: %zu at %.2f Hz", pairs.size(),
                ds.cameraRateHz());
  std::cout << line;
  if (!pairs.empty()) std::cout << ", " << span(pairs.front().t_ns, pairs.back().t_ns);
  std::cout << "\n";
  std::snprintf(line, sizeof(line), "IMU samples: %zu at %.2f Hz", ds.imu().size(), ds.imuRateHz());
  std::cout << line;
  if (!ds.imu().empty()) std::cout << ", " << span(ds.imu().front().t_ns, ds.imu().back().t_ns);
  std::cout << ", gaps: " << rep.imu_gaps.size() << "\n";
  std::cout << "Ground-truth poses: " << ds.groundTruth().size();
  if (!ds.groundTruth().empty()) {
    std::cout << ", " << span(ds.groundTruth().front().t_ns, ds.groundTruth().back().t_ns)
              << (ds.groundTruth().front().v_W_m_s ? " (17 columns)" : " (8 columns)");
  }
  std::cout << "\n";
  if (ds.hasRange()) std::cout << "Range samples: " << ds.ranges().size() << "\n";
  std::cout << "Calibration: cam0 " << (ds.cam0Calibration() ? "yes" : "no") << ", cam1 "
            << (ds.cam1Calibration() ? "yes" : "no") << ", imu0 "
            << (ds.imuCalibration() ? "yes" : "no") << "\n";
  if (const auto& c = ds.cam0Calibration()) {
    std::snprintf(line, sizeof(line), "  cam0: %dx%d, %s/%s, fu fv cu cv = %.3f %.3f %.3f %.3f",
                  c->width, c->height, c->camera_model.c_str(), c->distortion_model.c_str(),
                  c->intrinsics[0], c->intrinsics[1], c->intrinsics[2], c->intrinsics[3]);
    std::cout << line << "\n";
  }
  if (const auto& c = ds.imuCalibration()) {
    std::snprintf(
        line, sizeof(line),
        "  imu0: gyro %.4g rad/s/sqrt(Hz) (walk %.4g), accel %.4g m/s^2/sqrt(Hz) (walk %.4g)",
        c->noise.gyro_noise_density, c->noise.gyro_random_walk, c->noise.accel_noise_density,
        c->noise.accel_random_walk);
    std::cout << line << "\n";
  }
  std::cout << "Problems: " << (rep.problems.empty() ? "none" : std::to_string(rep.problems.size()))
            << "\n";
  for (const auto& p : rep.problems) std::cout << "  - " << p << "\n";

  if (!o.json_path.empty()) {
    nlohmann::ordered_json j;
    j["dataset"] = ds.root();
    j["stereo_pairs"] = pairs.size();
    j["imu_samples"] = ds.imu().size();
    j["groundtruth_poses"] = ds.groundTruth().size();
    j["range_samples"] = ds.ranges().size();
    j["camera_rate_hz"] = ds.cameraRateHz();
    j["imu_rate_hz"] = ds.imuRateHz();
    j["imu_gaps"] = rep.imu_gaps.size();
    j["images_missing"] = rep.images_missing;
    j["images_undecodable"] = rep.images_undecodable;
    j["frames_unmatched"] = rep.frames_unmatched;
    j["rows_truncated"] = rep.rows_truncated;
    j["rows_nonfinite"] = rep.rows_nonfinite;
    j["rows_duplicate"] = rep.rows_duplicate;
    j["rows_out_of_order"] = rep.rows_out_of_order;
    j["calibration"] = {{"cam0", ds.cam0Calibration().has_value()},
                        {"cam1", ds.cam1Calibration().has_value()},
                        {"imu0", ds.imuCalibration().has_value()}};
    j["problems"] = rep.problems;
    writeJsonFile(o.json_path, j);
  }
  return 0;
}

void declareOptions(CLI::App& sub, DatasetInfoOptions& o) {
  sub.add_option("dir", o.dir, "Dataset folder (the one holding mav0/, or mav0/ itself)")
      ->required();
  sub.add_option("--json", o.json_path, "Also write the summary as JSON to this file");
  sub.add_flag("--no-decode", o.no_decode,
               "Check PNG headers only instead of decoding every image");
  sub.add_flag("--strict", o.strict, "Treat every skipped record as an error");
  sub.add_option("--stereo-tolerance-ms", o.stereo_tolerance_ms,
                 "Max time between left and right image of a pair")
      ->check(CLI::PositiveNumber);
}

}  // namespace

Command bindDatasetInfo(CLI::App& sub) {
  return bindCommand<DatasetInfoOptions>(sub, declareOptions, run);
}

}  // namespace quadvio::apps
