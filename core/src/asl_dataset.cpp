#include "quadvio/core/asl_dataset.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "quadvio/core/config.hpp"
#include "quadvio/core/csv.hpp"
#include "quadvio/core/error.hpp"
#include "quadvio/core/image_io.hpp"

namespace fs = std::filesystem;

namespace quadvio {

namespace {

struct NumericRow {
  int line = 0;
  Timestamp t_ns = 0;
  std::vector<double> values;  // columns after the timestamp
};

class Reader {
 public:
  Reader(std::string mav0, const AslReadOptions& options, AslReadReport* report)
      : mav0_(std::move(mav0)), opt_(options), rep_(report) {}

  std::string rel(const std::string& path) const {
    return fs::path(path).lexically_relative(fs::path(mav0_).parent_path()).string();
  }

  // A recoverable fault: stop under strict, otherwise keep the problem line.
  void recoverable(const std::string& message) {
    if (opt_.strict) throw DatasetError(message + " (strict mode)");
    rep_->problems.push_back(message);
  }

  // Rows whose column count is one of `allowed` (the first data row fixes which one), with
  // the policy of asl_dataset.hpp. `text_cols` columns at the end are kept as text in `texts`.
  std::vector<NumericRow> numericRows(const CsvFile& f, const std::vector<size_t>& allowed,
                                      size_t text_cols = 0,
                                      std::vector<std::vector<std::string>>* texts = nullptr) {
    std::vector<NumericRow> out;
    size_t expected = 0;
    int nonfinite = 0, first_nonfinite_line = 0, skipped_order = 0;
    std::string first_duplicate, first_out_of_order;
    for (size_t r = 0; r < f.rows.size(); ++r) {
      const CsvRow& row = f.rows[r];
      const bool last = r + 1 == f.rows.size();
      const std::string where = f.path + ":" + std::to_string(row.line);
      if (expected == 0) {
        if (std::find(allowed.begin(), allowed.end(), row.fields.size()) != allowed.end()) {
          expected = row.fields.size();
        } else if (!last) {
          std::string list;
          for (size_t a : allowed) list += (list.empty() ? "" : " or ") + std::to_string(a);
          throw DatasetError(where + ": expected " + list + " columns, got " +
                             std::to_string(row.fields.size()));
        }
      }
      auto truncated = [&]() {
        ++rep_->rows_truncated;
        recoverable(where + ": truncated final row skipped (" + std::to_string(row.fields.size()) +
                    " of " + std::to_string(expected == 0 ? allowed.front() : expected) +
                    " columns)");
      };
      if (row.fields.size() != expected) {
        if (last && (expected == 0 || row.fields.size() < expected)) {
          truncated();
          continue;
        }
        throw DatasetError(where + ": expected " + std::to_string(expected) + " columns, got " +
                           std::to_string(row.fields.size()));
      }
      NumericRow nr;
      nr.line = row.line;
      if (!parseTimestamp(row.fields[0], &nr.t_ns)) {
        if (last && !f.ends_with_newline) {
          truncated();
          continue;
        }
        throw DatasetError(where + ": column 1: expected a timestamp, got '" + row.fields[0] + "'");
      }
      bool finite = true, parse_failed = false;
      size_t bad_col = 0;
      const size_t numeric_end = row.fields.size() - text_cols;
      for (size_t c = 1; c < numeric_end; ++c) {
        double v = 0.0;
        if (!parseDouble(row.fields[c], &v)) {
          parse_failed = true;
          bad_col = c;
          break;
        }
        finite = finite && std::isfinite(v);
        nr.values.push_back(v);
      }
      if (parse_failed) {
        if (last && !f.ends_with_newline) {
          truncated();
          continue;
        }
        throw DatasetError(where + ": column " + std::to_string(bad_col + 1) +
                           ": expected a number, got '" + row.fields[bad_col] + "'");
      }
      if (!finite) {
        ++rep_->rows_nonfinite;
        if (nonfinite++ == 0) first_nonfinite_line = row.line;
        if (opt_.strict)
          throw DatasetError(where + ": non-finite value (NaN or Inf) (strict mode)");
        continue;
      }
      if (!out.empty() && nr.t_ns <= out.back().t_ns) {
        // A repeated row (a logger writing a sample twice) or one out of time order: skipped
        // and counted; the samples around it stay (strict mode: an error).
        const bool duplicate = nr.t_ns == out.back().t_ns && nr.values == out.back().values;
        const std::string what =
            where + ": timestamp " + row.fields[0] + " does not increase (previous row, line " +
            std::to_string(out.back().line) + ", has " + std::to_string(out.back().t_ns) + " ns)";
        if (opt_.strict) throw DatasetError(what + " (strict mode)");
        if (duplicate) {
          if (rep_->rows_duplicate++ == 0) first_duplicate = what + ": a repeated row";
        } else {
          if (rep_->rows_out_of_order++ == 0) first_out_of_order = what;
        }
        ++skipped_order;
        continue;
      }
      // Later code takes differences of consecutive times (intervals, gaps): they must fit in
      // 64-bit nanoseconds (tests/fuzz/fuzz_asl: -9e18 then 9e18 overflowed the gap check).
      Duration step = 0;
      if (!out.empty() && __builtin_sub_overflow(nr.t_ns, out.back().t_ns, &step)) {
        throw DatasetError(where + ": timestamp " + row.fields[0] +
                           " is more than 2^63 ns after the previous row's (line " +
                           std::to_string(out.back().line) + ")");
      }
      if (texts) {
        texts->emplace_back(row.fields.begin() + static_cast<long>(numeric_end), row.fields.end());
      }
      out.push_back(std::move(nr));
    }
    if (nonfinite > 0) {
      rep_->problems.push_back(f.path + ": " + std::to_string(nonfinite) +
                               " row(s) with NaN/Inf skipped (first at line " +
                               std::to_string(first_nonfinite_line) + ")");
    }
    if (skipped_order > 0) {
      rep_->problems.push_back(f.path + ": " + std::to_string(skipped_order) +
                               " row(s) whose time does not increase skipped (first: " +
                               (first_duplicate.empty() ? first_out_of_order : first_duplicate) +
                               ")");
    }
    return out;
  }

