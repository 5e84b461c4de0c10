#pragma once
// Monte Carlo of the landing pad's position from noisy centroids (the test of the first-order
// covariance and the table tool's covariance table draw the same samples).
#include <array>
#include <random>
#include <vector>

#include "quadvio/frontend/landing_pad.hpp"

namespace quadvio::test {

struct PadPositionSpread {
  Vec3 mean = Vec3::Zero();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();  ///< sample covariance of p_P_C [m^2]
  int not_ok = 0;  ///< samples whose pose status was not ok (their translation still counts)
};

/// p_P_C from `samples` draws of the four centroids `c` with white noise of sigma_px on each
/// coordinate (std::mt19937 seeded with `seed`), bias correction on.
inline PadPositionSpread padPositionSpread(const frontend::LandingPadDetector& d,
                                           const std::array<Eigen::Vector2d, 4>& c, double sigma_px,
                                           int samples, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, sigma_px);
  const int N = samples;
  std::vector<Vec3> p;
  PadPositionSpread s;
  for (int k = 0; k < N; ++k) {
    std::array<Eigen::Vector2d, 4> q = c;
    for (auto& x : q) x += Eigen::Vector2d(n(rng), n(rng));
    const PadObservation obs = d.poseFromCentroids(q, 0, true);
    if (obs.status != VisionStatus::kOk) ++s.not_ok;
    p.push_back(obs.T_P_C.translation());
    s.mean += p.back() / N;
  }
  for (const Vec3& x : p) s.cov += (x - s.mean) * (x - s.mean).transpose() / (N - 1);
  return s;
}

}  // namespace quadvio::test
