// Stages 2-4 of the moving start's alignment (inertial_alignment.hpp; VINS-Mono §V-B with the
// scale known).
#include "quadvio/backend/alignment/inertial_alignment.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>

#include "quadvio/core/error.hpp"

namespace quadvio::backend::alignment {

std::vector<ImuPreintegration> preintegrateFrames(const std::vector<Timestamp>& frame_t_ns,
                                                  const std::vector<ImuSample>& imu,
                                                  const ImuNoiseParams& noise, const ImuBias& bias,
                                                  const PreintegrationOptions& po,
                                                  bool consecutive) {
  std::vector<ImuPreintegration> out;
  const int n = static_cast<int>(frame_t_ns.size());
  for (int k = 1; k < n; ++k) {
    const Timestamp ta = frame_t_ns[static_cast<size_t>(consecutive ? k - 1 : 0)];
    out.push_back(
        ImuPreintegration::between(imu, ta, frame_t_ns[static_cast<size_t>(k)], noise, bias, po));
  }
  return out;
}

GyroBiasEstimate estimateGyroBias(const std::vector<Timestamp>& frame_t_ns,
                                  const std::vector<Quat>& q_B0_B,
                                  const std::vector<ImuSample>& imu, const ImuNoiseParams& noise,
                                  const PreintegrationOptions& po, int passes) {
  GyroBiasEstimate est;
  const int n = static_cast<int>(frame_t_ns.size());
  std::vector<ImuPreintegration> from_first;
  auto rotationResidual = [&](int k) {  // k >= 1
    return logSO3(from_first[static_cast<size_t>(k - 1)].deltaR().conjugate() *
                  q_B0_B[static_cast<size_t>(k)]);
  };
  ImuBias bias;
  try {
    for (int pass = 0; pass < passes; ++pass) {
      from_first = preintegrateFrames(frame_t_ns, imu, noise, bias, po, false);
      Mat3 A = Mat3::Zero();
      Vec3 b = Vec3::Zero();
      for (int k = 1; k < n; ++k) {
        const Mat3& J = from_first[static_cast<size_t>(k - 1)].dR_dbg();
        A += J.transpose() * J;
        b += J.transpose() * rotationResidual(k);
      }
      const Vec3 d = A.ldlt().solve(b);
      if (!d.allFinite()) {
        est.failure = "gyro bias system singular (no rotation data)";
        return est;
      }
      bias.gyro_rad_s += d;
    }
    from_first = preintegrateFrames(frame_t_ns, imu, noise, bias, po, false);
  } catch (const Error& e) {
    est.failure = std::string("preintegration failed: ") + e.what();
    return est;
  }
  double rot_sq = 0.0;
  for (int k = 1; k < n; ++k) rot_sq += rotationResidual(k).squaredNorm();
  est.rotation_residual_rms_rad = std::sqrt(rot_sq / (3.0 * (n - 1)));
  est.gyro_rad_s = bias.gyro_rad_s;
  est.ok = true;
  return est;
}

std::vector<VelocityGravityRow> velocityGravityRows(
    const std::vector<ImuPreintegration>& consecutive, const std::vector<SE3>& T_B0_B,
    const std::vector<double>& sigma_p, const std::vector<double>& sigma_rot) {
  std::vector<VelocityGravityRow> rows;
  constexpr double kMinSigmaP = 1e-4, kMinSigmaV = 1e-4;  // keep the noise-free case conditioned
  const int n = static_cast<int>(T_B0_B.size());
  for (int k = 0; k + 1 < n; ++k) {
    const auto ku = static_cast<size_t>(k);
    const ImuPreintegration& p = consecutive[ku];
    const Mat3 Ri = T_B0_B[ku].rotationMatrix();
    VelocityGravityRow pr;
    pr.dt = p.deltaTime_s();
    pr.rhs_p = T_B0_B[ku + 1].translation() - T_B0_B[ku].translation() - Ri * p.deltaP();
    pr.rhs_v = Ri * p.deltaV();
    const Mat9& C = p.covariance();
    const double var_p = sigma_p[ku] * sigma_p[ku] + sigma_p[ku + 1] * sigma_p[ku + 1] +
                         std::pow(p.deltaP().norm() * sigma_rot[ku], 2) +
                         C.block<3, 3>(6, 6).trace() / 3.0 + kMinSigmaP * kMinSigmaP;
    const double var_v = std::pow(p.deltaV().norm() * sigma_rot[ku], 2) +
                         C.block<3, 3>(3, 3).trace() / 3.0 + kMinSigmaV * kMinSigmaV;
    pr.inv_sigma_p = 1.0 / std::sqrt(var_p);
    pr.inv_sigma_v = 1.0 / std::sqrt(var_v);
    rows.push_back(pr);
  }
  return rows;
}

LinearSolve solveVelocitiesAndGravity(const std::vector<VelocityGravityRow>& pairs, int n,
                                      GravityMode mode, const Vec3& g0,
                                      const Eigen::Matrix<double, 3, 2>& B) {
  const int ng = mode == GravityMode::kFree ? 3 : mode == GravityMode::kTangent ? 2 : 0;
  const int cols = 3 * n + ng;
  const int rows = 6 * static_cast<int>(pairs.size());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(rows, cols);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(rows);
  for (size_t k = 0; k < pairs.size(); ++k) {
    const VelocityGravityRow& pr = pairs[k];
    const int r = 6 * static_cast<int>(k), i = 3 * static_cast<int>(k), j = i + 3;
    const double dt = pr.dt, wp = pr.inv_sigma_p, wv = pr.inv_sigma_v;
    Mat3 Gp = 0.5 * dt * dt * Mat3::Identity(), Gv = -dt * Mat3::Identity();
    Vec3 bp = pr.rhs_p, bv = pr.rhs_v;
    A.block<3, 3>(r, i) = wp * dt * Mat3::Identity();
    A.block<3, 3>(r + 3, j) = wv * Mat3::Identity();
    A.block<3, 3>(r + 3, i) = -wv * Mat3::Identity();
    if (mode == GravityMode::kFree) {
      A.block<3, 3>(r, 3 * n) = wp * Gp;
      A.block<3, 3>(r + 3, 3 * n) = wv * Gv;
    } else {
      bp -= Gp * g0;
      bv -= Gv * g0;
      if (mode == GravityMode::kTangent) {
        A.block<3, 2>(r, 3 * n) = wp * Gp * B;
        A.block<3, 2>(r + 3, 3 * n) = wv * Gv * B;
      }
    }
    b.segment<3>(r) = wp * bp;
    b.segment<3>(r + 3) = wv * bv;
  }
  LinearSolve s;
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
  if (qr.rank() < cols) return s;
  s.x = qr.solve(b);
  if (!s.x.allFinite()) return s;
  s.residual_rms = std::sqrt((A * s.x - b).squaredNorm() / std::max(1, rows));
  s.ok = std::isfinite(s.residual_rms);
  return s;
}

Eigen::Matrix<double, 3, 2> tangentBasis(const Vec3& g) {
  const Vec3 a = g.normalized();
  Vec3 tmp = Vec3::UnitZ();
  if (std::abs(a.dot(tmp)) > 0.9) tmp = Vec3::UnitX();
  const Vec3 b = (tmp - a * a.dot(tmp)).normalized();
  Eigen::Matrix<double, 3, 2> B;
  B << b, a.cross(b);
  return B;
}

std::optional<Vec3> refineGravityOnSphere(const std::vector<VelocityGravityRow>& rows, int n,
                                          const Vec3& g_free, double gravity_m_s2, int passes) {
  Vec3 g = g_free.normalized() * gravity_m_s2;
  for (int pass = 0; pass < passes; ++pass) {
    const Eigen::Matrix<double, 3, 2> B = tangentBasis(g);
    const LinearSolve s = solveVelocitiesAndGravity(rows, n, GravityMode::kTangent, g, B);
    if (!s.ok) return std::nullopt;
    g = (g + B * s.x.tail<2>()).normalized() * gravity_m_s2;
  }
  return g;
}

Mat3 gravityAlignedRotation(const Vec3& g_B0) {
  // R_W_B0 maps up in B0 (-g) onto +z_W; the yaw of that rotation is then dropped.
  Quat q = Quat::FromTwoVectors(-g_B0.normalized(), Vec3::UnitZ());
  const Vec3 rpy = rollPitchYawFromRotation(q.toRotationMatrix());
  return rotationFromRollPitchYaw(rpy.x(), rpy.y(), 0.0);
}

}  // namespace quadvio::backend::alignment
