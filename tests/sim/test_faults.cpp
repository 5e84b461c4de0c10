// Fault injection (sim/faults.hpp): the shipped fault files, strict keys, determinism with the
// seed, and what each fault does to the measurements that pass through it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>

#include "quadvio/core/error.hpp"
#include "quadvio/sim/faults.hpp"
#include "quadvio/sim/scenario.hpp"

using namespace quadvio;
using namespace quadvio::sim;

namespace {

std::string faultDir() {
  return std::string(QUADVIO_SOURCE_DIR) + "/config/faults";
}

Fault one(const std::string& yaml) {
  const auto f = readFaults(ConfigNode::fromString("faults:\n  - " + yaml, "f.yaml"));
  EXPECT_EQ(f.size(), 1u);
  return f.front();
}

ImuSample imuAt(int k) {
  ImuSample s;
  s.t_ns = fromMilliseconds(5 * k);
  s.gyro_rad_s = Vec3(0.01, -0.02, 0.03);
  s.accel_m_s2 = Vec3(0.1, -0.1, 9.81);
  return s;
}

// The samples delivered for 10 s of a 200 Hz IMU.
std::vector<ImuSample> runImu(FaultInjector& inj, int n = 2000) {
  std::vector<ImuSample> out;
  for (int k = 0; k < n; ++k) {
    for (const ImuSample& s : inj.imu(imuAt(k))) out.push_back(s);
  }
  return out;
}

FrameTracks tracksAt(Timestamp t, int n) {
  FrameTracks f;
  f.t_ns = t;
  for (int i = 0; i < n; ++i) {
    FeatureTrack ft;
    ft.id = static_cast<std::uint64_t>(i + 1);
    ft.left_px = Eigen::Vector2d(10.0 + i, 20.0 + i);
    ft.right_px = Eigen::Vector2d(5.0 + i, 20.0 + i);
    f.features.push_back(ft);
  }
  return f;
}

StereoFrame imagesAt(Timestamp t, std::uint8_t value) {
  StereoFrame f;
  f.t_ns = t;
  for (GrayImage* im : {&f.left, &f.right}) {
    im->width = 16;
    im->height = 4;
    auto px = std::make_shared<std::vector<std::uint8_t>>(64, value);
    (*px)[8] = 255;  // one bright pixel in the first row
    im->pixels = px;
  }
  return f;
}

}  // namespace

TEST(Faults, EveryShippedFileLoadsOneFaultAndEveryTypeHasAFile) {
  std::set<std::string> types;
  for (const auto& e : std::filesystem::directory_iterator(faultDir())) {
    if (e.path().extension() != ".yaml") continue;
    const std::vector<Fault> f = loadFaultFile(e.path().string());
    ASSERT_EQ(f.size(), 1u) << e.path();
    // One file per fault, named after it.
    EXPECT_EQ(e.path().stem().string(), toString(f[0].type));
    EXPECT_GT(f[0].duration_s, 0.0);
    types.insert(toString(f[0].type));
  }
  EXPECT_EQ(types.size(), faultTypeNames().size());
  // The magnitudes: a 2 s blackout, spikes on 1 % of samples of +5 rad/s or +50 m/s^2.
  const Fault b = loadFaultFile(faultDir() + "/camera_blackout.yaml").front();
  EXPECT_DOUBLE_EQ(b.duration_s, 2.0);
  const Fault s = loadFaultFile(faultDir() + "/imu_spikes.yaml").front();
  EXPECT_DOUBLE_EQ(s.probability, 0.01);
  EXPECT_DOUBLE_EQ(s.gyro_rad_s, 5.0);
  EXPECT_DOUBLE_EQ(s.accel_m_s2, 50.0);
}

