// Schur-complement steps of the window's marginalisation and covariance (schur_complement.hpp).
#include "quadvio/backend/schur_complement.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "quadvio/core/error.hpp"

namespace quadvio::backend {

namespace {

// Pseudo-inverse of a symmetric matrix over the eigenvalues above rel_eps of its largest.
template <typename M>
M pseudoInverse(const M& A, double rel_eps) {
  Eigen::SelfAdjointEigenSolver<M> es(A);
  const double top = std::max(0.0, es.eigenvalues().maxCoeff());
  const double eps = rel_eps * top;
  auto inv = es.eigenvalues();
  for (int i = 0; i < inv.size(); ++i) inv[i] = es.eigenvalues()[i] > eps ? 1.0 / inv[i] : 0.0;
  return es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
}

}  // namespace

InformationSystem eliminatePointBlocks(const Eigen::SparseMatrix<double>& H,
                                       const Eigen::VectorXd& g, int dense_size, double rel_eps) {
  const int n = static_cast<int>(H.cols());
  if (H.rows() != n || g.size() != n || dense_size < 0 || dense_size > n ||
      (n - dense_size) % 3 != 0) {
    throw Error("eliminatePointBlocks: H " + std::to_string(H.rows()) + " x " +
                std::to_string(H.cols()) + ", g " + std::to_string(g.size()) + ", dense part " +
                std::to_string(dense_size) + ": sizes do not match 3x3 point blocks");
  }
  InformationSystem out;
  out.H = Eigen::MatrixXd::Zero(dense_size, dense_size);
  out.g = g.head(dense_size);
  for (int c = 0; c < dense_size; ++c) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(H, c); it; ++it) {
      if (it.row() < dense_size) out.H(it.row(), c) += it.value();
    }
  }
  std::vector<int> local(dense_size, -1);
  std::vector<int> rows;
  Eigen::MatrixXd B;
  for (int p = dense_size; p < n; p += 3) {
    Eigen::Matrix3d Hll = Eigen::Matrix3d::Zero();
    rows.clear();
    for (int k = 0; k < 3; ++k) {
      for (Eigen::SparseMatrix<double>::InnerIterator it(H, p + k); it; ++it) {
        const int r = static_cast<int>(it.row());
        if (r < dense_size) {
          if (local[r] < 0) {
            local[r] = static_cast<int>(rows.size());
            rows.push_back(r);
          }
        } else if (r >= p && r < p + 3) {
          Hll(r - p, k) += it.value();
        } else if (it.value() != 0.0) {
          throw Error("eliminatePointBlocks: point blocks at columns " + std::to_string(p) +
                      " and " + std::to_string(r - (r - dense_size) % 3) + " are coupled");
        }
      }
    }
    B = Eigen::MatrixXd::Zero(static_cast<int>(rows.size()), 3);
    for (int k = 0; k < 3; ++k) {
      for (Eigen::SparseMatrix<double>::InnerIterator it(H, p + k); it; ++it) {
        if (it.row() < dense_size) B(local[it.row()], k) += it.value();
      }
    }
    const Eigen::Matrix3d Hll_inv =
        pseudoInverse<Eigen::Matrix3d>(0.5 * (Hll + Hll.transpose()), rel_eps);
    const Eigen::MatrixXd BHinv = B * Hll_inv;
    const Eigen::MatrixXd update = BHinv * B.transpose();
    const Eigen::VectorXd gu = BHinv * g.segment<3>(p);
    for (size_t i = 0; i < rows.size(); ++i) {
      out.g[rows[i]] -= gu[static_cast<int>(i)];
      for (size_t j = 0; j < rows.size(); ++j) {
        out.H(rows[i], rows[j]) -= update(static_cast<int>(i), static_cast<int>(j));
      }
    }
    for (int r : rows) local[r] = -1;
  }
  out.H = 0.5 * (out.H + out.H.transpose()).eval();
  return out;
}