  struct CameraEntry {
    Timestamp t_ns;
    std::string path;
  };

  std::vector<CameraEntry> camera(const std::string& cam,
                                  const std::optional<AslCameraCalibration>& calib) {
    const std::string dir = mav0_ + "/" + cam;
    std::vector<std::vector<std::string>> names;
    const CsvFile f = readCsv(dir + "/data.csv");
    const std::vector<NumericRow> rows = numericRows(f, {2}, 1, &names);
    std::vector<CameraEntry> out;
    std::vector<std::string> missing, undecodable, wrong_size;
    PngGrayReader png_reader;
    for (size_t i = 0; i < rows.size(); ++i) {
      const std::string path = dir + "/data/" + names[i][0];
      const std::string where = f.path + ":" + std::to_string(rows[i].line);
      int w = 0, h = 0;
      std::string err;
      if (!fs::is_regular_file(path)) {
        ++rep_->images_missing;
        missing.push_back(names[i][0]);
        if (opt_.strict)
          throw DatasetError(where + ": listed image " + path + " is missing (strict mode)");
        continue;
      }
      if (!readPngSize(path, &w, &h, &err)) {
        ++rep_->images_undecodable;
        undecodable.push_back(names[i][0] + " (" + err + ")");
        if (opt_.strict) throw DatasetError(path + ": " + err + " (strict mode)");
        continue;
      }
      if (opt_.decode_images) {
        try {
          const GrayImage img = png_reader.read(path);
          (void)img;
        } catch (const DatasetError& e) {
          ++rep_->images_undecodable;
          undecodable.push_back(names[i][0] + " (does not decode)");
          if (opt_.strict) throw;
          continue;
        }
      }
      if (calib && calib->width > 0 && (w != calib->width || h != calib->height)) {
        ++rep_->images_wrong_size;
        wrong_size.push_back(names[i][0] + " (" + std::to_string(w) + "x" + std::to_string(h) +
                             ")");
        if (opt_.strict) throw DatasetError(path + ": size differs from sensor.yaml (strict mode)");
        continue;
      }
      out.push_back({rows[i].t_ns, path});
    }
    auto list = [](const std::vector<std::string>& v) {
      std::string s;
      for (size_t i = 0; i < v.size() && i < 10; ++i) s += (i ? ", " : "") + v[i];
      if (v.size() > 10) s += ", ... (" + std::to_string(v.size() - 10) + " more)";
      return s;
    };
    if (!missing.empty()) {
      rep_->problems.push_back(cam + "/data.csv: " + std::to_string(missing.size()) +
                               " listed image(s) missing from " + cam +
                               "/data/ (skipped): " + list(missing));
    }
    if (!undecodable.empty()) {
      rep_->problems.push_back(cam + ": " + std::to_string(undecodable.size()) +
                               " image(s) do not decode (skipped): " + list(undecodable));
    }
    if (!wrong_size.empty()) {
      rep_->problems.push_back(
          cam + ": " + std::to_string(wrong_size.size()) +
          " image(s) differ from sensor.yaml's resolution (skipped): " + list(wrong_size));
    }
    return out;
  }

