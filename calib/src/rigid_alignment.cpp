#include "quadvio/calib/rigid_alignment.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <random>

namespace quadvio::calib {

namespace {

std::optional<RigidFit> alignSubset(const std::vector<Vec3>& X_p, const std::vector<Vec3>& X_c,
                                    const std::vector<int>& idx, const std::vector<double>* w) {
  const size_t n = idx.size();
  if (n < 3) return std::nullopt;
  auto weight = [&](int i) { return w ? (*w)[i] : 1.0; };
  // (7.12)-(7.13): centroids (weighted when weights are given).
  Vec3 mean_p = Vec3::Zero(), mean_c = Vec3::Zero();
  double sum_w = 0.0;
  for (int i : idx) {
    mean_p += weight(i) * X_p[i];
    mean_c += weight(i) * X_c[i];
    sum_w += weight(i);
  }
  if (!(sum_w > 0.0)) return std::nullopt;
  mean_p /= sum_w;
  mean_c /= sum_w;
  // (7.14): Sigma_pc = 1/n sum Xc~ Xp~^T.
  Mat3 sigma = Mat3::Zero();
  double spread = 0.0;
  for (int i : idx) {
    const Vec3 dp = X_p[i] - mean_p;
    sigma += weight(i) * (X_c[i] - mean_c) * dp.transpose();
    spread += dp.squaredNorm();
  }
  sigma /= sum_w;
  if (!sigma.allFinite() || !(spread > 0.0)) return std::nullopt;
  const Eigen::JacobiSVD<Mat3> svd(sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Vec3 s = svd.singularValues();
  // Collinear or coincident points leave the rotation about their line free: the second singular
  // value vanishes relative to the first. (Coplanar points, s3 = 0, are fine thanks to (7.16).)
  if (!(s(1) > 1e-9 * s(0))) return std::nullopt;
  const Mat3 U = svd.matrixU(), V = svd.matrixV();
  // (7.15)-(7.16): R = U S~ V^T, S~ = diag(1, 1, -1) when det(U) det(V) < 0 (a reflection).
  RigidFit fit;
  Vec3 s_tilde(1.0, 1.0, 1.0);
  if (U.determinant() * V.determinant() < 0.0) {
    s_tilde(2) = -1.0;
    fit.reflection_fixed = true;
  }
  const Mat3 R = U * s_tilde.asDiagonal() * V.transpose();
  const Vec3 T = mean_c - R * mean_p;  // (7.17)
  if (!R.allFinite() || !T.allFinite()) return std::nullopt;
  fit.T_c_p = SE3(R, T);
  double e2 = 0.0;  // (7.11)
  for (int i : idx) e2 += weight(i) * (X_c[i] - R * X_p[i] - T).squaredNorm();
  fit.rms_m = std::sqrt(e2 / sum_w);
  return fit;
}

bool validInput(const std::vector<Vec3>& X_p, const std::vector<Vec3>& X_c,
                const std::vector<double>* w) {
  if (X_p.size() != X_c.size() || X_p.size() < 3) return false;
  if (w && w->size() != X_p.size()) return false;
  for (size_t i = 0; i < X_p.size(); ++i) {
    if (!X_p[i].allFinite() || !X_c[i].allFinite()) return false;
    if (w && !((*w)[i] > 0.0 && std::isfinite((*w)[i]))) return false;
  }
  return true;
}

}  // namespace

std::optional<RigidFit> alignPointSets(const std::vector<Vec3>& X_p, const std::vector<Vec3>& X_c,
                                       const std::vector<double>* weights) {
  if (!validInput(X_p, X_c, weights)) return std::nullopt;
  std::vector<int> idx(X_p.size());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<int>(i);
  return alignSubset(X_p, X_c, idx, weights);
}

std::optional<RansacFit> ransacAlignPointSets(const std::vector<Vec3>& X_p,
                                              const std::vector<Vec3>& X_c,
                                              const RigidResidual& residual, double threshold,
                                              const RansacOptions& o,
                                              const std::vector<double>* weights) {
  if (!validInput(X_p, X_c, weights)) return std::nullopt;
  const int n = static_cast<int>(X_p.size());
  auto inliersOf = [&](const SE3& T) {
    std::vector<int> in;
    for (int i = 0; i < n; ++i) {
      const double r = residual(T, static_cast<size_t>(i));
      if (std::isfinite(r) && r <= threshold) in.push_back(i);
    }
    return in;
  };
  std::mt19937_64 rng(o.seed);
  std::vector<int> best;
  int needed = std::max(1, o.max_iterations);
  int it = 0;
  for (; it < needed && it < o.max_iterations; ++it) {
    // A minimal sample of 3 distinct pairs (7.11 needs at least three).
    int a = static_cast<int>(rng() % static_cast<std::uint64_t>(n)), b = a, c = a;
    while (b == a) b = static_cast<int>(rng() % static_cast<std::uint64_t>(n));
    while (c == a || c == b) c = static_cast<int>(rng() % static_cast<std::uint64_t>(n));
    const auto hyp = alignSubset(X_p, X_c, {a, b, c}, nullptr);
    if (!hyp) continue;
    std::vector<int> in = inliersOf(hyp->T_c_p);
    if (in.size() > best.size()) {
      // Local optimisation (LO-RANSAC): a minimal sample of noisy stereo points is often only
      // roughly right; refitting on its inliers before scoring lets it gather its true consensus.
      if (in.size() >= 3) {
        const auto lo = alignSubset(X_p, X_c, in, weights);
        if (lo) {
          std::vector<int> lo_in = inliersOf(lo->T_c_p);
          if (lo_in.size() > in.size()) in = std::move(lo_in);
        }
      }
      best = std::move(in);
      // Adaptive stop: N = log(1 - p) / log(1 - w^3) for the inlier ratio w seen so far.
      const double w = static_cast<double>(best.size()) / n;
      const double denom = std::log(1.0 - w * w * w);
      if (denom < 0.0) {
        const double N = std::log(1.0 - o.confidence) / denom;
        needed = std::isfinite(N) ? static_cast<int>(std::ceil(std::max(N, 1.0))) : needed;
      } else {
        needed = 0;  // w = 1: every sample is all-inlier
      }
    }
  }
  if (static_cast<int>(best.size()) < std::max(3, o.min_inliers)) return std::nullopt;
  // Refit on all inliers (the book, after [62]); again while the inlier set changes.
  auto fit = alignSubset(X_p, X_c, best, weights);
  if (!fit) return std::nullopt;
  for (int round = 0; round < o.refit_rounds; ++round) {
    std::vector<int> in = inliersOf(fit->T_c_p);
    if (in == best || static_cast<int>(in.size()) < std::max(3, o.min_inliers)) break;
    auto refit = alignSubset(X_p, X_c, in, weights);
    if (!refit) break;
    fit = refit;
    best = std::move(in);
  }
  RansacFit out;
  out.fit = *fit;
  out.inliers = std::move(best);
  out.iterations = it;
  return out;
}

}  // namespace quadvio::calib