TEST(Faults, KeysAreStrictPerType) {
  EXPECT_NO_THROW(one("{type: frame_drops, start_s: 1, duration_s: 2, probability: 0.5}"));
  // A misspelt key, another type's key, a missing key, an unknown type, a bad probability.
  EXPECT_THROW(one("{type: frame_drops, start_s: 1, duration_s: 2, probabilty: 0.5}"), ConfigError);
  EXPECT_THROW(one("{type: camera_blackout, start_s: 1, duration_s: 2, probability: 0.5}"),
               ConfigError);
  EXPECT_THROW(one("{type: frame_drops, start_s: 1, duration_s: 2}"), ConfigError);
  EXPECT_THROW(one("{type: lens_cap, start_s: 1, duration_s: 2}"), ConfigError);
  EXPECT_THROW(one("{type: frame_drops, start_s: 1, duration_s: 2, probability: 1.5}"),
               ConfigError);
  try {
    loadFaultFile(faultDir() + "/../scenarios/hover.yaml");
    ADD_FAILURE() << "a scenario file taken for a fault file";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("hover.yaml"), std::string::npos) << e.what();
  }
}

TEST(Faults, ImuSpikesHitTheRateAndMagnitudeAndFollowTheSeed) {
  const Fault f = loadFaultFile(faultDir() + "/imu_spikes.yaml").front();
  Fault g = f;
  g.start_s = 0.0;
  g.duration_s = 100.0;
  FaultInjector a({g}, 7, ImuSimParams{}), b({g}, 7, ImuSimParams{}), c({g}, 8, ImuSimParams{});
  const auto sa = runImu(a, 20000), sb = runImu(b, 20000), sc = runImu(c, 20000);
  ASSERT_EQ(sa.size(), 20000u);
  int spiked = 0, gyro = 0;
  bool differs = false;
  for (int k = 0; k < 20000; ++k) {
    const ImuSample ref = imuAt(k);
    EXPECT_EQ(sa[k].gyro_rad_s, sb[k].gyro_rad_s);  // same seed, same faults
    EXPECT_EQ(sa[k].accel_m_s2, sb[k].accel_m_s2);
    differs =
        differs || sa[k].accel_m_s2 != sc[k].accel_m_s2 || sa[k].gyro_rad_s != sc[k].gyro_rad_s;
    const Vec3 dg = sa[k].gyro_rad_s - ref.gyro_rad_s, da = sa[k].accel_m_s2 - ref.accel_m_s2;
    if (dg.isZero() && da.isZero()) continue;
    ++spiked;
    // One axis of one sensor, by exactly the magnitude.
    if (!dg.isZero()) {
      ++gyro;
      EXPECT_TRUE(da.isZero());
      EXPECT_NEAR(dg.cwiseAbs().maxCoeff(), 5.0, 1e-12);
      EXPECT_NEAR(dg.cwiseAbs().sum(), 5.0, 1e-12);
    } else {
      EXPECT_NEAR(da.cwiseAbs().maxCoeff(), 50.0, 1e-9);
      EXPECT_NEAR(da.cwiseAbs().sum(), 50.0, 1e-9);
    }
  }
  EXPECT_TRUE(differs);
  EXPECT_EQ(spiked, a.counts().imu_spiked);
  EXPECT_NEAR(spiked / 20000.0, 0.01, 0.003);
  EXPECT_NEAR(gyro / static_cast<double>(spiked), 0.5, 0.15);
}

TEST(Faults, ImuGapDuplicatesOutOfOrderAndJitter) {
  FaultInjector gap({one("{type: imu_gap, start_s: 1.0, duration_s: 0.5}")}, 1, ImuSimParams{});
  const auto g = runImu(gap);
  EXPECT_EQ(g.size(), 2000u - 100u);
  for (const ImuSample& s : g)
    EXPECT_FALSE(s.t_ns >= fromSeconds(1.0) && s.t_ns < fromSeconds(1.5));

  FaultInjector dup({one("{type: imu_duplicates, start_s: 0, duration_s: 10, probability: 0.1}")},
                    1, ImuSimParams{});
  const auto d = runImu(dup);
  EXPECT_EQ(static_cast<std::int64_t>(d.size()), 2000 + dup.counts().imu_duplicated);
  EXPECT_GT(dup.counts().imu_duplicated, 100);

  FaultInjector ooo({one("{type: imu_out_of_order, start_s: 0, duration_s: 10, probability: 0.1}")},
                    1, ImuSimParams{});
  const auto o = runImu(ooo);
  int backwards = 0;
  for (size_t k = 1; k < o.size(); ++k) backwards += o[k].t_ns < o[k - 1].t_ns ? 1 : 0;
  EXPECT_GT(backwards, 100);
  EXPECT_LE(o.size(), 2000u);  // every sample sent once (the last may still be held)
  EXPECT_GE(o.size(), 1999u);

  FaultInjector jit({one("{type: imu_jitter, start_s: 0, duration_s: 10, jitter_s: 0.002}")}, 1,
                    ImuSimParams{});
  const auto j = runImu(jit);
  double sq = 0.0;
  for (int k = 0; k < 2000; ++k) sq += std::pow(toSeconds(j[k].t_ns - imuAt(k).t_ns), 2);
  EXPECT_NEAR(std::sqrt(sq / 2000.0), 0.002, 0.0003);
}

