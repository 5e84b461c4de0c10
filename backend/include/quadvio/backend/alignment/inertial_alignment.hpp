#pragma once
// Stages 2-4 of the moving start's visual-inertial alignment (visual_inertial_alignment.hpp),
// after Qin, Li, Shen, "VINS-Mono: A Robust and Versatile Monocular Visual-Inertial State
// Estimator", IEEE T-RO 2018, §V "Estimator initialisation", with the scale known (stereo):
//   2. estimateGyroBias   - gyro bias from the frames' rotations (§V-B.1; against the first
//                           frame rather than consecutive ones), Forster et al. T-RO 2017 eq. 44;
//   3. velocityGravityRows, solveVelocitiesAndGravity - every frame's velocity and gravity in B0
//                           from the preintegrated deltas (§V-B.2 without the scale unknown);
//      refineGravityOnSphere - gravity with its norm fixed, 2-DoF steps on the tangent plane
//                           (§V-B.3, VINS-Mono's RefineGravity / TangentBasis);
//   4. gravityAlignedRotation - R_W_B0: gravity along -z_W, yaw 0.
// Pure functions on the frames' poses and the IMU samples; no Ceres.
#include <optional>
#include <string>
#include <vector>

#include "quadvio/backend/imu_preintegration.hpp"

namespace quadvio::backend::alignment {

/// The IMU preintegrated between the frames at `frame_t_ns` with bias `bias`: (k - 1, k) when
/// `consecutive`, else (0, k), for k = 1..n-1. Throws quadvio::Error as
/// ImuPreintegration::between does (samples not covering an interval).
std::vector<ImuPreintegration> preintegrateFrames(const std::vector<Timestamp>& frame_t_ns,
                                                  const std::vector<ImuSample>& imu,
                                                  const ImuNoiseParams& noise, const ImuBias& bias,
                                                  const PreintegrationOptions& po,
                                                  bool consecutive);

struct GyroBiasEstimate {
  bool ok = false;
  std::string failure;  ///< when not ok: the check
  Vec3 gyro_rad_s = Vec3::Zero();
  /// RMS of the residuals log(dR_0k(b)^T R_0k) per component after the bias (rad).
  double rotation_residual_rms_rad = 0.0;
};

/// Gyro bias from the frames' rotations q_B0_B[k] (frame k against the first; [0] unused): with
/// dR(b + d) ~= dR Exp(J d), J = d dR / d b_g [Forster eq. 44], the least-squares d of
/// J_k d = log(dR_0k^T q_B0_B[k]) over k = 1..n-1, added to the bias and re-preintegrated,
/// `passes` times (3: the second removes the linearisation error of the first, the third
/// checks). VINS-Mono §V-B.1 uses consecutive frames; against the first the bias acts over up to
/// the whole span, so the same rotation noise gives a finer bias. Never throws: a failed
/// preintegration or a singular system is a failure.
GyroBiasEstimate estimateGyroBias(const std::vector<Timestamp>& frame_t_ns,
                                  const std::vector<Quat>& q_B0_B,
                                  const std::vector<ImuSample>& imu, const ImuNoiseParams& noise,
                                  const PreintegrationOptions& po, int passes = 3);

/// The rows of the velocity / gravity system for consecutive frames i, j = i + 1 (B0 frame):
///   v_i dt + g dt^2 / 2 = p_j - p_i - R_i dp_ij,     v_j - v_i - g dt = R_i dv_ij
/// (Forster's deltas, gravity-free, in B_i), each block weighted by 1 / sigma.
struct VelocityGravityRow {
  double dt = 0.0;
  Vec3 rhs_p = Vec3::Zero();  ///< p_j - p_i - R_i dp
  Vec3 rhs_v = Vec3::Zero();  ///< R_i dv
  double inv_sigma_p = 1.0, inv_sigma_v = 1.0;
};

/// The rows from the consecutive preintegrations (`consecutive[i]` from frame i to i + 1) and the
/// frames' poses T_B0_B, with sigma_p^2 = sigma_p_m[i]^2 + sigma_p_m[j]^2 + (|dp| sigma_rot[i])^2
/// + tr(C_pp) / 3 and sigma_v^2 = (|dv| sigma_rot[i])^2 + tr(C_vv) / 3 (C the preintegration's
/// covariance), each with a floor of (1e-4)^2 so that the noise-free case stays conditioned.
std::vector<VelocityGravityRow> velocityGravityRows(
    const std::vector<ImuPreintegration>& consecutive, const std::vector<SE3>& T_B0_B,
    const std::vector<double>& sigma_p_m, const std::vector<double>& sigma_rot_rad);

/// Gravity's unknowns in the solve: 3 free coordinates, g0 + B w (2, on the tangent plane of
/// g0), or none (fixed at g0).
enum class GravityMode { kFree, kTangent, kFixed };

struct LinearSolve {
  bool ok = false;
  Eigen::VectorXd x;          ///< the n velocities (3 each), then gravity's 3, 2 or 0 unknowns
  double residual_rms = 0.0;  ///< RMS of the weighted residuals
};

/// Least squares (column-pivoting QR) of the rows over n frames; not ok when rank-deficient or
/// not finite. B is used in kTangent mode only.
LinearSolve solveVelocitiesAndGravity(const std::vector<VelocityGravityRow>& rows, int n,
                                      GravityMode mode, const Vec3& g0,
                                      const Eigen::Matrix<double, 3, 2>& B);

/// Two orthonormal vectors spanning the plane orthogonal to g (VINS-Mono's TangentBasis).
Eigen::Matrix<double, 3, 2> tangentBasis(const Vec3& g);

/// Gravity on its sphere (VINS-Mono's RefineGravity): from g_free scaled to gravity_m_s2,
/// `passes` times g <- normalise(g + B w) * gravity_m_s2 with w from the kTangent solve.
/// nullopt when a solve is singular.
std::optional<Vec3> refineGravityOnSphere(const std::vector<VelocityGravityRow>& rows, int n,
                                          const Vec3& g_free, double gravity_m_s2, int passes = 4);

/// R_W_B0 putting the gravity g_B0 (measured in B0) along -z_W, with yaw 0.
Mat3 gravityAlignedRotation(const Vec3& g_B0);

}  // namespace quadvio::backend::alignment
