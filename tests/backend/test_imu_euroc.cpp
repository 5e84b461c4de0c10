// IMU preintegration against the real EuRoC V1_02 recording (issue 6): over 0.5 s and 1 s windows
// the motion predicted from the ground-truth start state and biases [F(33), F(44)] is compared
// with the ground truth at the end, and the NEES of the 9-dim IMU residual [F(45)] is reported
// against (a) the covariance propagated with the datasheet densities of imu0/sensor.yaml
// [F(62)-(63)] and (b) a model of the IMU-vs-reference discrepancy, a sum of covariance terms each
// linear in one variance (fitted by maximum likelihood):
//   - in-flight white noise: the propagated covariance per unit gyro / accelerometer density;
//   - the ground truth's bias error, constant over a window, through d r / d b_i [F, App. C];
//   - the ground truth's own per-row position / orientation / velocity noise at both ends,
//     through the residual's Jacobians w.r.t. the states at i and j;
//   - a first-order Gauss-Markov accelerometer-frame error (time constant kGaussMarkovTau_s);
//   - the datasheet bias random walk over the window (fixed).
// docs/backend.md, "IMU preintegration on real data", gives the derivation and the numbers.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "quadvio/backend/factors/imu_factor.hpp"
#include "quadvio/backend/imu_preintegration.hpp"
#include "quadvio/core/asl_dataset.hpp"
#include "test_util.hpp"