TEST(Faults, ImuSaturationClipsAtTheSensorRange) {
  ImuSimParams p;
  p.accel_range_m_s2 = 49.0;
  FaultInjector sat({loadFaultFile(faultDir() + "/imu_saturation.yaml").front()}, 1, p);
  int clipped = 0;
  for (int k = 0; k < 12000; ++k) {
    for (const ImuSample& s : sat.imu(imuAt(k))) {
      EXPECT_LE(s.accel_m_s2.cwiseAbs().maxCoeff(), 49.0);
      clipped += s.accel_m_s2.cwiseAbs().maxCoeff() == 49.0 ? 1 : 0;
      if (s.t_ns < fromSeconds(20.0) || s.t_ns >= fromSeconds(22.0)) {
        EXPECT_EQ(s.accel_m_s2, imuAt(k).accel_m_s2);
      }
    }
  }
  EXPECT_GT(clipped, 100);  // of the 400 samples in the fault
}

TEST(Faults, CameraFaultsOnTracksAndImages) {
  FaultInjector inj({one("{type: camera_blackout, start_s: 1.0, duration_s: 1.0}"),
                     one("{type: camera_frozen, start_s: 3.0, duration_s: 1.0}"),
                     one("{type: right_camera_missing, start_s: 5.0, duration_s: 1.0}")},
                    1, ImuSimParams{});
  EXPECT_EQ(inj.tracks(tracksAt(fromSeconds(0.5), 30)).features.size(), 30u);
  EXPECT_TRUE(inj.tracks(tracksAt(fromSeconds(1.5), 30)).features.empty());
  EXPECT_EQ(inj.tracks(tracksAt(fromSeconds(2.5), 12)).features.size(), 12u);
  const FrameTracks frozen = inj.tracks(tracksAt(fromSeconds(3.5), 40));
  EXPECT_EQ(frozen.t_ns, fromSeconds(3.5));
  EXPECT_EQ(frozen.features.size(), 12u);  // the frame before the fault, restamped
  const FrameTracks mono = inj.tracks(tracksAt(fromSeconds(5.5), 20));
  ASSERT_EQ(mono.features.size(), 20u);
  for (const FeatureTrack& t : mono.features) EXPECT_FALSE(t.right_px.has_value());

  FaultInjector img({one("{type: camera_blackout, start_s: 1.0, duration_s: 1.0}"),
                     one("{type: exposure_jump, start_s: 3.0, duration_s: 1.0, gain: 2.5}"),
                     one("{type: motion_blur, start_s: 5.0, duration_s: 1.0, length_px: 5}"),
                     one("{type: right_camera_missing, start_s: 7.0, duration_s: 1.0}")},
                    1, ImuSimParams{});
  const StereoFrame black = img.images(imagesAt(fromSeconds(1.5), 100));
  EXPECT_EQ(*std::max_element(black.left.pixels->begin(), black.left.pixels->end()), 0);
  EXPECT_EQ(*std::max_element(black.right.pixels->begin(), black.right.pixels->end()), 0);
  const StereoFrame bright = img.images(imagesAt(fromSeconds(3.5), 100));
  EXPECT_EQ((*bright.left.pixels)[0], 250);
  EXPECT_EQ((*bright.left.pixels)[8], 255);  // clipped
  const StereoFrame blurred = img.images(imagesAt(fromSeconds(5.5), 0));
  // The bright pixel spread over 5: 255 / 5 = 51 at x = 6..10.
  for (int x = 6; x <= 10; ++x) EXPECT_EQ((*blurred.left.pixels)[x], 51) << x;
  EXPECT_EQ((*blurred.left.pixels)[5], 0);
  EXPECT_TRUE(img.images(imagesAt(fromSeconds(7.5), 100)).right.empty());
  EXPECT_EQ((*img.images(imagesAt(fromSeconds(8.5), 100)).left.pixels)[0], 100);  // after all
}

