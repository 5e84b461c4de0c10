// The Ceres problem of the sliding window: built once per update from the states and landmarks
// (the blocks are the one state; no parallel copies), solved, cleaned of outliers, then used by
// the covariance and the marginalisation of the same update (docs/backend.md, "Window").
#include <ceres/crs_matrix.h>

#include <algorithm>

#include "quadvio/backend/factors/bias_random_walk_factor.hpp"
#include "quadvio/backend/factors/first_estimate_cost_function.hpp"
#include "quadvio/backend/factors/imu_factor.hpp"
#include "quadvio/backend/factors/propagated_range_factor.hpp"
#include "quadvio/backend/factors/reprojection_factor.hpp"
#include "quadvio/backend/factors/zero_velocity_factor.hpp"
#include "quadvio/core/error.hpp"
#include "sliding_window_impl.hpp"

namespace quadvio::backend {

using namespace sliding_window_detail;

// A landmark enters the problem once two states observe it: a single state's stereo pair fixes
// the point relative to that state and adds no information on any state (its one redundant
// coordinate is the epipolar constraint of the fixed rig), so it would only cost time.
bool SlidingWindowEstimator::Impl::constrained(const Landmark& l) const {
  return l.obs.size() >= 2;
}

SlidingWindowEstimator::Impl::Built SlidingWindowEstimator::Impl::build(const BuildSelection& sel) {
  Built b;
  const auto own = [&b](ceres::CostFunction* f) {
    b.owned.emplace_back(f);
    return f;
  };
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;  // Built::owned or the measurements
  // No fast removal: its per-block hash sets cost more to fill (every residual, every update)
  // than the O(residuals) scans of the few outlier removals after the solve.
  po.enable_fast_removal = false;
  b.problem = std::make_unique<ceres::Problem>(po);
  static_assert(kPoseAmbientSize == 7);
  // First-estimate Jacobians (window.first_estimate_jacobians): every factor touching a state of
  // the prior gets its Jacobians at the prior's x_lin for that state (FirstEstimateCostFunction;
  // docs/backend.md, "Marginalisation"). The prior's x_lin are stable for this Built's life: the
  // prior is replaced only after the problem is reset (marginaliseKeyframe).
  std::map<const double*, FirstEstimateCostFunction::Block> first_estimate;
  if (prior && o.window.first_estimate_jacobians) {
    for (size_t i = 0; i < prior_uids.size(); ++i) {
      State* s = stateByUid(prior_uids[i]);
      if (s == nullptr) continue;  // reported below
      const double* lin = prior->x_lin[i].data();
      first_estimate[s->pose] = {lin, true};
      first_estimate[s->vel] = {lin + kPoseAmbientSize, false};
      first_estimate[s->bias] = {lin + kPoseAmbientSize + kVelocitySize, false};
    }
  }
  const auto fej = [&](ceres::CostFunction* f, std::initializer_list<double*> blocks) {
    if (first_estimate.empty()) return f;
    std::vector<FirstEstimateCostFunction::Block> d;
    bool any = false;
    for (double* block : blocks) {
      auto it = first_estimate.find(block);
      d.push_back(it != first_estimate.end() ? it->second : FirstEstimateCostFunction::Block{});
      any = any || it != first_estimate.end();
    }
    return any ? own(new FirstEstimateCostFunction(f, std::move(d))) : f;
  };
  for (auto& s : states) {
    b.problem->AddParameterBlock(s->pose, kPoseAmbientSize, &manifold);
    b.problem->AddParameterBlock(s->vel, kVelocitySize);
    b.problem->AddParameterBlock(s->bias, kBiasSize);
  }
  // IMU and bias random walk.
  for (size_t k = 0; k + 1 < states.size(); ++k) {
    State& a = *states[k];
    State& c = *states[k + 1];
    if (!a.to_next) continue;  // marginalised with the keyframe between them: in the prior
    auto id = b.problem->AddResidualBlock(
        fej(own(ImuFactor::Create(*a.to_next)), {a.pose, a.vel, a.bias, c.pose, c.vel}), nullptr,
        a.pose, a.vel, a.bias, c.pose, c.vel);
    b.records.push_back({id, {a.uid, c.uid}, std::nullopt, -1, false, false});
    auto id2 = b.problem->AddResidualBlock(
        fej(own(BiasRandomWalkFactor::Create(o.imu.noise, toSeconds(c.t_ns - a.t_ns))),
            {a.bias, c.bias}),
        nullptr, a.bias, c.bias);
    b.records.push_back({id2, {a.uid, c.uid}, std::nullopt, -1, false, false});
  }
  // Ranges and zero velocity.
  stats.num_range_factors = 0;
  for (auto& s : states) {
    if (sel.range && o.ultrasonic.enabled) {
      for (auto& ra : s->ranges) {
        if (!ra.factor) {
          ra.factor.reset(
              ra.to_range
                  ? static_cast<ceres::CostFunction*>(PropagatedRangeFactor::Create(
                        ra.sample, 1.0 / o.ultrasonic.sigma_m, o.ultrasonic.T_B_U, *ra.to_range))
                  : RangeFactor::Create(ra.sample, 1.0 / o.ultrasonic.sigma_m, o.ultrasonic.T_B_U));
        }
        const ceres::ResidualBlockId id =
            ra.to_range
                ? b.problem->AddResidualBlock(fej(ra.factor.get(), {s->pose, s->vel, s->bias}),
                                              range_loss.get(), s->pose, s->vel, s->bias)
                : b.problem->AddResidualBlock(fej(ra.factor.get(), {s->pose}), range_loss.get(),
                                              s->pose);
        b.records.push_back({id, {s->uid}, std::nullopt, -1, false, false});
        ++stats.num_range_factors;
      }
    }
    if (sel.zero_velocity && o.standstill.zero_velocity && s->zero_velocity) {
      auto id = b.problem->AddResidualBlock(
          fej(own(ZeroVelocityFactor::Create(o.standstill.sigma_m_s)), {s->vel}), nullptr, s->vel);
      b.records.push_back({id, {s->uid}, std::nullopt, -1, false, false});
      State* ref = s->still_since_uid ? stateByUid(*s->still_since_uid) : nullptr;
      if (ref != nullptr && o.standstill.pose_sigma_m > 0.0) {
        auto id2 = b.problem->AddResidualBlock(
            fej(own(createNoMotionFactor(o.standstill.pose_sigma_m,
                                         o.standstill.rotation_sigma_rad)),
                {ref->pose, s->pose}),
            nullptr, ref->pose, s->pose);
        b.records.push_back({id2, {ref->uid, s->uid}, std::nullopt, -1, false, false});
      }
    }
  }
  // The static start's gravity measurement (part of the start prior).
  if (sel.prior && static_gravity) {
    if (State* s0 = stateByUid(static_gravity->first)) {
      auto id = b.problem->AddResidualBlock(
          fej(own(createStaticGravityFactor(static_gravity->second)), {s0->pose, s0->bias}),
          nullptr, s0->pose, s0->bias);
      b.records.push_back({id, {s0->uid}, std::nullopt, -1, false, false});
    }
  }
  // Prior.
  if (sel.prior && prior) {
    std::vector<double*> blocks;
    for (auto uid : prior_uids) {
      State* s = stateByUid(uid);
      if (s == nullptr) {
        throw Error("SlidingWindowEstimator: the prior holds state " + std::to_string(uid) +
                    ", which has left the window");
      }
      blocks.push_back(s->pose);
      blocks.push_back(s->vel);
      blocks.push_back(s->bias);
    }
    if (!prior_factor) prior_factor.reset(MarginalisationPriorFactor::Create(*prior));
    // With first estimates the prior's Jacobian is J* itself (its value at x_lin).
    ceres::CostFunction* f = prior_factor.get();
    if (!first_estimate.empty()) {
      std::vector<FirstEstimateCostFunction::Block> d;
      for (double* block : blocks) d.push_back(first_estimate.at(block));
      f = own(new FirstEstimateCostFunction(f, std::move(d)));
    }
    auto id = b.problem->AddResidualBlock(f, nullptr, blocks);
    b.records.push_back({id, prior_uids, std::nullopt, -1, true, false});
  }
  // Reprojections: landmarks seen by two states or more, at most max_landmarks of them (the
  // longest tracks first, ties by id: deterministic).
  std::vector<std::pair<int, std::uint64_t>> candidates;
  for (const auto& [lid, l] : landmarks) {
    if (constrained(l)) candidates.emplace_back(-static_cast<int>(l.obs.size()), lid);
  }
  if (o.window.max_landmarks > 0 && static_cast<int>(candidates.size()) > o.window.max_landmarks) {
    std::nth_element(candidates.begin(), candidates.begin() + o.window.max_landmarks,
                     candidates.end());
    candidates.resize(o.window.max_landmarks);
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const auto& a, const auto& c) { return a.second < c.second; });
  const Eigen::Matrix2d S = reprojectionSqrtInformation(o.vision.pixel_sigma_px);
  const SE3 T_B_C[2] = {rig.T_B_C0, rig.T_B_C1()};
  const std::vector<WindowPose> poses = windowPoses();
  // The first-estimate poses of the states in the prior (reprojections: FirstEstimateReprojection).
  std::map<const double*, SE3> lin_poses;
  for (const auto& [block, d] : first_estimate) {
    if (d.is_pose) lin_poses.emplace(block, poseFromBlock(d.lin));
  }
  stats.num_reprojection_residuals = 0;
  b.points.reserve(candidates.size());  // no reallocation: the problem points into it
  for (const auto& cand : candidates) {
    const std::uint64_t lid = cand.second;
    Landmark& l = landmarks.at(lid);
    double* block = nullptr;  // in b.points once the landmark is in the problem
    const Eigen::Map<const Vec3> p_W(l.p_W);
    for (auto& [uid, ob] : l.obs) {
      const WindowPose& wp = poseOf(poses, uid);
      const Vec3 p_B = wp.R_W_B.transpose() * (p_W - wp.p_W_B);
      for (int cam = 0; cam < 2; ++cam) {
        const auto& px = cam == 0 ? ob.left : ob.right;
        // In front of the camera by half the smallest triangulated depth.
        if (!px || !((R_C_B[cam] * (p_B - t_B_C[cam])).z() > o.vision.min_depth_m * 0.5)) continue;
        if (block == nullptr) {
          b.points.push_back({l.p_W[0], l.p_W[1], l.p_W[2]});
          block = b.points.back().data();
          b.point_of[lid] = block;
          b.problem->AddParameterBlock(block, 3);
        }
        if (!ob.factor[cam]) {
          ob.factor[cam].reset(
              ReprojectionFactor::Create(cam == 0 ? rig.cam0 : rig.cam1, T_B_C[cam], *px, S));
        }
        ceres::CostFunction* f = ob.factor[cam].get();
        auto lin = lin_poses.find(wp.state->pose);
        if (lin != lin_poses.end()) {
          f = own(new FirstEstimateReprojection(static_cast<const ReprojectionFactor*>(f),
                                                lin->second.rotationMatrix(),
                                                lin->second.translation()));
        }
        auto id = b.problem->AddResidualBlock(f, visual_loss.get(), wp.state->pose, block);
        b.records.push_back({id, {uid}, lid, cam, false, false});
        ++stats.num_reprojection_residuals;
      }
    }
    if (block != nullptr) b.landmark_ids.push_back(lid);
  }
  stats.num_landmarks = static_cast<int>(b.landmark_ids.size());
  return b;
}

