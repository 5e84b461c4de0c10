#include "quadvio/backend/factors/first_estimate_cost_function.hpp"

#include <Eigen/Core>
#include <array>

#include "quadvio/backend/pose_manifold.hpp"
#include "quadvio/backend/state_layout.hpp"
#include "quadvio/core/error.hpp"

namespace quadvio::backend {

FirstEstimateCostFunction::FirstEstimateCostFunction(const ceres::CostFunction* inner,
                                                     std::vector<Block> blocks)
    : inner_(inner), blocks_(std::move(blocks)) {
  if (inner_ == nullptr || blocks_.size() != inner_->parameter_block_sizes().size()) {
    throw Error("FirstEstimateCostFunction: one Block per parameter block of the factor");
  }
  for (size_t i = 0; i < blocks_.size(); ++i) {
    if (blocks_[i].is_pose && inner_->parameter_block_sizes()[i] != 7) {
      throw Error("FirstEstimateCostFunction: a pose block must have 7 parameters");
    }
  }
  set_num_residuals(inner_->num_residuals());
  *mutable_parameter_block_sizes() = inner_->parameter_block_sizes();
}

bool FirstEstimateCostFunction::anyFirstEstimate() const {
  for (const auto& b : blocks_) {
    if (b.lin != nullptr) return true;
  }
  return false;
}

bool FirstEstimateCostFunction::Evaluate(double const* const* parameters, double* residuals,
                                         double** jacobians) const {
  // The residual at the current estimate.
  if (!inner_->Evaluate(parameters, residuals, nullptr)) return false;
  if (jacobians == nullptr) return true;
  const int n = static_cast<int>(blocks_.size());
  const int rows = num_residuals();
  // The Jacobians at the first estimates; the pose blocks with a first estimate into scratch
  // (small factors on the stack, the prior's on the heap).
  constexpr int kStack = 8;
  std::array<const double*, kStack> p_stack{};
  std::array<double*, kStack> j_stack{};
  std::vector<const double*> p_heap;
  std::vector<double*> j_heap;
  const double** p = p_stack.data();
  double** j = j_stack.data();
  if (n > kStack) {
    p_heap.resize(n);
    j_heap.resize(n);
    p = p_heap.data();
    j = j_heap.data();
  }
  int scratch_size = rows;  // the residual at the first estimate (discarded)
  for (int i = 0; i < n; ++i) {
    p[i] = blocks_[i].lin != nullptr ? blocks_[i].lin : parameters[i];
    if (blocks_[i].lin != nullptr && blocks_[i].is_pose && jacobians[i] != nullptr)
      scratch_size += rows * 7;
  }
  std::array<double, 512> s_stack;
  std::vector<double> s_heap;
  double* scratch = s_stack.data();
  if (scratch_size > static_cast<int>(s_stack.size())) {
    s_heap.resize(scratch_size);
    scratch = s_heap.data();
  }
  double* next = scratch + rows;
  for (int i = 0; i < n; ++i) {
    j[i] = jacobians[i];
    if (blocks_[i].lin != nullptr && blocks_[i].is_pose && jacobians[i] != nullptr) {
      j[i] = next;
      next += rows * 7;
    }
  }
  if (!inner_->Evaluate(p, scratch, j)) return false;
  using RowMajorX7 = Eigen::Matrix<double, Eigen::Dynamic, 7, Eigen::RowMajor>;
  using RowMajorX6 = Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>;
  const PoseManifold manifold;
  for (int i = 0; i < n; ++i) {
    if (!(blocks_[i].lin != nullptr && blocks_[i].is_pose && jacobians[i] != nullptr)) continue;
    Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
    manifold.PlusJacobian(blocks_[i].lin, P.data());
    const RowMajorX6 T = Eigen::Map<const RowMajorX7>(j[i], rows, 7) * P;
    Eigen::Map<RowMajorX7>(jacobians[i], rows, 7) = T * poseMinusJacobian(parameters[i]);
  }
  return true;
}

bool FirstEstimateReprojection::Evaluate(double const* const* parameters, double* residuals,
                                         double** jacobians) const {
  const Mat3 R_W_B = poseQuaternion(parameters[0]).normalized().toRotationMatrix();
  const Eigen::Map<const Vec3> p_W(parameters[1]);
  Eigen::Vector2d r;
  if (!inner_->whitened(R_W_B, posePosition(parameters[0]), p_W, &r, nullptr)) return false;
  Eigen::Map<Eigen::Vector2d>{residuals} = r;
  if (jacobians == nullptr || (jacobians[0] == nullptr && jacobians[1] == nullptr)) return true;
  ReprojectionJacobians J;
  Eigen::Vector2d r_lin;
  if (!inner_->whitened(R_W_B_lin_, p_W_B_lin_, p_W, &r_lin, &J)) return false;
  if (jacobians[0] != nullptr) poseTangentToAmbient(J.d_pose, parameters[0], jacobians[0]);
  if (jacobians[1] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>>{jacobians[1]} = J.d_point;
  }
  return true;
}

}  // namespace quadvio::backend