namespace quadvio::backend {
namespace {

using Mat96 = Eigen::Matrix<double, 9, 6>;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}
double mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

/// One window [t_i, t_j] between two ground-truth rows.
struct Window {
  double t_start_s = 0.0;  ///< since the first IMU sample
  double T_s = 0.0;
  Vec9 r;                  ///< imuResidual at the ground-truth states, ground-truth bias at i
  Mat9 C_sheet;            ///< propagated covariance with the datasheet densities
  Mat9 U_g;                ///< propagated covariance per unit gyro density ((rad/s)^2/Hz)
  Mat9 U_a;                ///< propagated covariance per unit accelerometer density ((m/s^2)^2/Hz)
  Mat96 J_b;               ///< d r / d b_i
  ImuResidualJacobians J;  ///< d r / d (pose, velocity) at i and j
  Mat9 M_gm = Mat9::Zero();  ///< covariance of a unit-variance Gauss-Markov accel error
  double rot_err_deg = 0.0, vel_err_m_s = 0.0, pos_err_m = 0.0;
};

ImuNoiseParams withDensities(ImuNoiseParams n, double gyro, double accel) {
  n.gyro_noise_density = gyro;
  n.accel_noise_density = accel;
  return n;
}

/// The (dv, dp) covariance of the midpoint preintegration when the accelerometer error is a
/// first-order Gauss-Markov process in B of unit variance per axis and time constant tau:
/// Cov(e_k, e_l) = rho^|k-l| I, rho = exp(-dt / tau). Sample k enters the steps k-1 and k with
/// weight 1/2 [the midpoint step]: d(dv) = dt/2 dR_k e_k, d(dp) = dt/2 (T - t_s - dt/2) dR_k e_k
/// for step s starting at t_s. With w_k the 6x3 sum of these, the covariance is
/// sum_k w_k w_k^T + sum_k (w_k h_k^T + h_k w_k^T), h_k = rho (h_k-1 + w_k-1), O(N).
Mat9 gaussMarkovAccelCovariance(const std::vector<ImuSample>& s, const ImuBias& bias,
                                double tau_s) {
  const size_t n = s.size();
  const double T = toSeconds(s.back().t_ns - s.front().t_ns);
  std::vector<Mat3> dR(n);
  Quat q = Quat::Identity();
  dR[0] = Mat3::Identity();
  for (size_t k = 0; k + 1 < n; ++k) {
    const double dt = toSeconds(s[k + 1].t_ns - s[k].t_ns);
    q = (q * expSO3((0.5 * (s[k].gyro_rad_s + s[k + 1].gyro_rad_s) - bias.gyro_rad_s) * dt))
            .normalized();
    dR[k + 1] = q.toRotationMatrix();
  }
  using Mat63 = Eigen::Matrix<double, 6, 3>;
  std::vector<Mat63> w(n, Mat63::Zero());
  for (size_t k = 0; k + 1 < n; ++k) {  // step k: samples k and k+1
    const double dt = toSeconds(s[k + 1].t_ns - s[k].t_ns);
    const double t_s = toSeconds(s[k].t_ns - s.front().t_ns);
    for (size_t j : {k, k + 1}) {
      w[j].topRows<3>() += 0.5 * dt * dR[j];
      w[j].bottomRows<3>() += 0.5 * dt * (T - t_s - 0.5 * dt) * dR[j];
    }
  }
  Eigen::Matrix<double, 6, 6> S = Eigen::Matrix<double, 6, 6>::Zero();
  Mat63 h = Mat63::Zero();
  for (size_t k = 0; k < n; ++k) {
    if (k > 0) {
      const double rho = std::exp(-toSeconds(s[k].t_ns - s[k - 1].t_ns) / tau_s);
      h = rho * (h + w[k - 1]);
    }
    S += w[k] * w[k].transpose() + w[k] * h.transpose() + h * w[k].transpose();
  }
  Mat9 M = Mat9::Zero();
  M.bottomRightCorner<6, 6>() = S;
  return M;
}

/// Time constant of the Gauss-Markov term: the likelihood of the whole-recording fit is flat
/// between 0.35 and 0.7 s and falls off outside (docs/backend.md: the negative log-likelihood is
/// 8245 higher at 0.2 s, 763 at 2 s).
constexpr double kGaussMarkovTau_s = 0.5;

/// Windows of `n_rows` ground-truth rows (40 Hz), starting every `stride` rows, kept when they
/// lie inside [t_from_s, t_to_s) of the IMU time line.
std::vector<Window> makeWindows(const AslDataset& ds, int n_rows, int stride, double t_from_s,
                                double t_to_s,
                                ImuIntegrationMethod method = ImuIntegrationMethod::kMidpoint) {
  const auto& imu = ds.imu();
  const auto& gt = ds.groundTruth();
  const ImuNoiseParams sheet = ds.imuCalibration()->noise;
  // The covariance is linear in the two white-noise variances; the other one is set negligible.
  constexpr double kTiny = 1e-9;
  const ImuNoiseParams unit_g = withDensities(sheet, 1.0, kTiny);
  const ImuNoiseParams unit_a = withDensities(sheet, kTiny, 1.0);
  PreintegrationOptions options;
  options.method = method;
  std::vector<Window> out;
  for (size_t i = 0; i + n_rows < gt.size(); i += stride) {
    const GroundTruthSample& a = gt[i];
    const GroundTruthSample& b = gt[i + n_rows];
    if (a.t_ns < imu.front().t_ns || b.t_ns > imu.back().t_ns) continue;
    const double t0 = toSeconds(a.t_ns - imu.front().t_ns);
    const double t1 = toSeconds(b.t_ns - imu.front().t_ns);
    if (t0 < t_from_s || t1 > t_to_s) continue;
    const ImuBias bias{*a.bias_gyro_rad_s, *a.bias_accel_m_s2};
    const ImuPreintegration pre =
        ImuPreintegration::between(imu, a.t_ns, b.t_ns, sheet, bias, options);
    Window w;
    w.t_start_s = t0;
    w.T_s = pre.deltaTime_s();
    ImuResidualJacobians jac;
    w.r = imuResidual(pre, a.T_W_B, *a.v_W_m_s, bias, b.T_W_B, *b.v_W_m_s, &jac);
    w.J_b = jac.d_bias_i;
    w.J = jac;
    w.C_sheet = pre.covariance();
    w.U_g = ImuPreintegration::between(imu, a.t_ns, b.t_ns, unit_g, bias, options).covariance();
    w.U_a = ImuPreintegration::between(imu, a.t_ns, b.t_ns, unit_a, bias, options).covariance();
    w.M_gm = gaussMarkovAccelCovariance(pre.samples(), bias, kGaussMarkovTau_s);
    const NavState pred = pre.predict(a.T_W_B, *a.v_W_m_s, bias);
    w.rot_err_deg = angularDistance(pred.T_W_B.quaternion(), b.T_W_B.quaternion()) * 180.0 / M_PI;
    w.vel_err_m_s = (pred.v_W - *b.v_W_m_s).norm();
    w.pos_err_m = (pred.T_W_B.translation() - b.T_W_B.translation()).norm();
    out.push_back(w);
  }
  return out;
}

/// The reference-error model: a covariance linear in kTerms variances (all >= 0),
///   Sigma = sum_k var[k] M_k + fixed bias random walk,
/// M_k per window: 0 U_g (gyro white, (rad/s)^2/Hz), 1 U_a (accel white, (m/s^2)^2/Hz),
/// 2 J_bg J_bg^T (ground-truth gyro bias error, (rad/s)^2), 3 J_ba J_ba^T (accel bias error,
/// (m/s^2)^2), then the ground truth's own per-row white errors at both ends of the window:
/// 4 position (m^2, W), 5 orientation (rad^2, B), 6 velocity ((m/s)^2, W), through the residual's
/// Jacobians w.r.t. the states at i and j; 7 M_gm, a Gauss-Markov accelerometer error ((m/s^2)^2).
constexpr int kTerms = 8;
const std::array<const char*, kTerms> kTermNames = {"gyro white density [rad/s/sqrt(Hz)]",
                                                    "accel white density [m/s^2/sqrt(Hz)]",
                                                    "GT gyro bias error [rad/s]",
                                                    "GT accel bias error [m/s^2]",
                                                    "GT position noise [m]",
                                                    "GT orientation noise [rad]",
                                                    "GT velocity noise [m/s]",
                                                    "accel Gauss-Markov error [m/s^2]"};
using ErrorModel = std::array<double, kTerms>;

/// The terms of one window, plus the fixed datasheet bias random walk over the window: a walk of
/// density sigma_w gives Var(int_0^T b) = sigma_w^2 T^3 / 3, i.e. a constant bias error of
/// variance sigma_w^2 T / 3 through J_b (exact for dR, dv; 5/3 of the true dp term, which is
/// < 1 % of the total up to 2 s).
struct Terms {
  std::array<Mat9, kTerms> M;
  Mat9 walk;
};
Terms terms(const Window& w, const ImuNoiseParams& sheet) {
  Terms t;
  const auto outer = [](const auto& J) -> Mat9 { return J * J.transpose(); };
  t.M[0] = w.U_g;
  t.M[1] = w.U_a;
  t.M[2] = outer(w.J_b.leftCols<3>());
  t.M[3] = outer(w.J_b.rightCols<3>());
  t.M[4] = outer(w.J.d_pose_i.leftCols<3>()) + outer(w.J.d_pose_j.leftCols<3>());
  t.M[5] = outer(w.J.d_pose_i.rightCols<3>()) + outer(w.J.d_pose_j.rightCols<3>());
  t.M[6] = outer(w.J.d_vel_i) + outer(w.J.d_vel_j);
  t.M[7] = w.M_gm;
  t.walk = (sheet.gyro_random_walk * sheet.gyro_random_walk * w.T_s / 3.0) * t.M[2] +
           (sheet.accel_random_walk * sheet.accel_random_walk * w.T_s / 3.0) * t.M[3];
  return t;
}
Mat9 modelCovariance(const Window& w, const ErrorModel& m, const ImuNoiseParams& sheet) {
  const Terms t = terms(w, sheet);
  Mat9 C = t.walk;
  for (int k = 0; k < kTerms; ++k) C += m[k] * t.M[k];
  return C;
}

/// Maximum-likelihood fit of the variances (Gaussian residuals, each window counted once, the
/// overlap between windows ignored): Fisher scoring for a covariance linear in its parameters,
/// theta <- F^-1 s with F_kl = sum tr(W M_k W M_l), s_k = sum (r^T W M_k W r - tr(W M_k W walk)),
/// W = Sigma(theta)^-1, from a start of a few times the datasheet; a term whose variance would
/// go negative is held at zero and the others re-solved.
ErrorModel fitErrorModel(const std::vector<Window>& ws, const ImuNoiseParams& sheet) {
  std::vector<Terms> ts;
  ts.reserve(ws.size());
  for (const Window& w : ws) ts.push_back(terms(w, sheet));
  const double sg = sheet.gyro_noise_density, sa = sheet.accel_noise_density;
  ErrorModel m = {25 * sg * sg, 25 * sa * sa, 1e-7, 1e-4, 1e-8, 1e-8, 1e-5, 1e-4};
  using MatK = Eigen::Matrix<double, kTerms, kTerms>;
  using VecK = Eigen::Matrix<double, kTerms, 1>;
  for (int iter = 0; iter < 40; ++iter) {
    MatK F = MatK::Zero();
    VecK s = VecK::Zero();
    for (size_t i = 0; i < ws.size(); ++i) {
      Mat9 C = ts[i].walk;
      for (int k = 0; k < kTerms; ++k) C += m[k] * ts[i].M[k];
      const Mat9 W = C.inverse();
      const Vec9 Wr = W * ws[i].r;
      std::array<Mat9, kTerms> WM;
      for (int k = 0; k < kTerms; ++k) WM[k] = W * ts[i].M[k];
      const Mat9 Wwalk = W * ts[i].walk;
      for (int k = 0; k < kTerms; ++k) {
        s(k) += Wr.dot(ts[i].M[k] * Wr) - (WM[k] * Wwalk).trace();
        for (int l = k; l < kTerms; ++l) F(k, l) += (WM[k] * WM[l]).trace();
      }
    }
    F = F.selfadjointView<Eigen::Upper>();
    std::array<bool, kTerms> active;
    active.fill(true);
    VecK theta = VecK::Zero();
    for (int pass = 0; pass < kTerms; ++pass) {
      std::vector<int> idx;
      for (int k = 0; k < kTerms; ++k)
        if (active[k]) idx.push_back(k);
      const int n = static_cast<int>(idx.size());
      Eigen::MatrixXd Fs(n, n);
      Eigen::VectorXd ss(n);
      for (int a = 0; a < n; ++a) {
        ss(a) = s(idx[a]);
        for (int b = 0; b < n; ++b) Fs(a, b) = F(idx[a], idx[b]);
      }
      // Scaled for conditioning: the variances span ~10 orders of magnitude.
      const Eigen::VectorXd d = Fs.diagonal().cwiseSqrt().cwiseInverse();
      const Eigen::VectorXd x =
          d.asDiagonal() * (d.asDiagonal() * Fs * d.asDiagonal()).ldlt().solve(d.asDiagonal() * ss);
      theta.setZero();
      bool ok = true;
      for (int a = 0; a < n; ++a) {
        theta(idx[a]) = x(a);
        if (x(a) < 0.0) {
          active[idx[a]] = false;
          ok = false;
        }
      }
      if (ok) break;
    }
    for (int k = 0; k < kTerms; ++k) m[k] = std::max(theta(k), 0.0);
  }
  double nll = 0.0;
  for (size_t i = 0; i < ws.size(); ++i) {
    Mat9 C = ts[i].walk;
    for (int k = 0; k < kTerms; ++k) C += m[k] * ts[i].M[k];
    const Eigen::LDLT<Mat9> ldlt(C);
    nll += 0.5 * (ldlt.vectorD().array().log().sum() + ws[i].r.dot(ldlt.solve(ws[i].r)));
  }
  std::printf("  fit: %zu windows, negative log-likelihood %.1f\n", ws.size(), nll);
  return m;
}

/// NEES per block (rot, vel, pos: 3 dof) and joint (9 dof) of each window.
struct Nees {
  std::array<std::vector<double>, 4> v;  // rot, vel, pos, joint
};
template <class CovFn>
Nees nees(const std::vector<Window>& ws, CovFn cov) {
  Nees n;
  for (const Window& w : ws) {
    const Mat9 C = cov(w);
    for (int blk = 0; blk < 3; ++blk) {
      const Vec3 e = w.r.segment<3>(3 * blk);
      n.v[blk].push_back(e.dot(C.block<3, 3>(3 * blk, 3 * blk).ldlt().solve(e)));
    }
    n.v[3].push_back(w.r.dot(C.ldlt().solve(w.r)));
  }
  return n;
}

/// Two-sided 95 % band of the mean of n independent chi-square(dof) variables
/// (Wilson-Hilferty approximation of the chi-square(n dof) quantiles).
std::pair<double, double> meanChi2Band95(int n, int dof) {
  const double k = static_cast<double>(n) * dof;
  const auto q = [k](double z) {
    const double c = 1.0 - 2.0 / (9.0 * k) + z * std::sqrt(2.0 / (9.0 * k));
    return k * c * c * c;
  };
  return {q(-1.959964) / n, q(1.959964) / n};
}

void printNees(const char* label, double T_s, const Nees& n) {
  std::printf(
      "%-22s %.2f s (%3zu windows) NEES mean/median: rot %7.2f / %7.2f  vel %7.2f / %7.2f  pos "
      "%7.2f / %7.2f  joint %7.2f / %7.2f\n",
      label, T_s, n.v[3].size(), mean(n.v[0]), median(n.v[0]), mean(n.v[1]), median(n.v[1]),
      mean(n.v[2]), median(n.v[2]), mean(n.v[3]), median(n.v[3]));
}

class ImuPreintegrationEuroc : public ::testing::Test {
 protected:
  void SetUp() override {
    QUADVIO_REQUIRE_DATA(quadvio::test::imuGtDataset());
    ds_ = std::make_unique<AslDataset>(AslDataset::open(quadvio::test::imuGtDataset()));
    ASSERT_TRUE(ds_->imuCalibration().has_value());
    ASSERT_GT(ds_->imu().size(), 7000u);
    ASSERT_TRUE(ds_->groundTruth().front().v_W_m_s.has_value());
    ASSERT_TRUE(ds_->groundTruth().front().bias_gyro_rad_s.has_value());
    sheet_ = ds_->imuCalibration()->noise;
    const auto& imu = ds_->imu();
    span_s_ = toSeconds(imu.back().t_ns - imu.front().t_ns);
    split_s_ = 0.5 * span_s_;
  }
  std::unique_ptr<AslDataset> ds_;
  ImuNoiseParams sheet_;
  double span_s_ = 0.0, split_s_ = 0.0;
};

ErrorModel fitOn(const AslDataset& ds, double t_from_s, double t_to_s,
                 const ImuNoiseParams& sheet) {
  // Windows of 0.25, 0.5, 1 and 2 s starting every 25 ms (shorter ones are left out: there the
  // ground truth's errors at the two ends are correlated, which the model does not describe).
  std::vector<Window> ws;
  for (const int n : {10, 20, 40, 80}) {
    const auto w = makeWindows(ds, n, 1, t_from_s, t_to_s);
    ws.insert(ws.end(), w.begin(), w.end());
  }
  return fitErrorModel(ws, sheet);
}

void printModel(const char* label, const ErrorModel& m, const ImuNoiseParams& sheet) {
  std::printf("reference-error model fitted on %s, 1-sigma:", label);
  for (int k = 0; k < kTerms; ++k)
    std::printf("%s %s %.3g", k ? ";" : "", kTermNames[k], std::sqrt(m[k]));
  std::printf("\n  white densities / datasheet: gyro %.1fx, accel %.1fx\n",
              std::sqrt(m[0]) / sheet.gyro_noise_density,
              std::sqrt(m[1]) / sheet.accel_noise_density);
}

TEST_F(ImuPreintegrationEuroc, PredictsGroundTruthConsistentlyWithReferenceErrorModel) {
  const double end_s = span_s_ + 1.0;
  const ErrorModel m_all = fitOn(*ds_, 0.0, end_s, sheet_);
  const ErrorModel m_first = fitOn(*ds_, 0.0, split_s_, sheet_);
  printModel("the whole recording", m_all, sheet_);
  printModel("the first half", m_first, sheet_);
  for (int k = 0; k < kTerms; ++k) {
    RecordProperty("model_sigma_" + std::to_string(k), std::to_string(std::sqrt(m_all[k])));
  }
  // The in-flight white densities are above the datasheet's; the gyro-bias and Gauss-Markov
  // terms are needed (fitted > 0) in both fits.
  for (const ErrorModel* m : {&m_all, &m_first}) {
    EXPECT_GT(std::sqrt((*m)[0]), 2.0 * sheet_.gyro_noise_density);
    EXPECT_GT(std::sqrt((*m)[1]), 2.0 * sheet_.accel_noise_density);
    EXPECT_GT((*m)[2], 0.0);
    EXPECT_GT((*m)[7], 0.0);
  }

  const auto sheet_cov = [](const Window& w) { return w.C_sheet; };
  const auto cov_all = [&](const Window& w) { return modelCovariance(w, m_all, sheet_); };
  const auto cov_first = [&](const Window& w) { return modelCovariance(w, m_first, sheet_); };
  for (const int n : {20, 40}) {  // 40 Hz ground truth: 0.5 s and 1 s
    const double T = n / 40.0;
    const std::string tag = n == 20 ? "0.5s" : "1s";
    // Overlapping windows (every 0.125 s) for the report, disjoint ones for the assertions.
    const auto all = makeWindows(*ds_, n, 5, 0.0, end_s);
    const auto second = makeWindows(*ds_, n, 5, split_s_, end_s);
    const auto disjoint = makeWindows(*ds_, n, n, 0.0, end_s);
    const auto disjoint_second = makeWindows(*ds_, n, n, split_s_, end_s);
    std::vector<double> rot, vel, pos;
    for (const Window& w : all) {
      rot.push_back(w.rot_err_deg);
      vel.push_back(w.vel_err_m_s);
      pos.push_back(w.pos_err_m);
    }
    std::printf("%.2f s: error median rot %.4f deg, vel %.4f m/s, pos %.4f m\n", T, median(rot),
                median(vel), median(pos));
    const Nees sheet_all = nees(all, sheet_cov);
    printNees("datasheet, all", T, sheet_all);
    printNees("model(all), all", T, nees(all, cov_all));
    const Nees nd = nees(disjoint, cov_all);
    printNees("model(all), disjoint", T, nd);
    printNees("model(1st), 2nd half", T, nees(second, cov_first));
    const Nees nh = nees(disjoint_second, cov_first);
    printNees("model(1st), 2nd disj.", T, nh);
    RecordProperty("nees_datasheet_mean_" + tag, std::to_string(mean(sheet_all.v[3])));
    RecordProperty("nees_model_mean_" + tag, std::to_string(mean(nd.v[3])));
    RecordProperty("nees_model_heldout_mean_" + tag, std::to_string(mean(nh.v[3])));
    ASSERT_GE(disjoint.size(), 35u);

    for (int k = 0; k < 4; ++k) {
      const int dof = k == 3 ? 9 : 3;
      const auto [lo, hi] = meanChi2Band95(static_cast<int>(disjoint.size()), dof);
      const double mn = mean(nd.v[k]);
      std::printf("   %s: mean NEES %.2f (95%% band [%.2f, %.2f]); held out %.2f\n",
                  k == 3   ? "joint"
                  : k == 0 ? "rot"
                  : k == 1 ? "vel"
                           : "pos",
                  mn, lo, hi, mean(nh.v[k]));
      // Consistent: inside the chi-square band for this many disjoint windows ...
      EXPECT_GT(mn, lo) << "block " << k << " at " << T << " s";
      EXPECT_LT(mn, hi) << "block " << k << " at " << T << " s";
      // ... which a covariance 3x too large or too small would leave (NEES scales as 1/k).
      EXPECT_LT(mn / 3.0, lo);
      EXPECT_GT(mn * 3.0, hi);
      // Held out (fitted on the first half, tested on the second, whose errors are ~1.5x larger):
      // within a factor of 2.
      EXPECT_GT(mean(nh.v[k]), 0.5 * dof) << "held out, block " << k << " at " << T << " s";
      EXPECT_LT(mean(nh.v[k]), 2.0 * dof) << "held out, block " << k << " at " << T << " s";
    }
    // The datasheet densities alone are far from consistent (mean NEES > 10x the dof).
    EXPECT_GT(mean(sheet_all.v[3]), 90.0);
  }
}

// Prediction quality on its own, independent of any covariance: the ground-truth biases matter
// and the midpoint step is at least as good as Euler.
TEST_F(ImuPreintegrationEuroc, GroundTruthBiasesAndMidpointStepImprovePrediction) {
  for (const int n : {20, 40}) {
    const double T = n / 40.0;
    const auto mid = makeWindows(*ds_, n, 5, 0.0, span_s_ + 1.0);
    const auto eul = makeWindows(*ds_, n, 5, 0.0, span_s_ + 1.0, ImuIntegrationMethod::kEuler);
    std::vector<double> rm, re, vm;
    for (const Window& w : mid) rm.push_back(w.rot_err_deg);
    for (const Window& w : mid) vm.push_back(w.vel_err_m_s);
    for (const Window& w : eul) re.push_back(w.rot_err_deg);
    // Zero bias instead of the ground truth's.
    const auto& imu = ds_->imu();
    const auto& gt = ds_->groundTruth();
    std::vector<double> rz, vz;
    for (size_t i = 0; i + n < gt.size(); i += 5) {
      if (gt[i].t_ns < imu.front().t_ns || gt[i + n].t_ns > imu.back().t_ns) continue;
      const ImuPreintegration pre =
          ImuPreintegration::between(imu, gt[i].t_ns, gt[i + n].t_ns, sheet_, ImuBias{});
      const NavState p = pre.predict(gt[i].T_W_B, *gt[i].v_W_m_s, ImuBias{});
      rz.push_back(angularDistance(p.T_W_B.quaternion(), gt[i + n].T_W_B.quaternion()) * 180.0 /
                   M_PI);
      vz.push_back((p.v_W - *gt[i + n].v_W_m_s).norm());
    }
    std::printf("%.2f s: rot median midpoint %.4f, Euler %.4f, zero bias %.4f deg\n", T, median(rm),
                median(re), median(rz));
    EXPECT_LT(median(rm), 0.3 * median(rz));
    EXPECT_LT(median(vm), 0.5 * median(vz));
    EXPECT_LE(median(rm), median(re));
  }
}

}  // namespace
}  // namespace quadvio::backend