void SlidingWindowEstimator::Impl::configureSolver(ceres::Solver::Options* so, const Built& b) {
  switch (o.solver.linear_solver) {
    case SchurSolver::kDenseSchur:
      so->linear_solver_type = ceres::DENSE_SCHUR;
      break;
    case SchurSolver::kSparseSchur:
      so->linear_solver_type = ceres::SPARSE_SCHUR;
      break;
    case SchurSolver::kIterativeSchur:
      so->linear_solver_type = ceres::ITERATIVE_SCHUR;
      so->preconditioner_type = ceres::SCHUR_JACOBI;
      break;
  }
  so->max_num_iterations = o.solver.max_iterations;
  // Ceres' budget is wall-clock time: hit, it ends the solve after however many iterations the
  // machine's load allowed, so only a set budget is passed (0: Ceres' default, 1e9 s).
  if (o.solver.max_time_s > 0.0) so->max_solver_time_in_seconds = o.solver.max_time_s;
  so->num_threads = 1;
  // No Jacobi column scaling: Ceres' LM already damps with diag(J^T J), which makes the step
  // independent of the column scales, so the scaling changed no figure and cost 4 % of the
  // update (docs/backend.md, "Speed").
  so->jacobi_scaling = false;
  so->logging_type = ceres::SILENT;
  so->minimizer_progress_to_stdout = false;
  // Landmarks first (eliminated), then the states, each in a group of its own in window order:
  // Ceres orders a group's blocks by address, and the states' are scattered over the heap (one
  // group would order them, and the reduced system's columns, by the allocator's history). A
  // state's pose, vel and bias are members of one struct: their order is fixed. Without
  // landmarks one group: Ceres then chooses the elimination from the problem's (insertion) order.
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  for (auto lid : b.landmark_ids) ordering->AddElementToGroup(b.point_of.at(lid), 0);
  for (size_t k = 0; k < states.size(); ++k) {
    const int group = b.landmark_ids.empty() ? 1 : 1 + static_cast<int>(k);
    ordering->AddElementToGroup(states[k]->pose, group);
    ordering->AddElementToGroup(states[k]->vel, group);
    ordering->AddElementToGroup(states[k]->bias, group);
  }
  so->linear_solver_ordering = ordering;
}

