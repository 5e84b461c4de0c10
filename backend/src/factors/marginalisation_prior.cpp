#include "quadvio/backend/factors/marginalisation_prior.hpp"

#include <algorithm>
#include <string>
#include <vector>

#include "quadvio/backend/pose_manifold.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {

namespace {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

}  // namespace

StateValues stateValues(const double* pose, const double* vel, const double* bias) {
  StateValues v{};
  std::copy(pose, pose + kPoseAmbientSize, v.begin());
  std::copy(vel, vel + kVelocitySize, v.begin() + kPoseAmbientSize);
  std::copy(bias, bias + kBiasSize, v.begin() + kPoseAmbientSize + kVelocitySize);
  return v;
}

Eigen::Matrix<double, kStateTangentSize, 1> stateMinus(const double* pose, const double* vel,
                                                       const double* bias, const StateValues& lin,
                                                       Mat3* jr_inv) {
  Eigen::Matrix<double, kStateTangentSize, 1> dx;
  const Vec6 dpose = boxMinus(poseFromBlock(pose), poseFromBlock(lin.data()));
  dx.head<6>() = dpose;
  dx.segment<3>(6) = Eigen::Map<const Vec3>(vel) - Eigen::Map<const Vec3>(lin.data() + 7);
  dx.tail<6>() = Eigen::Map<const Vec6>(bias) - Eigen::Map<const Vec6>(lin.data() + 10);
  if (jr_inv != nullptr) *jr_inv = rightJacobianInvSO3(dpose.tail<3>());
  return dx;
}

Eigen::VectorXd marginalisationPriorResidual(const MarginalisationPrior& prior,
                                             const std::vector<const double*>& blocks,
                                             Eigen::MatrixXd* d_r_d_x) {
  const int n = prior.numStates();
  if (static_cast<int>(blocks.size()) != 3 * n) {
    throw Error("marginalisation prior: expected " + std::to_string(3 * n) + " blocks, got " +
                std::to_string(blocks.size()));
  }
  Eigen::VectorXd dx(kStateTangentSize * n);
  std::vector<Mat3> jr_inv(n);
  for (int i = 0; i < n; ++i) {
    dx.segment<kStateTangentSize>(kStateTangentSize * i) =
        stateMinus(blocks[3 * i], blocks[3 * i + 1], blocks[3 * i + 2], prior.x_lin[i], &jr_inv[i]);
  }
  if (d_r_d_x != nullptr) {
    // d(boxMinus)/d theta = Jr^-1 of the rotation difference; the rest is the identity.
    *d_r_d_x = prior.J;
    for (int i = 0; i < n; ++i) {
      d_r_d_x->middleCols<3>(kStateTangentSize * i + 3) =
          prior.J.middleCols<3>(kStateTangentSize * i + 3) * jr_inv[i];
    }
  }
  return prior.r0 + prior.J * dx;
}

MarginalisationPriorFactor* MarginalisationPriorFactor::Create(const MarginalisationPrior& prior) {
  if (prior.J.cols() != kStateTangentSize * prior.numStates() ||
      prior.J.rows() != prior.r0.size() || prior.J.rows() == 0) {
    throw Error("MarginalisationPriorFactor: J is " + std::to_string(prior.J.rows()) + " x " +
                std::to_string(prior.J.cols()) + ", r0 has " + std::to_string(prior.r0.size()) +
                " rows, for " + std::to_string(prior.numStates()) + " states");
  }
  if (!prior.J.allFinite() || !prior.r0.allFinite()) {
    throw Error("MarginalisationPriorFactor: J or r0 is not finite");
  }
  return new MarginalisationPriorFactor(prior);
}

MarginalisationPriorFactor::MarginalisationPriorFactor(const MarginalisationPrior& prior)
    : prior_(prior) {
  set_num_residuals(static_cast<int>(prior_.r0.size()));
  for (int i = 0; i < prior_.numStates(); ++i) {
    mutable_parameter_block_sizes()->push_back(kPoseAmbientSize);
    mutable_parameter_block_sizes()->push_back(kVelocitySize);
    mutable_parameter_block_sizes()->push_back(kBiasSize);
  }
}

bool MarginalisationPriorFactor::Evaluate(double const* const* parameters, double* residuals,
                                          double** jacobians) const {
  const int n = prior_.numStates();
  const std::vector<const double*> blocks(parameters, parameters + 3 * n);
  const int m = num_residuals();
  Eigen::MatrixXd J;
  Eigen::Map<Eigen::VectorXd>(residuals, m) =
      marginalisationPriorResidual(prior_, blocks, jacobians != nullptr ? &J : nullptr);
  if (jacobians == nullptr) return true;
  for (int i = 0; i < n; ++i) {
    const int c = kStateTangentSize * i;
    if (jacobians[3 * i] != nullptr) {
      Eigen::Map<RowMajor>(jacobians[3 * i], m, kPoseAmbientSize) =
          J.middleCols<6>(c) * poseMinusJacobian(parameters[3 * i]);
    }
    if (jacobians[3 * i + 1] != nullptr) {
      Eigen::Map<RowMajor>(jacobians[3 * i + 1], m, kVelocitySize) = J.middleCols<3>(c + 6);
    }
    if (jacobians[3 * i + 2] != nullptr) {
      Eigen::Map<RowMajor>(jacobians[3 * i + 2], m, kBiasSize) = J.middleCols<6>(c + 9);
    }
  }
  return true;
}

}  // namespace quadvio::backend