TEST(Faults, FrameDropsRangeAndAttitudeFaults) {
  FaultInjector inj({one("{type: frame_drops, start_s: 0, duration_s: 100, probability: 0.3}"),
                     one("{type: range_outliers, start_s: 0, duration_s: 50, probability: 0.2}"),
                     one("{type: range_dropouts, start_s: 50, duration_s: 50, probability: 0.5}"),
                     one("{type: attitude_frozen, start_s: 1.0, duration_s: 1.0}")},
                    3, ImuSimParams{});
  int dropped = 0;
  for (int k = 0; k < 1000; ++k) dropped += inj.dropFrame(fromMilliseconds(77 * k)) ? 1 : 0;
  EXPECT_NEAR(dropped / 1000.0, 0.3, 0.05);
  int outliers = 0, dropouts = 0;
  for (int k = 0; k < 2000; ++k) {
    RangeSample r;
    r.t_ns = fromMilliseconds(50 * k);
    r.range_m = 1.5;
    const RangeSample o = inj.range(r, 0.15);
    if (!o.valid) ++dropouts;
    if (o.valid && o.range_m != 1.5) {
      ++outliers;
      EXPECT_GE(o.range_m, 0.15);
      EXPECT_LT(o.range_m, 1.5);  // multipath: a nearer echo
      EXPECT_LT(r.t_ns, fromSeconds(50.0));
    }
  }
  EXPECT_NEAR(outliers / 1000.0, 0.2, 0.05);
  EXPECT_NEAR(dropouts / 1000.0, 0.5, 0.06);
  AttitudeSample a;
  a.t_ns = fromSeconds(0.99);
  a.q_W_B = Quat(Eigen::AngleAxisd(0.1, Vec3::UnitX()));
  inj.attitude(a);
  AttitudeSample b = a;
  b.t_ns = fromSeconds(1.5);
  b.q_W_B = Quat(Eigen::AngleAxisd(0.3, Vec3::UnitX()));
  const AttitudeSample f = inj.attitude(b);
  EXPECT_EQ(f.t_ns, b.t_ns);
  EXPECT_TRUE(f.q_W_B.isApprox(a.q_W_B));
  b.t_ns = fromSeconds(2.5);
  EXPECT_TRUE(inj.attitude(b).q_W_B.isApprox(b.q_W_B));
}

TEST(Faults, AScenarioCarriesAFaultsList) {
  const std::string dir = ::testing::TempDir() + "/quadvio_faults_scenario";
  std::filesystem::create_directories(dir);
  const std::string src = std::string(QUADVIO_SOURCE_DIR) + "/config/scenarios/hover.yaml";
  std::ifstream in(src);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Paths in the scenario are relative to its folder: point them back at the shipped files.
  for (const char* key : {"../vehicles/", "../sensors/"}) {
    const size_t p = text.find(key);
    ASSERT_NE(p, std::string::npos);
    text.replace(p, 3, std::string(QUADVIO_SOURCE_DIR) + "/config/");
  }
  const std::string path = dir + "/hover_blackout.yaml";
  std::ofstream(path) << text
                      << "faults:\n  - {type: camera_blackout, start_s: 20.0, duration_s: 2.0}\n";
  const Scenario s = loadScenario(path);
  ASSERT_EQ(s.faults.size(), 1u);
  EXPECT_EQ(s.faults[0].type, FaultType::kCameraBlackout);
  std::ofstream(path) << text << "faults:\n  - {type: camera_blackout, start_s: 20.0}\n";
  EXPECT_THROW(loadScenario(path), ConfigError);
}
