#include "quadvio/sim/faults.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "quadvio/core/error.hpp"

namespace quadvio::sim {

namespace {

/// A frozen camera repeats the last frame it delivered, stamped with the time of `in` (counted);
/// otherwise `in` becomes that last frame and nullopt is returned.
template <typename Frame>
std::optional<Frame> repeatIfFrozen(bool frozen, const Frame& in, std::optional<Frame>* last,
                                    std::int64_t* count) {
  if (frozen && *last) {
    Frame f = **last;
    f.t_ns = in.t_ns;
    ++*count;
    return f;
  }
  *last = in;
  return std::nullopt;
}

// The keys each type takes besides type, start_s and duration_s.
const std::map<FaultType, std::vector<std::string>>& parameterKeys() {
  static const std::map<FaultType, std::vector<std::string>> keys = {
      {FaultType::kCameraBlackout, {}},
      {FaultType::kCameraFrozen, {}},
      {FaultType::kFrameDrops, {"probability"}},
      {FaultType::kRightCameraMissing, {}},
      {FaultType::kExposureJump, {"gain"}},
      {FaultType::kMotionBlur, {"length_px"}},
      {FaultType::kImuSpikes, {"probability", "gyro_rad_s", "accel_m_s2"}},
      {FaultType::kImuSaturation, {"vibration_m_s2", "frequency_hz"}},
      {FaultType::kImuGap, {}},
      {FaultType::kImuJitter, {"jitter_s"}},
      {FaultType::kImuDuplicates, {"probability"}},
      {FaultType::kImuOutOfOrder, {"probability"}},
      {FaultType::kRangeOutliers, {"probability"}},
      {FaultType::kRangeDropouts, {"probability"}},
      {FaultType::kAttitudeFrozen, {}},
  };
  return keys;
}

std::uint64_t faultSeed(std::uint64_t seed, size_t index) {
  return sensorSeed(seed, "fault" + std::to_string(index));
}

}  // namespace

const std::vector<std::string>& faultTypeNames() {
  static const std::vector<std::string> names = {
      "camera_blackout", "camera_frozen",  "frame_drops",    "right_camera_missing",
      "exposure_jump",   "motion_blur",    "imu_spikes",     "imu_saturation",
      "imu_gap",         "imu_jitter",     "imu_duplicates", "imu_out_of_order",
      "range_outliers",  "range_dropouts", "attitude_frozen"};
  return names;
}

std::string toString(FaultType type) {
  return faultTypeNames().at(static_cast<size_t>(type));
}

Timestamp Fault::startNs() const {
  return fromSeconds(start_s);
}
Timestamp Fault::endNs() const {
  return fromSeconds(start_s + duration_s);
}

std::string Fault::describe() const {
  std::ostringstream os;
  os << toString(type) << " from " << start_s << " s for " << duration_s << " s";
  switch (type) {
    case FaultType::kFrameDrops:
    case FaultType::kImuDuplicates:
    case FaultType::kImuOutOfOrder:
    case FaultType::kRangeOutliers:
    case FaultType::kRangeDropouts:
      os << ", probability " << probability;
      break;
    case FaultType::kImuSpikes:
      os << ", probability " << probability << ", +" << gyro_rad_s << " rad/s or +" << accel_m_s2
         << " m/s^2 on one axis";
      break;
    case FaultType::kImuSaturation:
      os << ", accel vibration " << vibration_m_s2 << " m/s^2 at " << frequency_hz
         << " Hz clipped at the range";
      break;
    case FaultType::kImuJitter:
      os << ", stamp jitter " << jitter_s << " s";
      break;
    case FaultType::kExposureJump:
      os << ", gain " << gain;
      break;
    case FaultType::kMotionBlur:
      os << ", blur " << length_px << " px";
      break;
    default:
      break;
  }
  return os.str();
}

std::vector<Fault> readFaults(const ConfigNode& node, const std::string& key) {
  std::vector<Fault> out;
  for (const ConfigNode& n : node.childList(key)) {
    Fault f;
    const std::string type = n.getChoice("type", faultTypeNames());
    f.type =
        static_cast<FaultType>(std::find(faultTypeNames().begin(), faultTypeNames().end(), type) -
                               faultTypeNames().begin());
    std::vector<std::string> allowed = {"type", "start_s", "duration_s"};
    const auto& extra = parameterKeys().at(f.type);
    allowed.insert(allowed.end(), extra.begin(), extra.end());
    n.requireOnlyKeys(allowed);
    f.start_s = n.getDouble("start_s", 0.0, 1e6);
    f.duration_s = n.getDouble("duration_s", 0.0, 1e6);
    for (const std::string& k : extra) {
      if (k == "probability") f.probability = n.getDouble(k, 0.0, 1.0);
      if (k == "gyro_rad_s") f.gyro_rad_s = n.getDouble(k, -1e4, 1e4);
      if (k == "accel_m_s2") f.accel_m_s2 = n.getDouble(k, -1e5, 1e5);
      if (k == "vibration_m_s2") f.vibration_m_s2 = n.getDouble(k, 0.0, 1e5);
      if (k == "frequency_hz") f.frequency_hz = n.getDouble(k, 0.0, 1e5);
      if (k == "jitter_s") f.jitter_s = n.getDouble(k, 0.0, 1.0);
      if (k == "gain") f.gain = n.getDouble(k, 0.0, 100.0);
      if (k == "length_px") f.length_px = n.getDouble(k, 0.0, 1000.0);
    }
    out.push_back(f);
  }
  return out;
}

std::vector<Fault> loadFaultFile(const std::string& path) {
  const ConfigNode root = ConfigNode::loadFile(path);
  root.requireOnlyKeys({"faults"});
  return readFaults(root, "faults");
}

FaultInjector::FaultInjector(std::vector<Fault> faults, std::uint64_t seed, const ImuSimParams& imu)
    : faults_(std::move(faults)), imu_params_(imu) {
  for (size_t i = 0; i < faults_.size(); ++i) {
    const Fault& f = faults_[i];
    if (!(f.duration_s >= 0.0) || !(f.probability >= 0.0 && f.probability <= 1.0)) {
      throw Error("fault " + std::to_string(i) + " (" + toString(f.type) +
                  "): duration must be >= 0 and probability in [0, 1]");
    }
    rng_.emplace_back(faultSeed(seed, i));
  }
}

bool FaultInjector::active(FaultType type, Timestamp t_ns, size_t* index) const {
  for (size_t i = 0; i < faults_.size(); ++i) {
    if (faults_[i].type == type && faults_[i].activeAt(t_ns)) {
      if (index) *index = i;
      return true;
    }
  }
  return false;
}

double FaultInjector::uniform(size_t i) {
  return std::uniform_real_distribution<double>(0.0, 1.0)(rng_[i]);
}
double FaultInjector::normal(size_t i) {
  return std::normal_distribution<double>(0.0, 1.0)(rng_[i]);
}

std::vector<std::pair<Timestamp, Timestamp>> FaultInjector::intervals() const {
  std::vector<std::pair<Timestamp, Timestamp>> out;
  for (const Fault& f : faults_) out.emplace_back(f.startNs(), f.endNs());
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<ImuSample> FaultInjector::imu(const ImuSample& in) {
  ImuSample s = in;
  const Timestamp t = in.t_ns;
  size_t i = 0;
  if (active(FaultType::kImuGap, t)) {
    ++counts_.imu_removed;
    return {};
  }
  if (active(FaultType::kImuSaturation, t, &i)) {
    const Fault& f = faults_[i];
    const double r = imu_params_.accel_range_m_s2;
    for (int a = 0; a < 3; ++a) {
      const double v =
          s.accel_m_s2[a] + f.vibration_m_s2 * std::sin(2.0 * M_PI * f.frequency_hz * toSeconds(t) +
                                                        2.0 * M_PI * a / 3.0);
      s.accel_m_s2[a] = std::clamp(v, -r, r);
    }
    ++counts_.imu_clipped;
  }
  if (active(FaultType::kImuSpikes, t, &i)) {
    const Fault& f = faults_[i];
    // The draws are made for every sample in the fault, so the pattern depends on the seed only.
    const double u = uniform(i), which = uniform(i), axis_u = uniform(i);
    if (u < f.probability) {
      const int axis = std::min(2, static_cast<int>(axis_u * 3.0));
      const bool gyro = f.accel_m_s2 == 0.0 || (f.gyro_rad_s != 0.0 && which < 0.5);
      if (gyro) {
        s.gyro_rad_s[axis] += f.gyro_rad_s;
      } else {
        s.accel_m_s2[axis] += f.accel_m_s2;
      }
      ++counts_.imu_spiked;
    }
  }
  if (active(FaultType::kImuJitter, t, &i)) {
    s.t_ns += fromSeconds(faults_[i].jitter_s * normal(i));
    ++counts_.imu_jittered;
  }
  std::vector<ImuSample> out;
  bool duplicate = false;
  if (active(FaultType::kImuDuplicates, t, &i) && uniform(i) < faults_[i].probability) {
    duplicate = true;
    ++counts_.imu_duplicated;
  }
  if (held_) {  // the swapped one goes after this one
    out.push_back(s);
    if (duplicate) out.push_back(s);
    out.push_back(*held_);
    held_.reset();
    return out;
  }
  if (active(FaultType::kImuOutOfOrder, t, &i) && uniform(i) < faults_[i].probability) {
    held_ = s;
    ++counts_.imu_swapped;
    return {};
  }
  out.push_back(s);
  if (duplicate) out.push_back(s);
  return out;
}

RangeSample FaultInjector::range(const RangeSample& in, double min_range_m) {
  RangeSample r = in;
  size_t i = 0;
  if (active(FaultType::kRangeDropouts, r.t_ns, &i) && uniform(i) < faults_[i].probability) {
    r.valid = false;
    ++counts_.range_dropouts;
    return r;
  }
  if (active(FaultType::kRangeOutliers, r.t_ns, &i)) {
    const double u = uniform(i), v = uniform(i);
    if (r.valid && u < faults_[i].probability && r.range_m > min_range_m) {
      r.range_m = min_range_m + v * (r.range_m - min_range_m);  // multipath: a nearer echo
      ++counts_.range_outliers;
    }
  }
  return r;
}

AttitudeSample FaultInjector::attitude(const AttitudeSample& a) {
  if (active(FaultType::kAttitudeFrozen, a.t_ns) && last_attitude_) {
    AttitudeSample f = *last_attitude_;
    f.t_ns = a.t_ns;
    ++counts_.attitude_frozen;
    return f;
  }
  last_attitude_ = a;
  return a;
}

bool FaultInjector::dropFrame(Timestamp t_ns) {
  size_t i = 0;
  if (active(FaultType::kFrameDrops, t_ns, &i) && uniform(i) < faults_[i].probability) {
    ++counts_.frames_dropped;
    return true;
  }
  return false;
}

FrameTracks FaultInjector::tracks(const FrameTracks& in) {
  const Timestamp t = in.t_ns;
  if (active(FaultType::kCameraBlackout, t)) {
    ++counts_.frames_blacked;
    return FrameTracks{t, {}};
  }
  if (auto frozen = repeatIfFrozen(active(FaultType::kCameraFrozen, t), in, &last_tracks_,
                                   &counts_.frames_frozen)) {
    return *frozen;
  }
  FrameTracks f = in;
  if (active(FaultType::kRightCameraMissing, t)) {
    for (FeatureTrack& ft : f.features) ft.right_px.reset();
    ++counts_.right_removed;
  }
  return f;
}

namespace {

GrayImage mapped(const GrayImage& in, double gain) {
  auto px = std::make_shared<std::vector<std::uint8_t>>(*in.pixels);
  for (std::uint8_t& v : *px) {
    v = static_cast<std::uint8_t>(std::min(255.0, std::round(gain * v)));
  }
  GrayImage out = in;
  out.pixels = px;
  return out;
}

GrayImage blurred(const GrayImage& in, int length) {
  if (length <= 1) return in;
  auto px = std::make_shared<std::vector<std::uint8_t>>(in.pixels->size());
  const std::vector<std::uint8_t>& src = *in.pixels;
  const int h0 = length / 2;
  for (int y = 0; y < in.height; ++y) {
    const std::uint8_t* row = src.data() + static_cast<size_t>(y) * in.width;
    for (int x = 0; x < in.width; ++x) {
      int sum = 0, n = 0;
      for (int k = x - h0; k < x - h0 + length; ++k) {
        const int c = std::clamp(k, 0, in.width - 1);
        sum += row[c];
        ++n;
      }
      (*px)[static_cast<size_t>(y) * in.width + x] = static_cast<std::uint8_t>((sum + n / 2) / n);
    }
  }
  GrayImage out = in;
  out.pixels = px;
  return out;
}

GrayImage black(const GrayImage& in) {
  GrayImage out = in;
  out.pixels = std::make_shared<std::vector<std::uint8_t>>(in.pixels->size(), 0);
  return out;
}

}  // namespace

StereoFrame FaultInjector::images(const StereoFrame& in) {
  const Timestamp t = in.t_ns;
  if (in.left.empty()) return in;
  if (active(FaultType::kCameraBlackout, t)) {
    ++counts_.frames_blacked;
    StereoFrame f = in;
    f.left = black(in.left);
    if (!in.right.empty()) f.right = black(in.right);
    return f;
  }
  if (auto frozen = repeatIfFrozen(active(FaultType::kCameraFrozen, t), in, &last_images_,
                                   &counts_.frames_frozen)) {
    return *frozen;
  }
  StereoFrame f = in;
  size_t i = 0;
  if (active(FaultType::kExposureJump, t, &i)) {
    f.left = mapped(f.left, faults_[i].gain);
    if (!f.right.empty()) f.right = mapped(f.right, faults_[i].gain);
    ++counts_.images_altered;
  }
  if (active(FaultType::kMotionBlur, t, &i)) {
    const int len = static_cast<int>(std::lround(faults_[i].length_px));
    f.left = blurred(f.left, len);
    if (!f.right.empty()) f.right = blurred(f.right, len);
    ++counts_.images_altered;
  }
  if (active(FaultType::kRightCameraMissing, t)) {
    f.right = GrayImage{};
    ++counts_.right_removed;
  }
  return f;
}

void FaultSink::onImu(const ImuSample& s) {
  for (const ImuSample& x : injector_->imu(s)) inner_->onImu(x);
}
void FaultSink::onAttitude(const AttitudeSample& a) {
  inner_->onAttitude(injector_->attitude(a));
}
void FaultSink::onRange(const RangeSample& r) {
  inner_->onRange(injector_->range(r, range_min_m_));
}
void FaultSink::onCameraTrigger(const TrueState& s) {
  if (!injector_->dropFrame(s.t_ns)) inner_->onCameraTrigger(s);
}

}  // namespace quadvio::sim