namespace {
// Ends the solve after a successful step that lowered the cost by less than `fraction` of it.
// Not Ceres' function_tolerance, which tests the candidate before taking it and so throws the
// last step away: at rest (the cost barely moves) that left each frame one step short and the
// yaw of the standing EuRoC recording jittered by 0.107 deg instead of 0.068 deg.
class StopWhenCostStalls final : public ceres::IterationCallback {
 public:
  explicit StopWhenCostStalls(double fraction) : fraction_(fraction) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    const bool stalled =
        s.iteration > 0 && s.step_is_successful && s.cost_change < fraction_ * s.cost;
    return stalled ? ceres::SOLVER_TERMINATE_SUCCESSFULLY : ceres::SOLVER_CONTINUE;
  }

 private:
  double fraction_;
};
}  // namespace

void SlidingWindowEstimator::Impl::solve(Built* b) {
  ceres::Solver::Options so;
  configureSolver(&so, *b);
  StopWhenCostStalls stop(o.solver.function_tolerance);
  so.callbacks.push_back(&stop);
  ceres::Solver::Summary summary;
  ceres::Solve(so, b->problem.get(), &summary);
  stats.solver_iterations = static_cast<int>(summary.iterations.size());
  stats.final_cost = summary.final_cost;
  for (const auto& [lid, block] : b->point_of) std::copy(block, block + 3, landmarks.at(lid).p_W);
  // Re-normalise quaternions, re-integrate where the bias moved far (the problem's IMU factors
  // keep their first-order corrected copies for the rest of this update).
  for (auto& s : states) {
    Eigen::Map<Quat>(s->pose + kPoseQuaternionOffset).normalize();
    if (s->to_next && s->to_next->needsReintegration(biasOf(*s))) {
      s->to_next->reintegrate(biasOf(*s));
    }
  }
}

