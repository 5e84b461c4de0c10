// Marginalisation of a keyframe (the oldest, or the one behind an anchor) with first-estimate
// Jacobians, and the newest state's covariance, both from the Jacobian of the update's own problem
// with the landmarks eliminated block by block (docs/backend.md, "Marginalisation" and "Outputs").
#include <ceres/crs_matrix.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "quadvio/backend/factors/range_factor.hpp"
#include "quadvio/backend/factors/reprojection_factor.hpp"
#include "quadvio/core/error.hpp"
#include "sliding_window_impl.hpp"

namespace quadvio::backend {

using namespace sliding_window_detail;

// Which keyframe leaves a full window. The oldest, unless it still shares
// window.anchor_min_shared_tracks landmarks with the newest state: then it stays as an anchor and
// the second oldest leaves. While hovering or moving slowly the same landmarks stay in view for
// far longer than the window spans; marginalising the oldest keyframe would marginalise them all
// (below) and re-triangulate their tracks as new landmarks, restarting the map once per window
// length, a drift in the unobservable x, y and yaw. An old keyframe that still sees the current
// landmarks ties them to the past instead (DSO's rule of keeping keyframes whose points are still
// visible: Engel, Koltun and Cremers, TPAMI 40(3), 2018, §IV-B).
size_t SlidingWindowEstimator::Impl::keyframeToMarginalise() const {
  const int need = o.window.anchor_min_shared_tracks;
  if (need <= 0 || states.size() < 3 || !states[1]->keyframe) return 0;
  const State& x0 = *states.front();
  const State& newest = *states.back();
  // Landmarks the oldest keyframe and the newest state both still observe (a track whose
  // landmark left with an earlier marginalisation and was re-triangulated does not count).
  int shared = 0;
  for (const auto& track : newest.left_px) {
    const auto it = landmarks.find(track.first);
    if (it == landmarks.end()) continue;
    shared += it->second.obs.count(x0.uid) > 0 && it->second.obs.count(newest.uid) > 0 ? 1 : 0;
  }
  return shared >= need ? 1 : 0;
}

// Schur complement of the keyframe x_m (the oldest, or the second oldest behind an anchor) and the
// landmarks of the problem that leave with it (with all their observations) into a dense linear
// prior on the states they connect to. With the oldest, every landmark it observes leaves. Behind
// an anchor only those neither the anchor nor the newest state observes leave (tracks that ended
// away from the anchor); x_m's observations of the others are dropped, so the anchor keeps its
// landmarks and the live tracks theirs, and no observation is used twice. x_m's IMU and
// bias factors go into the prior, so its neighbours are joined by the prior from then on (their IMU
// link is marked by to_next).
//
// First-estimate Jacobians: a state that is already in the previous prior keeps that prior's
// linearisation point x_lin; the Jacobians of every factor folded into the new prior are taken
// with such states at x_lin (residuals at the current estimate), so the old and the new prior
// agree on the linearisation point of each state and the unobservable directions (global
// position, yaw) gain no information from mixing linearisation points. The new prior is
// r = r0 + J* (x [-] x_lin) with r0 shifted from the current estimate to x_lin.
void SlidingWindowEstimator::Impl::marginaliseKeyframe(Built* b, size_t index) {
  State& xm = *states.at(index);
  const std::uint64_t anchor_uid = states.front()->uid;
  const std::uint64_t newest_uid = states.back()->uid;
  std::set<std::uint64_t> marg_landmarks;
  for (auto lid : b->landmark_ids) {
    const auto& obs = landmarks.at(lid).obs;
    if (!obs.count(xm.uid)) continue;
    if (index == 0 || !(obs.count(anchor_uid) || obs.count(newest_uid))) marg_landmarks.insert(lid);
  }
  std::vector<ceres::ResidualBlockId> F;
  std::set<std::uint64_t> keep_uids;
  for (const auto& r : b->records) {
    if (r.removed) continue;
    const bool touches_xm =
        std::find(r.state_uids.begin(), r.state_uids.end(), xm.uid) != r.state_uids.end();
    const bool touches_lm = r.landmark && marg_landmarks.count(*r.landmark);
    if (r.landmark && !touches_lm) continue;  // a kept landmark: xm's observation is dropped
    if (!(touches_xm || touches_lm || r.is_prior)) continue;
    F.push_back(r.id);
    for (auto uid : r.state_uids) {
      if (uid != xm.uid) keep_uids.insert(uid);
    }
  }
  std::vector<State*> keep;
  for (const auto& s : states) {
    if (keep_uids.count(s->uid)) keep.push_back(s.get());
  }
  std::vector<State*> dense_states = {&xm};
  dense_states.insert(dense_states.end(), keep.begin(), keep.end());
  std::vector<double*> params;
  for (State* s : dense_states) {
    params.push_back(s->pose);
    params.push_back(s->vel);
    params.push_back(s->bias);
  }
  for (auto lid : marg_landmarks) params.push_back(b->point_of.at(lid));
  const int dense_size = kStateTangentSize * static_cast<int>(dense_states.size());

  // The linearisation point of each state: the previous prior's, or the current estimate.
  std::map<std::uint64_t, StateValues> old_lin;
  if (prior && o.window.first_estimate_jacobians) {
    for (size_t i = 0; i < prior_uids.size(); ++i) old_lin[prior_uids[i]] = prior->x_lin[i];
  }
  std::vector<StateValues> current, lin;
  for (State* s : dense_states) {
    current.push_back(stateValues(s->pose, s->vel, s->bias));
    auto it = old_lin.find(s->uid);
    lin.push_back(it != old_lin.end() ? it->second : current.back());
  }
  auto setValues = [&](const std::vector<StateValues>& v) {
    for (size_t i = 0; i < dense_states.size(); ++i) {
      std::copy(v[i].begin(), v[i].begin() + 7, dense_states[i]->pose);
      std::copy(v[i].begin() + 7, v[i].begin() + 10, dense_states[i]->vel);
      std::copy(v[i].begin() + 10, v[i].end(), dense_states[i]->bias);
    }
  };
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = params;
  eo.residual_blocks = F;
  eo.num_threads = 1;
  std::vector<double> residuals;
  ceres::CRSMatrix crs;
  if (!old_lin.empty()) {
    setValues(lin);
    b->problem->Evaluate(eo, nullptr, nullptr, nullptr, &crs);
    setValues(current);
    b->problem->Evaluate(eo, nullptr, &residuals, nullptr, nullptr);
  } else {
    b->problem->Evaluate(eo, nullptr, &residuals, nullptr, &crs);
  }
  const Eigen::Map<const Eigen::VectorXd> r(residuals.data(), static_cast<int>(residuals.size()));
  if (crs.num_cols != dense_size + 3 * static_cast<int>(marg_landmarks.size())) {
    throw Error("SlidingWindowEstimator: marginalisation size mismatch (" +
                std::to_string(crs.num_cols) + " columns)");
  }
  const InformationSystem reduced =
      eliminatePointBlocksFromJacobian(crs.num_cols, crs.rows, crs.cols, crs.values, r, dense_size);
  const InformationSystem kept = eliminateLeading(reduced, kStateTangentSize);
  MarginalisationPrior p;
  factorInformation(kept, 1e-10, &p.J, &p.r0);
  // From the current estimate to x_lin: r0 + J* (x [-] x_cur) = (r0 - J* (x_cur [-] x_lin)) +
  // J* (x [-] x_lin) to first order.
  Eigen::VectorXd dx(kStateTangentSize * static_cast<int>(keep.size()));
  for (size_t i = 0; i < keep.size(); ++i) {
    const StateValues& l = lin[i + 1];
    dx.segment<kStateTangentSize>(kStateTangentSize * static_cast<int>(i)) =
        stateMinus(keep[i]->pose, keep[i]->vel, keep[i]->bias, l);
    p.x_lin.push_back(l);
  }
  p.r0 -= p.J * dx;
  prior_uids.clear();
  for (State* s : keep) prior_uids.push_back(s->uid);
  b->problem.reset();  // it points at blocks that are about to go
  prior = p;
  prior_factor.reset();
  for (auto lid : marg_landmarks) landmarks.erase(lid);
  removeStateObservations(xm.uid);
  if (static_gravity && static_gravity->first == xm.uid)
    static_gravity.reset();                           // in the prior now
  if (index > 0) states[index - 1]->to_next.reset();  // its IMU factor to xm is in the prior
  states.erase(states.begin() + static_cast<std::ptrdiff_t>(index));
  ++stats.num_marginalisations;
  if (index > 0) ++stats.num_anchor_marginalisations;
}

// The window's information on its states (parameterOrder's state columns; H only, g is left
// zero: the covariance needs no gradient) with the problem's landmarks eliminated, at the current
// estimate, robust losses applied: each live residual block
// evaluated on its own (tangent-space Jacobians from Ceres), the reprojections of one landmark
// summed per pose and folded in by their 3x3 Schur complement. The same system as
// eliminatePointBlocksFromJacobian on the problem's CRS Jacobian, without building that Jacobian
// (a new program and two sparse copies per update: most of the covariance's cost).
InformationSystem SlidingWindowEstimator::Impl::reducedStateInformation(const Built& b) const {
  const int n = kStateTangentSize * static_cast<int>(states.size());
  InformationSystem out;
  out.H = Eigen::MatrixXd::Zero(n, n);
  out.g = Eigen::VectorXd::Zero(n);
  std::vector<std::pair<const double*, int>> column;  // parameter block -> first column
  for (size_t k = 0; k < states.size(); ++k) {
    const int c = kStateTangentSize * static_cast<int>(k);
    column.emplace_back(states[k]->pose, c);
    column.emplace_back(states[k]->vel, c + kPoseTangentSize);
    column.emplace_back(states[k]->bias, c + kPoseTangentSize + kVelocitySize);
  }
  const auto columnOf = [&column](const double* block) {
    for (const auto& [p, c] : column) {
      if (p == block) return c;
    }
    throw Error("SlidingWindowEstimator: a factor's block is not a window state");
  };
  // Reprojections: the pure residual with each state's rotation computed once (the factors
  // evaluated through Ceres cost ~2x as much per block).
  const std::vector<WindowPose> poses = windowPoses();
  // First-estimate Jacobians (as the problem's factors, FirstEstimateCostFunction): the
  // reprojections of a state in the prior are differentiated at the prior's x_lin of its pose.
  std::vector<WindowPose> lin_poses;
  std::set<std::uint64_t> lin_uids;
  if (prior && o.window.first_estimate_jacobians) {
    lin_poses = poses;
    for (size_t i = 0; i < prior_uids.size(); ++i) {
      for (auto& wp : lin_poses) {
        if (wp.uid != prior_uids[i]) continue;
        const SE3 T = poseFromBlock(prior->x_lin[i].data());
        wp.R_W_B = T.rotationMatrix();
        wp.p_W_B = T.translation();
        lin_uids.insert(wp.uid);
      }
    }
  }
  const Eigen::Matrix2d S = reprojectionSqrtInformation(o.vision.pixel_sigma_px);
  PointBlockAccumulator point;
  std::optional<std::uint64_t> current_landmark;
  const auto flushPoint = [&]() {
    if (current_landmark) point.eliminateInto(&out, 1e-12);
    current_landmark.reset();
  };
  std::vector<double*> blocks;
  std::vector<int> cols, offsets;
  std::vector<double> jac_storage;
  std::vector<double*> jac_ptrs;
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  for (const auto& r : b.records) {
    if (r.removed) continue;
    if (r.landmark) {
      // A landmark's reprojections are consecutive records (build() adds them together).
      if (current_landmark != r.landmark) {
        flushPoint();
        point.clear();
        current_landmark = r.landmark;
      }
      Eigen::Vector2d e;
      ReprojectionJacobians J;
      int col = 0;
      if (lin_uids.count(r.state_uids.front())) {
        // The residual (for the loss) at the estimate, the Jacobian at the first estimate.
        Eigen::Vector2d e_lin;
        if (!reprojection(r, poses, &e, nullptr, &col) || !reprojection(r, lin_poses, &e_lin, &J)) {
          continue;
        }
      } else if (!reprojection(r, poses, &e, &J, &col)) {
        continue;  // as Ceres: a failed one adds nothing
      }
      e = S * e;
      Eigen::Matrix<double, 2, 9, Eigen::RowMajor> Jw;
      Jw << S * J.d_pose, S * J.d_point;
      correctJacobianForLoss<2, 9>(visual_loss.get(), e, &Jw);
      point.add<2>(col, Jw.leftCols<6>(), Jw.rightCols<3>(), Eigen::Vector2d::Zero());
      continue;
    }
    // Other factors through Ceres (tangent-space Jacobians, loss applied): one row block
    // [J_1 ... J_m], one product, scattered by block.
    b.problem->GetParameterBlocksForResidualBlock(r.id, &blocks);
    const int rows = b.problem->GetCostFunctionForResidualBlock(r.id)->num_residuals();
    cols.resize(blocks.size());
    offsets.resize(blocks.size() + 1);
    offsets[0] = 0;
    for (size_t i = 0; i < blocks.size(); ++i) {
      cols[i] = columnOf(blocks[i]);
      offsets[i + 1] = offsets[i] + b.problem->ParameterBlockTangentSize(blocks[i]);
    }
    const int width = offsets.back();
    jac_storage.resize(static_cast<size_t>(rows * width));
    jac_ptrs.resize(blocks.size());
    for (size_t i = 0; i < blocks.size(); ++i) jac_ptrs[i] = &jac_storage[rows * offsets[i]];
    if (!b.problem->EvaluateResidualBlock(r.id, true, nullptr, nullptr, jac_ptrs.data())) {
      continue;
    }
    RowMajor Jrow(rows, width);
    for (size_t i = 0; i < blocks.size(); ++i) {
      Jrow.middleCols(offsets[i], offsets[i + 1] - offsets[i]) =
          Eigen::Map<const RowMajor>(jac_ptrs[i], rows, offsets[i + 1] - offsets[i]);
    }
    const Eigen::MatrixXd Hb = Jrow.transpose() * Jrow;
    for (size_t i = 0; i < blocks.size(); ++i) {
      const int ni = offsets[i + 1] - offsets[i];
      for (size_t j = 0; j < blocks.size(); ++j) {
        const int nj = offsets[j + 1] - offsets[j];
        out.H.block(cols[i], cols[j], ni, nj) += Hb.block(offsets[i], offsets[j], ni, nj);
      }
    }
  }
  flushPoint();
  out.H = 0.5 * (out.H + out.H.transpose()).eval();
  return out;
}

// The newest state's 15x15 covariance: the newest state's block of the inverse of the window's
// landmark-eliminated information (equal to ceres::Covariance's on the same problem, checked by a
// test, at a fraction of the cost). Cholesky; the pivoted LDLT if that fails.
void SlidingWindowEstimator::Impl::updateCovariance(Built* b) {
  covariance.reset();
  if (!o.solver.covariance || states.empty()) return;
  const int n = kStateTangentSize * static_cast<int>(states.size());
  const InformationSystem S = reducedStateInformation(*b);
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(n, kStateTangentSize);
  E.bottomRows<kStateTangentSize>().setIdentity();
  Eigen::MatrixXd X;
  const Eigen::LLT<Eigen::MatrixXd> llt(S.H);
  if (llt.info() == Eigen::Success) {
    X = llt.solve(E);
  } else {
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(S.H);
    if (ldlt.info() != Eigen::Success) return;
    X = ldlt.solve(E);
  }
  const StateEstimate::Covariance C = X.bottomRows<kStateTangentSize>();
  if (!C.allFinite() || (C.diagonal().array() <= 0.0).any()) return;
  covariance = 0.5 * (C + C.transpose());
}

}  // namespace quadvio::backend
