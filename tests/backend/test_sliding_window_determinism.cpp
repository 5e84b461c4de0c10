// The sliding window is bit-reproducible: the same streams give byte-identical estimates whatever
// the heap looked like before and during the run (other allocations, another thread's arena).
// Ceres orders an elimination group's parameter blocks by address; before the window kept its
// landmark blocks in one array and each state in a group of its own, a longer file path on the
// command line changed the 10th digit of a compare cell (docs/results/determinism.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <memory>
#include <random>
#include <thread>
#include <vector>

#include "quadvio/backend/sliding_window.hpp"
#include "quadvio/sim/feature_camera.hpp"
#include "quadvio/sim/replay.hpp"
#include "quadvio/sim/trajectory_spline.hpp"
#include "sliding_window_fixtures.hpp"

namespace quadvio::backend {
namespace {

using namespace test_fixtures;

// Allocates blocks of assorted sizes and frees most of them in a shuffled order, so that the
// allocator hands the estimator's next allocations out at other addresses and in another order.
class HeapShuffler {
 public:
  explicit HeapShuffler(std::uint32_t seed) : rng_(seed) {}
  void shuffle(int blocks) {
    std::uniform_int_distribution<std::size_t> size(8, 600);
    std::vector<std::unique_ptr<char[]>> fresh;
    for (int i = 0; i < blocks; ++i) {
      const std::size_t n = size(rng_);
      fresh.emplace_back(new char[n]);
      std::memset(fresh.back().get(), 0, n);
    }
    std::shuffle(fresh.begin(), fresh.end(), rng_);
    for (auto& b : fresh) {
      if (rng_() % 4 == 0) kept_.push_back(std::move(b));  // some stay: holes in the heap
    }
  }

 private:
  std::mt19937 rng_;
  std::vector<std::unique_ptr<char[]>> kept_;
};

// The bytes of every frame estimate (time, pose, velocity, biases, covariance) of a short
// simulated flight; with a shuffler, the heap is shuffled before the run and at each frame.
std::vector<double> run(const SimSetup& setup, HeapShuffler* shuffler) {
  if (shuffler != nullptr) shuffler->shuffle(3000);
  WindowFlight f(setup, makeTrajectory(1.0, 5.0, 1.0), 3,
                 setup.featureCamera(setup.sensors.camera.pixel_noise_px, 150, 103),
                 shippedOptions());
  std::vector<double> out;
  Timestamp last_t = -1;
  while (!f.replay.done()) {
    f.replay.step(&f.feeder);
    const StateEstimate e = f.est.frameEstimate();
    if (!f.est.initialised() || e.t_ns == last_t) continue;
    last_t = e.t_ns;
    if (shuffler != nullptr) shuffler->shuffle(50);
    out.push_back(static_cast<double>(e.t_ns));
    out.insert(out.end(), e.T_W_B.translation().data(), e.T_W_B.translation().data() + 3);
    out.insert(out.end(), e.T_W_B.quaternion().coeffs().data(),
               e.T_W_B.quaternion().coeffs().data() + 4);
    out.insert(out.end(), e.v_W_m_s.data(), e.v_W_m_s.data() + 3);
    out.insert(out.end(), e.bias_gyro_rad_s.data(), e.bias_gyro_rad_s.data() + 3);
    out.insert(out.end(), e.bias_accel_m_s2.data(), e.bias_accel_m_s2.data() + 3);
    if (e.covariance) out.insert(out.end(), e.covariance->data(), e.covariance->data() + 225);
  }
  EXPECT_GT(f.est.stats().num_marginalisations, 0);
  return out;
}

bool sameBytes(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

TEST(SlidingWindowDeterminism, SameEstimatesWhateverTheHeapLooksLike) {
  const SimSetup setup = makeSimSetup();
  const std::vector<double> ref = run(setup, nullptr);
  ASSERT_GT(ref.size(), 1000u);
  for (std::uint32_t seed : {1u, 2u}) {
    HeapShuffler shuffler(seed);
    EXPECT_TRUE(sameBytes(run(setup, &shuffler), ref)) << "heap shuffled with seed " << seed;
  }
}

// As `quadvio compare --jobs 2`: two runs at once on two threads (two malloc arenas).
TEST(SlidingWindowDeterminism, SameEstimatesOnTwoThreadsAtOnce) {
  const SimSetup setup = makeSimSetup();
  const std::vector<double> ref = run(setup, nullptr);
  std::vector<double> a, b;
  std::thread ta([&] {
    HeapShuffler s(3);
    a = run(setup, &s);
  });
  std::thread tb([&] { b = run(setup, nullptr); });
  ta.join();
  tb.join();
  EXPECT_TRUE(sameBytes(a, ref));
  EXPECT_TRUE(sameBytes(b, ref));
}

// Ceres' time budget is wall-clock: an update that hits it stops after fewer iterations on a
// loaded machine. The shipped file sets none (max_iterations bounds the work).
TEST(SlidingWindowDeterminism, ShippedSolverHasNoWallClockBudget) {
  EXPECT_EQ(shippedOptions().solver.max_time_s, 0.0);
  EXPECT_EQ(SlidingWindowOptions{}.solver.max_time_s, 0.0);
}

}  // namespace
}  // namespace quadvio::backend