// Observations whose reprojection error exceeds max_reprojection_error_px leave the landmarks and
// the problem (so the covariance and the marginalisation of this update do not see them).
std::vector<SlidingWindowEstimator::Impl::WindowPose> SlidingWindowEstimator::Impl::windowPoses()
    const {
  std::vector<WindowPose> poses;
  for (size_t k = 0; k < states.size(); ++k) {
    const SE3 T = poseFromBlock(states[k]->pose);
    poses.push_back({states[k].get(), states[k]->uid, kStateTangentSize * static_cast<int>(k),
                     T.rotationMatrix(), T.translation()});
  }
  return poses;
}

const SlidingWindowEstimator::Impl::WindowPose& SlidingWindowEstimator::Impl::poseOf(
    const std::vector<WindowPose>& poses, std::uint64_t uid) {
  for (const auto& p : poses) {
    if (p.uid == uid) return p;
  }
  throw Error("SlidingWindowEstimator: an observation of state " + std::to_string(uid) +
              ", which is not in the window");
}

bool SlidingWindowEstimator::Impl::reprojection(const Record& r,
                                                const std::vector<WindowPose>& poses,
                                                Eigen::Vector2d* e, ReprojectionJacobians* J,
                                                int* col) const {
  const WindowPose* p = &poseOf(poses, r.state_uids.front());
  const Landmark& l = landmarks.at(*r.landmark);
  const Observation& ob = l.obs.at(p->uid);
  const auto& px = r.cam == 0 ? ob.left : ob.right;
  if (col != nullptr) *col = p->col;
  return px && reprojectionResidual(r.cam == 0 ? rig.cam0 : rig.cam1, R_C_B[r.cam], t_B_C[r.cam],
                                    p->R_W_B, p->p_W_B, Eigen::Map<const Vec3>(l.p_W), *px, e, J);
}