 private:
  std::string mav0_;
  AslReadOptions opt_;
  AslReadReport* rep_;
};

SE3 readT_BS(const ConfigNode& cfg) {
  const Mat4 T = cfg.getMatrix("T_BS", 4, 4);
  try {
    return SE3::fromMatrix(T, 1e-5);
  } catch (const Error& e) {
    throw ConfigError(cfg.where("T_BS") + ": " + e.what());
  }
}

double medianInterval(const std::vector<Timestamp>& t) {
  if (t.size() < 2) return 0.0;
  std::vector<Timestamp> d;
  d.reserve(t.size() - 1);
  for (size_t i = 1; i < t.size(); ++i) d.push_back(t[i] - t[i - 1]);
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
  return static_cast<double>(d[d.size() / 2]);
}

std::vector<GroundTruthSample> readGroundTruthRows(Reader& reader, const std::string& path) {
  std::vector<GroundTruthSample> out;
  const CsvFile f = readCsv(path);
  for (const NumericRow& r : reader.numericRows(f, {17, 8})) {
    const auto& v = r.values;
    const Quat q(v[3], v[4], v[5], v[6]);
    if (std::fabs(q.norm() - 1.0) > 1e-3) {
      throw DatasetError(f.path + ":" + std::to_string(r.line) + ": quaternion is not unit (norm " +
                         std::to_string(q.norm()) + ")");
    }
    GroundTruthSample g;
    g.t_ns = r.t_ns;
    g.T_W_B = SE3(q, Vec3(v[0], v[1], v[2]));
    if (v.size() == 16) {
      g.v_W_m_s = Vec3(v[7], v[8], v[9]);
      g.bias_gyro_rad_s = Vec3(v[10], v[11], v[12]);
      g.bias_accel_m_s2 = Vec3(v[13], v[14], v[15]);
    }
    out.push_back(g);
  }
  return out;
}

}  // namespace

std::vector<GroundTruthSample> readGroundTruthCsv(const std::string& path,
                                                  const AslReadOptions& options,
                                                  AslReadReport* report) {
  AslReadReport local;
  AslReadReport* rep = report ? report : &local;
  Reader reader(std::filesystem::path(path).parent_path().string(), options, rep);
  return readGroundTruthRows(reader, path);
}

AslCameraCalibration readAslCameraYaml(const std::string& path) {
  const ConfigNode cfg = ConfigNode::loadFile(path);
  AslCameraCalibration c;
  c.T_B_C = readT_BS(cfg);
  c.rate_hz = cfg.getDouble("rate_hz", 1e-3, 1e6);
  const std::vector<double> res = cfg.getDoubleList("resolution", 2);
  // Checked before the conversion to int (UB out of int's range; found by tests/fuzz/fuzz_asl).
  for (double v : res) {
    if (!(v >= 1 && v <= 100000) || v != std::floor(v)) {
      throw ConfigError(cfg.where("resolution") +
                        ": expected two positive integers (at most 100000)");
    }
  }
  c.width = static_cast<int>(res[0]);
  c.height = static_cast<int>(res[1]);
  c.camera_model = cfg.getChoice("camera_model", {"pinhole"});
  c.intrinsics = cfg.getDoubleList("intrinsics", 4);
  c.distortion_model =
      cfg.getChoice("distortion_model", {"radial-tangential", "radtan", "equidistant"});
  c.distortion = cfg.getDoubleList("distortion_coefficients", 0);
  if (c.distortion.size() != 4 && c.distortion.size() != 5) {
    throw ConfigError(cfg.where("distortion_coefficients") + ": expected 4 or 5 numbers, got " +
                      std::to_string(c.distortion.size()));
  }
  return c;
}

AslImuCalibration readAslImuYaml(const std::string& path) {
  const ConfigNode cfg = ConfigNode::loadFile(path);
  AslImuCalibration c;
  c.T_B_S = readT_BS(cfg);
  c.rate_hz = cfg.getDouble("rate_hz", 1e-3, 1e6);
  c.noise.gyro_noise_density = cfg.getDouble("gyroscope_noise_density", 0.0, 1.0);
  c.noise.gyro_random_walk = cfg.getDouble("gyroscope_random_walk", 0.0, 1.0);
  c.noise.accel_noise_density = cfg.getDouble("accelerometer_noise_density", 0.0, 10.0);
  c.noise.accel_random_walk = cfg.getDouble("accelerometer_random_walk", 0.0, 10.0);
  return c;
}

AslDataset AslDataset::open(const std::string& dir, const AslReadOptions& options) {
  if (!fs::is_directory(dir)) throw DatasetError(dir + ": not a folder");
  AslDataset ds;
  fs::path mav0 = fs::path(dir) / "mav0";
  if (!fs::is_directory(mav0)) mav0 = fs::path(dir);
  ds.mav0_ = fs::weakly_canonical(mav0).string();
  const std::string m = ds.mav0_;
  ds.has_cam0_ = fs::is_directory(m + "/cam0");
  ds.has_cam1_ = fs::is_directory(m + "/cam1");
  ds.has_imu_ = fs::is_directory(m + "/imu0");
  ds.has_ground_truth_ = fs::is_directory(m + "/state_groundtruth_estimate0");
  ds.has_range_ = fs::is_directory(m + "/range0");
  if (!ds.has_cam0_ && !ds.has_cam1_ && !ds.has_imu_ && !ds.has_ground_truth_) {
    throw DatasetError(dir +
                       ": no ASL sensor folders (expected mav0/ with cam0, cam1, imu0 or "
                       "state_groundtruth_estimate0)");
  }
  Reader reader(m, options, &ds.report_);
  AslReadReport& rep = ds.report_;

  // Calibration files.
  auto cameraCalib = [&](const std::string& cam, std::optional<AslCameraCalibration>* out) {
    const std::string p = m + "/" + cam + "/sensor.yaml";
    if (fs::is_regular_file(p)) {
      *out = readAslCameraYaml(p);
    } else {
      rep.problems.push_back(cam + ": no sensor.yaml (camera calibration missing)");
    }
  };
  if (ds.has_cam0_) cameraCalib("cam0", &ds.cam0_calib_);
  if (ds.has_cam1_) cameraCalib("cam1", &ds.cam1_calib_);

  // IMU.
  if (ds.has_imu_) {
    const std::string p = m + "/imu0/sensor.yaml";
    if (fs::is_regular_file(p)) {
      ds.imu_calib_ = readAslImuYaml(p);
    } else {
      rep.problems.push_back("imu0: no sensor.yaml (noise densities unknown)");
    }
    const CsvFile f = readCsv(m + "/imu0/data.csv");
    for (const NumericRow& r : reader.numericRows(f, {7})) {
      ImuSample s;
      s.t_ns = r.t_ns;
      s.gyro_rad_s = Vec3(r.values[0], r.values[1], r.values[2]);
      s.accel_m_s2 = Vec3(r.values[3], r.values[4], r.values[5]);
      ds.imu_.push_back(s);
    }
    if (ds.imu_.empty()) rep.problems.push_back("imu0/data.csv: no samples");
    std::vector<Timestamp> t;
    for (const auto& s : ds.imu_) t.push_back(s.t_ns);
    const double med = medianInterval(t);
    for (size_t i = 1; i < t.size(); ++i) {
      const Duration dt = t[i] - t[i - 1];
      if (med > 0 && static_cast<double>(dt) > options.imu_gap_factor * med) {
        rep.imu_gaps.push_back({t[i - 1], dt});
      }
    }
    if (!rep.imu_gaps.empty()) {
      Duration longest = 0;
      for (const auto& g : rep.imu_gaps) longest = std::max(longest, g.length_ns);
      std::ostringstream os;
      os << "imu0: " << rep.imu_gaps.size() << " gap(s) longer than " << options.imu_gap_factor
         << "x the median interval (longest " << toSeconds(longest) * 1e3
         << " ms, first after t = " << formatSeconds(rep.imu_gaps.front().start_ns) << " s)";
      rep.problems.push_back(os.str());
    }
  }

  // Cameras and stereo pairing (two-pointer match within the tolerance).
  std::vector<Reader::CameraEntry> left, right;
  if (ds.has_cam0_) left = reader.camera("cam0", ds.cam0_calib_);
  if (ds.has_cam1_) right = reader.camera("cam1", ds.cam1_calib_);
  if (ds.has_cam0_ && ds.has_cam1_) {
    size_t i = 0, j = 0;
    int unmatched_left = 0, unmatched_right = 0;
    while (i < left.size() && j < right.size()) {
      // |left - right| without overflow: the two files' times may be 2^63 ns apart.
      const bool left_first = left[i].t_ns < right[j].t_ns;
      Duration apart = 0;
      const bool too_far = left_first ? __builtin_sub_overflow(right[j].t_ns, left[i].t_ns, &apart)
                                      : __builtin_sub_overflow(left[i].t_ns, right[j].t_ns, &apart);
      if (!too_far && apart <= options.stereo_tolerance_ns) {
        ds.pairs_.push_back({left[i].t_ns, right[j].t_ns, left[i].path, right[j].path});
        ++i;
        ++j;
      } else if (left_first) {
        ++unmatched_left;
        ++i;
      } else {
        ++unmatched_right;
        ++j;
      }
    }
    unmatched_left += static_cast<int>(left.size() - i);
    unmatched_right += static_cast<int>(right.size() - j);
    rep.frames_unmatched = unmatched_left + unmatched_right;
    if (rep.frames_unmatched > 0) {
      reader.recoverable(
          "stereo: " + std::to_string(unmatched_left) + " cam0 and " +
          std::to_string(unmatched_right) + " cam1 image(s) have no partner within " +
          std::to_string(toSeconds(options.stereo_tolerance_ns) * 1e3) + " ms (skipped)");
    }
  } else if (ds.has_cam0_ != ds.has_cam1_) {
    rep.problems.push_back(std::string("only ") + (ds.has_cam0_ ? "cam0" : "cam1") +
                           " present: no stereo pairs");
  }

  // Ground truth: 17 columns (EuRoC) or 8 (position + quaternion w x y z).
  if (ds.has_ground_truth_) {
    ds.ground_truth_ = readGroundTruthRows(reader, m + "/state_groundtruth_estimate0/data.csv");
  }

  // quadvio's ultrasonic log: timestamp [ns], range [m], valid (0/1).
  if (ds.has_range_) {
    const CsvFile f = readCsv(m + "/range0/data.csv");
    for (const NumericRow& r : reader.numericRows(f, {3})) {
      RangeSample s;
      s.t_ns = r.t_ns;
      s.range_m = r.values[0];
      s.valid = r.values[1] != 0.0;
      ds.ranges_.push_back(s);
    }
  }
  return ds;
}

double AslDataset::cameraRateHz() const {
  std::vector<Timestamp> t;
  for (const auto& p : pairs_) t.push_back(p.t_ns);
  const double med = medianInterval(t);
  return med > 0 ? 1e9 / med : 0.0;
}

double AslDataset::imuRateHz() const {
  std::vector<Timestamp> t;
  for (const auto& s : imu_) t.push_back(s.t_ns);
  const double med = medianInterval(t);
  return med > 0 ? 1e9 / med : 0.0;
}

StereoFrame AslDataset::loadStereoFrame(size_t i) const {
  PngGrayReader reader;
  return loadStereoFrame(i, &reader);
}

StereoFrame AslDataset::loadStereoFrame(size_t i, PngGrayReader* reader) const {
  if (i >= pairs_.size()) {
    throw DatasetError("stereo pair " + std::to_string(i) + " out of range (" +
                       std::to_string(pairs_.size()) + " pairs)");
  }
  StereoFrame f;
  f.t_ns = pairs_[i].t_ns;
  f.left = reader->read(pairs_[i].left_path);
  f.right = reader->read(pairs_[i].right_path);
  return f;
}

}  // namespace quadvio