InformationSystem eliminatePointBlocksFromJacobian(int num_cols, const std::vector<int>& row_start,
                                                   const std::vector<int>& cols,
                                                   const std::vector<double>& values,
                                                   const Eigen::VectorXd& r, int dense_size,
                                                   double rel_eps) {
  const int rows = static_cast<int>(row_start.size()) - 1;
  if (rows < 0 || r.size() != rows || dense_size < 0 || dense_size > num_cols ||
      (num_cols - dense_size) % 3 != 0) {
    throw Error("eliminatePointBlocksFromJacobian: " + std::to_string(rows) + " rows, r " +
                std::to_string(r.size()) + ", " + std::to_string(num_cols) +
                " columns, dense part " + std::to_string(dense_size) +
                ": sizes do not match 3-column points");
  }
  const int points = (num_cols - dense_size) / 3;
  std::vector<std::vector<int>> point_rows(points);
  std::vector<int> dense_rows;
  for (int i = 0; i < rows; ++i) {
    int point = -1;
    for (int k = row_start[i]; k < row_start[i + 1]; ++k) {
      if (cols[k] < dense_size) continue;
      const int p = (cols[k] - dense_size) / 3;
      if (point >= 0 && p != point) {
        throw Error("eliminatePointBlocksFromJacobian: row " + std::to_string(i) +
                    " touches points " + std::to_string(point) + " and " + std::to_string(p));
      }
      point = p;
    }
    if (point >= 0) {
      point_rows[point].push_back(i);
    } else {
      dense_rows.push_back(i);
    }
  }
  InformationSystem out;
  // Rows touching no point (IMU, bias, range, prior factors): consecutive rows with the same
  // columns (one residual block's rows) form a small dense block whose J^T J is scattered into H,
  // so the cost follows the blocks' sizes, not rows x dense_size^2.
  out.H = Eigen::MatrixXd::Zero(dense_size, dense_size);
  out.g = Eigen::VectorXd::Zero(dense_size);
  for (size_t a = 0; a < dense_rows.size();) {
    const int i0 = dense_rows[a];
    const auto pattern_begin = cols.begin() + row_start[i0];
    const int c = row_start[i0 + 1] - row_start[i0];
    size_t b = a + 1;
    while (b < dense_rows.size()) {
      const int i = dense_rows[b];
      if (row_start[i + 1] - row_start[i] != c ||
          !std::equal(pattern_begin, pattern_begin + c, cols.begin() + row_start[i])) {
        break;
      }
      ++b;
    }
    const int m = static_cast<int>(b - a);
    Eigen::MatrixXd Jb(m, c);
    Eigen::VectorXd rb(m);
    for (int k = 0; k < m; ++k) {
      const int i = dense_rows[a + static_cast<size_t>(k)];
      for (int j = 0; j < c; ++j) Jb(k, j) = values[row_start[i] + j];
      rb[k] = r[i];
    }
    const Eigen::MatrixXd Hb = Jb.transpose() * Jb;
    const Eigen::VectorXd gb = Jb.transpose() * rb;
    for (int j1 = 0; j1 < c; ++j1) {
      const int col1 = pattern_begin[j1];
      out.g[col1] += gb[j1];
      for (int j2 = 0; j2 < c; ++j2) out.H(col1, pattern_begin[j2]) += Hb(j1, j2);
    }
    a = b;
  }
  // Each point: its rows' state columns Js and point columns Jl. The fast path covers the
  // window's reprojection rows, each touching 6 consecutive columns (one pose's tangent): per pose
  // fixed-size 6x6 / 6x3 sums, and the Schur update B_a Hll^-1 B_b^T block by block (about 3x
  // faster than the generic path's dynamic matrices); any other point takes the generic path.
  std::vector<int> local(dense_size, -1);
  std::vector<int> used, row_idx;
  std::vector<double> row_val;
  PointBlockAccumulator acc;
  auto fastPoint = [&](int p, const std::vector<int>& pr) {
    // Layout check first: a point that fails it adds nothing and goes to the generic path whole.
    for (int i : pr) {
      const int k0 = row_start[i], k1 = row_start[i + 1];
      // 6 consecutive state columns, then the point's 3 (CRS columns are sorted).
      if (k1 - k0 != 9 || cols[k0] + 5 != cols[k0 + 5] || cols[k0 + 5] >= dense_size ||
          cols[k0 + 6] != dense_size + 3 * p) {
        return false;
      }
    }
    acc.clear();
    for (int i : pr) {
      const int k0 = row_start[i];
      acc.add<1>(cols[k0],
                 Eigen::Map<const Eigen::Matrix<double, 1, 6, Eigen::RowMajor>>(&values[k0]),
                 Eigen::Map<const Eigen::Matrix<double, 1, 3, Eigen::RowMajor>>(&values[k0 + 6]),
                 Eigen::Matrix<double, 1, 1>(r[i]));
    }
    acc.eliminateInto(&out, rel_eps);
    return true;
  };
  for (int p = 0; p < points; ++p) {
    const auto& pr = point_rows[p];
    if (pr.empty()) continue;
    if (fastPoint(p, pr)) continue;
    used.clear();
    for (int i : pr) {
      for (int k = row_start[i]; k < row_start[i + 1]; ++k) {
        if (cols[k] < dense_size && local[cols[k]] < 0) {
          local[cols[k]] = static_cast<int>(used.size());
          used.push_back(cols[k]);
        }
      }
    }
    // Row by row: each row touches few state columns (a reprojection: one pose), so Js^T Js is
    // summed from the rows' own nonzeros instead of a dense product over all the point's states.
    const int n_used = static_cast<int>(used.size());
    Eigen::MatrixXd Hs = Eigen::MatrixXd::Zero(n_used, n_used);
    Eigen::MatrixXd B = Eigen::MatrixXd::Zero(n_used, 3);
    Eigen::VectorXd gs = Eigen::VectorXd::Zero(n_used);
    Eigen::Matrix3d Hll = Eigen::Matrix3d::Zero();
    Eigen::Vector3d gl = Eigen::Vector3d::Zero();
    for (int i : pr) {
      row_idx.clear();
      row_val.clear();
      Eigen::Vector3d jl = Eigen::Vector3d::Zero();
      for (int k = row_start[i]; k < row_start[i + 1]; ++k) {
        if (cols[k] < dense_size) {
          row_idx.push_back(local[cols[k]]);
          row_val.push_back(values[k]);
        } else {
          jl[cols[k] - dense_size - 3 * p] = values[k];
        }
      }
      for (size_t u = 0; u < row_idx.size(); ++u) {
        gs[row_idx[u]] += row_val[u] * r[i];
        B.row(row_idx[u]) += row_val[u] * jl.transpose();
        for (size_t v = 0; v < row_idx.size(); ++v)
          Hs(row_idx[u], row_idx[v]) += row_val[u] * row_val[v];
      }
      Hll += jl * jl.transpose();
      gl += jl * r[i];
    }
    const Eigen::Matrix3d Hll_inv = pseudoInverse<Eigen::Matrix3d>(Hll, rel_eps);
    const Eigen::MatrixXd BHinv = B * Hll_inv;
    Hs -= BHinv * B.transpose();
    gs -= BHinv * gl;
    for (size_t a = 0; a < used.size(); ++a) {
      out.g[used[a]] += gs[static_cast<int>(a)];
      for (size_t b = 0; b < used.size(); ++b) {
        out.H(used[a], used[b]) += Hs(static_cast<int>(a), static_cast<int>(b));
      }
    }
    for (int c : used) local[c] = -1;
  }
  out.H = 0.5 * (out.H + out.H.transpose()).eval();
  return out;
}

