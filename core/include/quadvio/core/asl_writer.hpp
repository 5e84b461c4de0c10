#pragma once
// Writes an EuRoC/ASL folder (the format AslDataset reads): mav0/cam0, cam1 and extra cameras
// such as the downward cam2 (PNG + data.csv +
// sensor.yaml), imu0, state_groundtruth_estimate0 (17 columns) and quadvio's range0. Used by
// `quadvio sim --save-dataset`. Output is deterministic: same records, same bytes.
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/downward.hpp"

namespace quadvio {

struct AslWriterOptions {
  std::optional<AslCameraCalibration> cam0, cam1;  ///< cameras to write (with sensor.yaml)
  std::optional<AslImuCalibration> imu;
  bool ground_truth = true;
  bool range = false;
  /// Further cameras by folder name (e.g. {"cam2", downward camera}), each with its sensor.yaml;
  /// images go in with writeCamera(). Names must differ from cam0/cam1 and each other.
  std::vector<std::pair<std::string, AslCameraCalibration>> extra_cameras;
};

class AslWriter {
 public:
  /// Creates `dir`/mav0 and the sensor folders. Throws Error if `dir` exists and is not empty.
  AslWriter(const std::string& dir, const AslWriterOptions& options);
  ~AslWriter();
  AslWriter(const AslWriter&) = delete;
  AslWriter& operator=(const AslWriter&) = delete;

  void writeImu(const ImuSample& s);
  void writeStereo(const StereoFrame& f);
  /// One image of an extra camera (AslWriterOptions::extra_cameras): data/<t_ns>.png + a row.
  void writeCamera(const std::string& cam, Timestamp t_ns, const GrayImage& image);
  /// The same for a colour camera: an RGB PNG.
  void writeCamera(const std::string& cam, Timestamp t_ns, const RgbImage& image);
  void writeGroundTruth(const GroundTruthSample& g);  ///< velocity and biases required
  void writeRange(const RangeSample& r);
  /// Flushes and closes every file; throws Error if a write failed.
  void close();

 private:
  struct Files;
  std::string mav0_;
  AslWriterOptions opt_;
  std::unique_ptr<Files> files_;
};

}  // namespace quadvio
