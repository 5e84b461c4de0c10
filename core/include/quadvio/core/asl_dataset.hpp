#pragma once
// Reader for EuRoC/ASL dataset folders (mav0/cam0, cam1, imu0, state_groundtruth_estimate0 and
// quadvio's own range0). It validates while reading; what happens on each fault is the policy
// table of docs/datasets.md, implemented here and tested in tests/core/test_asl_dataset.cpp:
//  - structural faults (missing or empty data.csv, binary bytes, a malformed row before the last,
//    timestamps not strictly increasing) stop with a DatasetError naming file and line;
//  - recoverable faults (a truncated final row, a non-finite value, a listed image that is missing
//    or does not decode, a frame without its stereo partner) skip the record and count it, and
//    each appears in problems(); with `strict` they stop instead;
//  - IMU gaps are listed, the data kept.
#include <optional>
#include <string>
#include <vector>

#include "quadvio/core/geometry.hpp"
#include "quadvio/core/image_io.hpp"
#include "quadvio/core/measurements.hpp"
#include "quadvio/core/time.hpp"

namespace quadvio {

struct AslReadOptions {
  /// Left and right images closer than this in time form a pair.
  Duration stereo_tolerance_ns = fromMilliseconds(1);
  /// An IMU interval longer than this factor times the median interval is a gap.
  double imu_gap_factor = 1.5;
  /// Decode every image while opening (slow on long recordings; dataset-info does it). Without it
  /// only each PNG's header is checked and decoding errors surface in loadStereoFrame().
  bool decode_images = false;
  /// Turn every skip-and-count fault into an error.
  bool strict = false;
};

/// A camera's sensor.yaml (ASL): intrinsics (fu, fv, cu, cv), radial-tangential coefficients
/// (k1, k2, p1, p2) and T_B_C, the camera-to-body transform (ASL's T_BS).
struct AslCameraCalibration {
  std::string camera_model;      ///< "pinhole"
  std::string distortion_model;  ///< "radial-tangential" (or "equidistant")
  std::vector<double> intrinsics;
  std::vector<double> distortion;
  int width = 0;
  int height = 0;
  double rate_hz = 0.0;
  SE3 T_B_C;
};

/// Continuous-time IMU noise densities, as in Kalibr/ASL sensor.yaml files.
struct ImuNoiseParams {
  double gyro_noise_density = 0.0;   ///< rad / s / sqrt(Hz)
  double gyro_random_walk = 0.0;     ///< rad / s^2 / sqrt(Hz)
  double accel_noise_density = 0.0;  ///< m / s^2 / sqrt(Hz)
  double accel_random_walk = 0.0;    ///< m / s^3 / sqrt(Hz)
};

struct AslImuCalibration {
  ImuNoiseParams noise;
  double rate_hz = 0.0;
  SE3 T_B_S;
};

/// A ground-truth row: the 17-column EuRoC form, or the 8-column position+quaternion form (then
/// velocity and biases are absent).
struct GroundTruthSample {
  Timestamp t_ns = 0;
  SE3 T_W_B;
  std::optional<Vec3> v_W_m_s;
  std::optional<Vec3> bias_gyro_rad_s;
  std::optional<Vec3> bias_accel_m_s2;
};

struct StereoPairEntry {
  Timestamp t_ns = 0;        ///< left (cam0) time; the pair's time
  Timestamp right_t_ns = 0;  ///< cam1 time (within the stereo tolerance)
  std::string left_path;
  std::string right_path;
};

struct ImuGap {
  Timestamp start_ns = 0;  ///< time of the sample before the gap
  Duration length_ns = 0;
};

/// Counts of everything skipped, plus readable problem lines.
struct AslReadReport {
  int rows_truncated = 0;
  int rows_nonfinite = 0;
  int rows_duplicate = 0;     ///< a row repeating the one before it exactly (skipped)
  int rows_out_of_order = 0;  ///< any other row whose time does not increase (skipped)
  int images_missing = 0;
  int images_undecodable = 0;
  int images_wrong_size = 0;
  int frames_unmatched = 0;
  std::vector<ImuGap> imu_gaps;
  std::vector<std::string> problems;
};

class AslDataset {
 public:
  /// Opens `dir` (the folder holding mav0/, or mav0/ itself). Throws DatasetError for structural
  /// faults, and for any fault when options.strict.
  static AslDataset open(const std::string& dir, const AslReadOptions& options = {});

  const std::string& root() const { return mav0_; }
  const std::vector<ImuSample>& imu() const { return imu_; }
  const std::vector<StereoPairEntry>& stereoPairs() const { return pairs_; }
  const std::vector<GroundTruthSample>& groundTruth() const { return ground_truth_; }
  const std::vector<RangeSample>& ranges() const { return ranges_; }
  const std::optional<AslCameraCalibration>& cam0Calibration() const { return cam0_calib_; }
  const std::optional<AslCameraCalibration>& cam1Calibration() const { return cam1_calib_; }
  const std::optional<AslImuCalibration>& imuCalibration() const { return imu_calib_; }
  const AslReadReport& report() const { return report_; }

  bool hasCam0() const { return has_cam0_; }
  bool hasCam1() const { return has_cam1_; }
  bool hasImu() const { return has_imu_; }
  bool hasGroundTruth() const { return has_ground_truth_; }
  bool hasRange() const { return has_range_; }

  /// Rates from the median interval of the data (0 when fewer than two records).
  double cameraRateHz() const;
  double imuRateHz() const;

  /// Decodes pair i. Throws DatasetError naming the image when it does not decode.
  StereoFrame loadStereoFrame(size_t i) const;
  /// The same with the caller's reader, whose buffers are reused from pair to pair (streaming).
  StereoFrame loadStereoFrame(size_t i, PngGrayReader* reader) const;

 private:
  std::string mav0_;
  bool has_cam0_ = false, has_cam1_ = false, has_imu_ = false, has_ground_truth_ = false,
       has_range_ = false;
  std::vector<ImuSample> imu_;
  std::vector<StereoPairEntry> pairs_;
  std::vector<GroundTruthSample> ground_truth_;
  std::vector<RangeSample> ranges_;
  std::optional<AslCameraCalibration> cam0_calib_, cam1_calib_;
  std::optional<AslImuCalibration> imu_calib_;
  AslReadReport report_;
};

/// Reads one EuRoC ground-truth file (17 or 8 columns) with the same checks and fault policy as
/// AslDataset (skipped rows are counted in `report` when given).
std::vector<GroundTruthSample> readGroundTruthCsv(const std::string& path,
                                                  const AslReadOptions& options = {},
                                                  AslReadReport* report = nullptr);

/// Parses an ASL camera sensor.yaml. Throws ConfigError naming file and key.
AslCameraCalibration readAslCameraYaml(const std::string& path);
/// Parses an ASL IMU sensor.yaml. Throws ConfigError naming file and key.
AslImuCalibration readAslImuYaml(const std::string& path);

}  // namespace quadvio