void PointBlockAccumulator::clear() {
  blocks_.clear();
  Hll_.setZero();
  gl_.setZero();
}

PointBlockAccumulator::PoseBlock& PointBlockAccumulator::block(int col0) {
  for (auto& b : blocks_) {
    if (b.col0 == col0) return b;
  }
  blocks_.push_back(PoseBlock{col0, Eigen::Matrix<double, 6, 6>::Zero(),
                              Eigen::Matrix<double, 6, 3>::Zero(),
                              Eigen::Matrix<double, 6, 1>::Zero()});
  return blocks_.back();
}

void PointBlockAccumulator::eliminateInto(InformationSystem* out, double rel_eps) const {
  const Eigen::Matrix3d Hll_inv = pseudoInverse<Eigen::Matrix3d>(Hll_, rel_eps);
  for (size_t a = 0; a < blocks_.size(); ++a) {
    const PoseBlock& ba = blocks_[a];
    const Eigen::Matrix<double, 6, 3> BH = ba.B * Hll_inv;
    out->g.segment<6>(ba.col0) += ba.g - BH * gl_;
    out->H.block<6, 6>(ba.col0, ba.col0) += ba.A - BH * ba.B.transpose();
    for (size_t c = a + 1; c < blocks_.size(); ++c) {
      const Eigen::Matrix<double, 6, 6> M = BH * blocks_[c].B.transpose();
      out->H.block<6, 6>(ba.col0, blocks_[c].col0) -= M;
      out->H.block<6, 6>(blocks_[c].col0, ba.col0) -= M.transpose();
    }
  }
}

