// The IMU gate (backend/imu_gate.hpp): one-sample spikes are dropped, real motion (steps, fast
// oscillation, the real EuRoC V1_02 flight) is not, saturation is flagged; strict config.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "quadvio/backend/imu_gate.hpp"
#include "quadvio/backend/sliding_window.hpp"
#include "quadvio/core/asl_dataset.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {
namespace {

// 200 Hz samples of a smooth motion with white noise (the book IMU's densities at 200 Hz:
// 2.4e-3 rad/s and 0.028 m/s^2 per sample) plus an optional rotor vibration on the accelerometer.
std::vector<ImuSample> smoothStream(int n, double vibration_m_s2, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<ImuSample> out;
  for (int k = 0; k < n; ++k) {
    const double t = 0.005 * k;
    ImuSample s;
    s.t_ns = fromMilliseconds(5 * k);
    s.gyro_rad_s = Vec3(0.8 * std::sin(1.3 * t), 0.5 * std::cos(0.7 * t), 0.3 * std::sin(0.4 * t));
    s.accel_m_s2 = Vec3(1.5 * std::sin(0.9 * t), 1.0 * std::cos(1.1 * t), 9.81);
    for (int a = 0; a < 3; ++a) {
      s.gyro_rad_s[a] += 2.4e-3 * g(rng);
      s.accel_m_s2[a] += 0.028 * g(rng) + vibration_m_s2 * std::sin(2.0 * M_PI * 37.0 * t + a);
    }
    out.push_back(s);
  }
  return out;
}

struct Outcome {
  std::vector<Timestamp> spikes, saturated;
  std::vector<ImuSample> released;
};

Outcome runGate(ImuGate& gate, const std::vector<ImuSample>& in) {
  Outcome o;
  for (const ImuSample& s : in) {
    const auto d = gate.push(s);
    if (!d) continue;
    if (d->verdict == ImuGate::Verdict::kSpike) {
      o.spikes.push_back(d->sample.t_ns);
    } else {
      o.released.push_back(d->sample);
      if (d->verdict == ImuGate::Verdict::kSaturated) o.saturated.push_back(d->sample.t_ns);
    }
  }
  return o;
}

TEST(ImuGate, DropsOneAndTwoSampleSpikesAndNothingElse) {
  std::vector<ImuSample> in = smoothStream(2000, 0.0, 3);
  in[500].gyro_rad_s.x() += 5.0;  // the magnitudes
  in[900].accel_m_s2.y() += 50.0;
  in[1300].gyro_rad_s.z() -= 5.0;
  in[1301].accel_m_s2.z() -= 50.0;  // two spikes in a row, on different sensors
  in[1600].gyro_rad_s.y() += 5.0;   // and two in a row on the same axis
  in[1601].gyro_rad_s.y() += 5.0;
  ImuGate gate;
  const Outcome o = runGate(gate, in);
  EXPECT_EQ(o.spikes, (std::vector<Timestamp>{in[500].t_ns, in[900].t_ns, in[1300].t_ns,
                                              in[1301].t_ns, in[1600].t_ns, in[1601].t_ns}));
  EXPECT_EQ(gate.counts().spikes, 6);
  EXPECT_EQ(o.released.size(), in.size() - 2 - 6);  // the last two are held back
  ASSERT_EQ(gate.pending().size(), 2u);
  EXPECT_EQ(gate.pending().back().t_ns, in.back().t_ns);
}

TEST(ImuGate, AcceptsRealSteps) {
  // A step in rate (a sudden manoeuvre) and in specific force (an impact that lasts): the next
  // sample stays off, so it is motion, not a spike.
  std::vector<ImuSample> in = smoothStream(1000, 0.0, 4);
  for (size_t k = 400; k < in.size(); ++k) in[k].gyro_rad_s.y() += 3.0;
  for (size_t k = 700; k < in.size(); ++k) in[k].accel_m_s2.x() += 30.0;
  ImuGate gate;
  const Outcome o = runGate(gate, in);
  EXPECT_TRUE(o.spikes.empty()) << o.spikes.size() << " dropped, first at "
                                << formatSeconds(o.spikes.front());
}

TEST(ImuGate, AcceptsFastOscillationAndHeavyVibration) {
  // 6 m/s^2 of rotor vibration at 37 Hz and a 10 Hz, 3 rad/s wobble: large sample-to-sample
  // changes, all of them motion.
  std::vector<ImuSample> in = smoothStream(4000, 6.0, 5);
  for (size_t k = 0; k < in.size(); ++k) {
    in[k].gyro_rad_s.x() += 3.0 * std::sin(2.0 * M_PI * 10.0 * 0.005 * static_cast<double>(k));
  }
  ImuGate gate;
  const Outcome o = runGate(gate, in);
  EXPECT_TRUE(o.spikes.empty()) << o.spikes.size() << " dropped";
  // And a spike on top of the vibration is still found.
  in[2000].accel_m_s2.x() += 50.0;
  ImuGate gate2;
  EXPECT_EQ(runGate(gate2, in).spikes, std::vector<Timestamp>{in[2000].t_ns});
}

TEST(ImuGate, FlagsSaturationAndKeepsTheSample) {
  std::vector<ImuSample> in = smoothStream(600, 0.0, 6);
  for (size_t k = 300; k < 340; ++k) in[k].gyro_rad_s.z() = 5.23599;  // clipped at the range
  ImuGateOptions go;
  go.gyro_range_rad_s = 5.23599;
  go.accel_range_m_s2 = 49.0;
  ImuGate gate(go);
  const Outcome o = runGate(gate, in);
  EXPECT_EQ(o.saturated.size(), 40u);
  // The first clipped sample is a step (the next stays up), not a spike; the last is the step
  // back down.
  EXPECT_TRUE(o.spikes.empty());
  // A reading beyond the range no sensor of that range gives: dropped, even without history.
  ImuGate fresh(go);
  std::vector<ImuSample> two = {in[0], in[1], in[2]};
  two[0].accel_m_s2.z() = 59.8;  // 9.81 + 50 on a +-49 m/s^2 sensor
  EXPECT_EQ(runGate(fresh, two).spikes, std::vector<Timestamp>{in[0].t_ns});
  ASSERT_TRUE(gate.lastSaturatedNs().has_value());
  EXPECT_EQ(*gate.lastSaturatedNs(), in[339].t_ns);
}

TEST(ImuGate, DisabledPassesEverythingAtOnce) {
  std::vector<ImuSample> in = smoothStream(100, 0.0, 7);
  in[50].gyro_rad_s.x() += 5.0;
  ImuGateOptions go;
  go.enabled = false;
  ImuGate gate(go);
  for (const ImuSample& s : in) {
    const auto d = gate.push(s);
    ASSERT_TRUE(d.has_value());
    EXPECT_EQ(d->sample.t_ns, s.t_ns);
    EXPECT_EQ(d->verdict, ImuGate::Verdict::kAccepted);
  }
}

TEST(ImuGate, PlausibleJudgesThePendingSampleOnThePastAlone) {
  std::vector<ImuSample> in = smoothStream(50, 0.0, 8);
  ImuGate gate;
  for (const ImuSample& s : in) gate.push(s);
  ImuSample next = in.back();
  next.t_ns += fromMilliseconds(5);
  EXPECT_TRUE(gate.plausible(next));
  next.accel_m_s2.z() += 50.0;
  EXPECT_FALSE(gate.plausible(next));
}

TEST(ImuGate, CausalCheckDropsShortGlitchesAndAcceptsSteps) {
  std::vector<ImuSample> in = smoothStream(1000, 0.0, 9);
  in[200].accel_m_s2.x() += 50.0;
  in[300].gyro_rad_s.y() += 5.0;
  in[301].gyro_rad_s.y() += 5.0;
  for (size_t k = 600; k < in.size(); ++k) in[k].gyro_rad_s.z() += 3.0;  // a real step
  ImuGate gate;
  std::vector<size_t> dropped;
  for (size_t k = 0; k < in.size(); ++k) {
    if (gate.check(in[k]) == ImuGate::Verdict::kSpike) dropped.push_back(k);
  }
  // The glitches, and the first max_spike_samples samples of the step (causal: it cannot know).
  EXPECT_EQ(dropped, (std::vector<size_t>{200, 300, 301, 600, 601}));
}

TEST(ImuGate, ConfigIsStrict) {
  const std::string ok =
      "imu_gate: {enabled: true, past_samples: 8, max_spike_samples: 2, threshold_mad: 8.0, "
      "min_gyro_jump_rad_s: 1.0, "
      "min_accel_jump_m_s2: 10.0, gyro_range_rad_s: 5.23599, accel_range_m_s2: 49.0, "
      "saturation_margin: 0.01}";
  const ImuGateOptions o =
      ImuGateOptions::fromConfig(ConfigNode::fromString(ok, "g.yaml").child("imu_gate"));
  EXPECT_EQ(o.past_samples, 8);
  EXPECT_DOUBLE_EQ(o.accel_range_m_s2, 49.0);
  std::string bad = ok;
  bad.replace(bad.find("threshold_mad"), 13, "treshold_mad");
  EXPECT_THROW(ImuGateOptions::fromConfig(ConfigNode::fromString(bad, "g.yaml").child("imu_gate")),
               ConfigError);
  ImuGateOptions few;
  few.past_samples = 2;
  EXPECT_THROW(ImuGate{few}, Error);
}

// The real V1_02_medium flight (aggressive: up to about 2 rad/s and several m/s^2 of manoeuvre on
// rotor vibration): with the window's shipped gate, count the samples it would drop (false
// positives) and flag; then spike 1 % of them as the fault does and count the hits.
TEST(ImuGate, RealEurocFlightIsNotGatedAndItsSpikesAre) {
  const AslDataset ds = AslDataset::open(std::string(QUADVIO_DATA_DIR) + "/euroc_v1_02_imu_gt");
  const std::vector<ImuSample>& imu = ds.imu();
  ASSERT_GT(imu.size(), 7000u);
  const ImuGateOptions go = loadSlidingWindowOptions(std::string(QUADVIO_SOURCE_DIR) +
                                                     "/config/estimators/sliding_window.yaml")
                                .imu_gate;
  double max_rate = 0.0, max_accel_dev = 0.0;
  for (const ImuSample& s : imu) {
    max_rate = std::max(max_rate, s.gyro_rad_s.cwiseAbs().maxCoeff());
    max_accel_dev = std::max(max_accel_dev, (s.accel_m_s2.norm() - 9.81));
  }
  ImuGate clean_gate(go);
  const Outcome clean = runGate(clean_gate, imu);
  std::printf(
      "[imu gate] EuRoC V1_02 (%zu samples, |rate| up to %.2f rad/s, |f| - g up to %.2f "
      "m/s^2): %zu dropped as spikes, %zu flagged saturated\n",
      imu.size(), max_rate, max_accel_dev, clean.spikes.size(), clean.saturated.size());
  EXPECT_TRUE(clean.spikes.empty());
  EXPECT_TRUE(clean.saturated.empty());

  std::vector<ImuSample> faulty = imu;
  std::mt19937_64 rng(18);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Timestamp> injected;
  for (size_t k = 10; k < faulty.size(); ++k) {
    if (u(rng) >= 0.01) continue;
    const int axis = static_cast<int>(u(rng) * 3.0) % 3;
    if (u(rng) < 0.5) {
      faulty[k].gyro_rad_s[axis] += 5.0;
    } else {
      faulty[k].accel_m_s2[axis] += 50.0;
    }
    injected.push_back(faulty[k].t_ns);
  }
  ImuGate gate(go);
  const Outcome o = runGate(gate, faulty);
  size_t hits = 0;
  for (Timestamp t : o.spikes) hits += std::count(injected.begin(), injected.end(), t);
  std::printf("[imu gate] EuRoC V1_02 with %zu spikes (1 %%): %zu dropped, %zu of them spikes\n",
              injected.size(), o.spikes.size(), hits);
  EXPECT_EQ(hits, o.spikes.size());  // nothing real dropped
  EXPECT_GE(static_cast<double>(hits), 0.98 * static_cast<double>(injected.size()));
}

// The whole V1_01_easy IMU stream of euroc_v1_01_micro (145 s: rotors spinning up, take-off,
// flight, landing): no sample dropped.
TEST(ImuGate, RealEurocTakeOffFlightAndLandingAreNotGated) {
  const AslDataset ds = AslDataset::open(std::string(QUADVIO_DATA_DIR) + "/euroc_v1_01_micro");
  const ImuGateOptions go = loadSlidingWindowOptions(std::string(QUADVIO_SOURCE_DIR) +
                                                     "/config/estimators/sliding_window.yaml")
                                .imu_gate;
  ImuGate gate(go);
  const Outcome o = runGate(gate, ds.imu());
  std::printf("[imu gate] EuRoC V1_01 whole flight (%zu samples): %zu dropped, %zu saturated\n",
              ds.imu().size(), o.spikes.size(), o.saturated.size());
  EXPECT_TRUE(o.spikes.empty());
  EXPECT_TRUE(o.saturated.empty());
}

}  // namespace
}  // namespace quadvio::backend