void SlidingWindowEstimator::Impl::removeOutliers(Built* b) {
  const std::vector<WindowPose> poses = windowPoses();
  std::map<std::uint64_t, int> remaining;
  for (auto& r : b->records) {
    if (!r.landmark || r.removed) continue;
    Eigen::Vector2d res;
    if (reprojection(r, poses, &res) && res.norm() <= o.vision.max_reprojection_error_px) {
      ++remaining[*r.landmark];
      continue;
    }
    Landmark& l = landmarks.at(*r.landmark);
    auto ob = l.obs.find(r.state_uids.front());
    b->problem->RemoveResidualBlock(r.id);
    r.removed = true;
    (r.cam == 0 ? ob->second.left : ob->second.right).reset();
    ob->second.factor[r.cam].reset();
    if (!ob->second.left && !ob->second.right) l.obs.erase(ob);
    remaining.emplace(*r.landmark, 0);
  }
  std::vector<std::uint64_t> kept_ids;
  for (auto lid : b->landmark_ids) {
    auto it = remaining.find(lid);
    if (it != remaining.end() && it->second == 0) {
      b->problem->RemoveParameterBlock(b->point_of.at(lid));
      b->point_of.erase(lid);
      if (landmarks.at(lid).obs.empty()) landmarks.erase(lid);
      continue;
    }
    kept_ids.push_back(lid);
  }
  b->landmark_ids = kept_ids;
  stats.num_landmarks = static_cast<int>(kept_ids.size());
}

std::vector<double*> SlidingWindowEstimator::Impl::parameterOrder(const Built& b) {
  std::vector<double*> params;
  for (const auto& s : states) {
    params.push_back(s->pose);
    params.push_back(s->vel);
    params.push_back(s->bias);
  }
  for (auto lid : b.landmark_ids) params.push_back(b.point_of.at(lid));
  return params;
}

Eigen::MatrixXd SlidingWindowEstimator::windowHessian(const HessianSelection& sel) const {
  auto& im = *impl_;
  auto b = im.build({sel.prior, sel.range, sel.zero_velocity});
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = im.parameterOrder(b);
  eo.num_threads = 1;
  ceres::CRSMatrix crs;
  b.problem->Evaluate(eo, nullptr, nullptr, nullptr, &crs);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int row = 0; row < crs.num_rows; ++row) {
    for (int idx = crs.rows[row]; idx < crs.rows[row + 1]; ++idx) {
      J(row, crs.cols[idx]) = crs.values[idx];
    }
  }
  return J.transpose() * J;
}

}  // namespace quadvio::backend