InformationSystem eliminateLeading(const InformationSystem& s, int m, double rel_eps) {
  const int n = static_cast<int>(s.H.rows());
  if (m < 0 || m > n || s.H.cols() != n || s.g.size() != n) {
    throw Error("eliminateLeading: cannot eliminate " + std::to_string(m) + " of " +
                std::to_string(n) + " variables");
  }
  if (m == 0) return s;  // nothing to eliminate (the eigen-solver would see an empty block)
  const int k = n - m;
  const Eigen::MatrixXd Hmm_inv = pseudoInverse<Eigen::MatrixXd>(
      0.5 * (s.H.topLeftCorner(m, m) + s.H.topLeftCorner(m, m).transpose()), rel_eps);
  const Eigen::MatrixXd Hkm_Hinv = s.H.bottomLeftCorner(k, m) * Hmm_inv;
  InformationSystem out;
  out.H = s.H.bottomRightCorner(k, k) - Hkm_Hinv * s.H.topRightCorner(m, k);
  out.H = 0.5 * (out.H + out.H.transpose()).eval();
  out.g = s.g.tail(k) - Hkm_Hinv * s.g.head(m);
  return out;
}

void factorInformation(const InformationSystem& s, double rel_eps, Eigen::MatrixXd* J,
                       Eigen::VectorXd* r0) {
  // Pivoted LDLT, H = P^T L D L^T P: J = D^1/2 L^T P and r0 = D^-1/2 L^-1 P g give J^T J = H and
  // J^T r0 = g at about a sixth of an eigen-decomposition's cost (the window marginalises at most
  // keyframes). Pivots at or below rel_eps of the largest carry no information (the gauge) and are
  // dropped; diagonal pivoting puts them last for a positive semi-definite H.
  const Eigen::MatrixXd H = 0.5 * (s.H + s.H.transpose());
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(H);
  if (ldlt.info() == Eigen::Success) {
    const Eigen::VectorXd D = ldlt.vectorD();
    const double eps = rel_eps * std::max(0.0, D.maxCoeff());
    const Eigen::MatrixXd L = ldlt.matrixL();
    const Eigen::MatrixXd PtL = ldlt.transpositionsP().transpose() * L;
    const Eigen::VectorXd Pg = ldlt.transpositionsP() * s.g;
    const Eigen::VectorXd w = ldlt.matrixL().solve(Pg);
    std::vector<int> kept;
    for (int i = 0; i < D.size(); ++i) {
      if (D[i] > eps) kept.push_back(i);
    }
    J->resize(static_cast<int>(kept.size()), H.cols());
    r0->resize(static_cast<int>(kept.size()));
    for (size_t k = 0; k < kept.size(); ++k) {
      const double sd = std::sqrt(D[kept[k]]);
      J->row(static_cast<int>(k)) = sd * PtL.col(kept[k]).transpose();
      (*r0)[static_cast<int>(k)] = w[kept[k]] / sd;
    }
    if (J->allFinite() && r0->allFinite()) return;
  }
  // Fallback (not expected for a J^T J): the eigen-directions above rel_eps of the largest.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H);
  const double eps = rel_eps * std::max(0.0, es.eigenvalues().maxCoeff());
  std::vector<int> kept;
  for (int i = 0; i < es.eigenvalues().size(); ++i) {
    if (es.eigenvalues()[i] > eps) kept.push_back(i);
  }
  J->resize(static_cast<int>(kept.size()), H.cols());
  r0->resize(static_cast<int>(kept.size()));
  for (size_t i = 0; i < kept.size(); ++i) {
    const double lambda = es.eigenvalues()[kept[i]];
    const auto v = es.eigenvectors().col(kept[i]);
    J->row(static_cast<int>(i)) = std::sqrt(lambda) * v.transpose();
    (*r0)[static_cast<int>(i)] = v.dot(s.g) / std::sqrt(lambda);
  }
}

}  // namespace quadvio::backend
