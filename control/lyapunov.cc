#include "rtwin/control/lyapunov.h"

#include <complex>
#include <stdexcept>
#include <string>
#include <vector>

#include "rtwin/control/lapack.h"

namespace rtw::control {
namespace {

void CheckSquare(const Eigen::MatrixXd& a, const Eigen::MatrixXd& q, const char* who) {
  if (a.rows() != a.cols() || q.rows() != a.rows() || q.cols() != a.rows()) {
    throw std::invalid_argument(std::string(who) + ": A and Q must be square and of one size");
  }
  if (!a.allFinite() || !q.allFinite()) throw std::invalid_argument(std::string(who) + ": non-finite entry");
}

}  // namespace

void RealSchur(const Eigen::MatrixXd& a, Eigen::MatrixXd* t, Eigen::MatrixXd* u, Eigen::VectorXcd* eig) {
  const int n = static_cast<int>(a.rows());
  *t = a;
  u->resize(n, n);
  Eigen::VectorXd wr(n), wi(n);
  int sdim = 0, info = 0, lwork = -1;
  double query = 0;
  dgees_("V", "N", nullptr, &n, t->data(), &n, &sdim, wr.data(), wi.data(), u->data(), &n,
         &query, &lwork, nullptr, &info, 1, 1);
  lwork = static_cast<int>(query);
  std::vector<double> work(std::max(1, lwork));
  dgees_("V", "N", nullptr, &n, t->data(), &n, &sdim, wr.data(), wi.data(), u->data(), &n,
         work.data(), &lwork, nullptr, &info, 1, 1);
  if (info != 0) throw std::runtime_error("RealSchur: dgees failed, info " + std::to_string(info));
  if (eig != nullptr) {
    eig->resize(n);
    for (int i = 0; i < n; ++i) (*eig)(i) = std::complex<double>(wr(i), wi(i));
  }
}

void RealSchur2x2(const Eigen::Matrix2d& a, Eigen::Matrix2d* t, Eigen::Matrix2d* q) {
  double aa = a(0, 0), bb = a(0, 1), cc = a(1, 0), dd = a(1, 1), r1r, r1i, r2r, r2i, cs, sn;
  dlanv2_(&aa, &bb, &cc, &dd, &r1r, &r1i, &r2r, &r2i, &cs, &sn);
  *t << aa, bb, cc, dd;
  *q << cs, -sn, sn, cs;
}

namespace {

// Starts of the 1x1 / 2x2 diagonal blocks of T (a 2x2 block has t(i+1, i) !=
// 0), and whether T is block diagonal (exact zeros above the blocks).
std::vector<int> DiagonalBlocks(const Eigen::MatrixXd& t, bool* block_diagonal) {
  const int n = static_cast<int>(t.rows());
  std::vector<int> start;
  for (int i = 0; i < n; i += (i + 1 < n && t(i + 1, i) != 0.0) ? 2 : 1) start.push_back(i);
  start.push_back(n);
  *block_diagonal = true;
  for (size_t b = 0; b + 1 < start.size() && *block_diagonal; ++b) {
    const int r0 = start[b], r1 = start[b + 1];
    for (int i = r0; i < r1 && *block_diagonal; ++i) {
      for (int j = r1; j < n; ++j) {
        if (t(i, j) != 0.0) {
          *block_diagonal = false;
          break;
        }
      }
    }
  }
  return start;
}

// The decoupled equations of a block-diagonal T: block (i, j) of X solves
// op(T_i) X_ij + X_ij op(T_j)' = -Q_ij (dtrsyl on at most 2x2 blocks), so
// the whole solve is O(n^2) (modal coordinates of a mechanical system).
Eigen::MatrixXd BlockDiagonalLyapunov(const Eigen::MatrixXd& t, const Eigen::MatrixXd& q, bool transpose,
                                      const std::vector<int>& start) {
  const int n = static_cast<int>(t.rows());
  const char* ta = transpose ? "T" : "N";
  const char* tb = transpose ? "N" : "T";
  Eigen::MatrixXd x(n, n);
  const int nb = static_cast<int>(start.size()) - 1;
  for (int bj = 0; bj < nb; ++bj) {
    const int j0 = start[bj], mj = start[bj + 1] - j0;
    for (int bi = 0; bi < nb; ++bi) {
      const int i0 = start[bi], mi = start[bi + 1] - i0;
      double c[4], ti[4], tj[4];
      for (int a = 0; a < mi; ++a)
        for (int b = 0; b < mi; ++b) ti[a + mi * b] = t(i0 + a, i0 + b);
      for (int a = 0; a < mj; ++a)
        for (int b = 0; b < mj; ++b) tj[a + mj * b] = t(j0 + a, j0 + b);
      for (int a = 0; a < mi; ++a)
        for (int b = 0; b < mj; ++b) c[a + mi * b] = -q(i0 + a, j0 + b);
      double scale = 1.0;
      int info = 0, isgn = 1;
      dtrsyl_(ta, tb, &isgn, &mi, &mj, ti, &mi, tj, &mj, c, &mi, &scale, &info, 1, 1);
      if (info < 0) throw std::runtime_error("SchurLyapunov: dtrsyl argument error " + std::to_string(info));
      if (info == 1) throw std::runtime_error("SchurLyapunov: T and -T' have (nearly) common eigenvalues");
      for (int a = 0; a < mi; ++a)
        for (int b = 0; b < mj; ++b) x(i0 + a, j0 + b) = c[a + mi * b] / scale;
    }
  }
  return 0.5 * (x + x.transpose());
}

}  // namespace

Eigen::MatrixXd SchurLyapunov(const Eigen::MatrixXd& t, const Eigen::MatrixXd& q, bool transpose) {
  CheckSquare(t, q, "SchurLyapunov");
  const int n = static_cast<int>(t.rows());
  if (n == 0) return Eigen::MatrixXd(0, 0);
  bool block_diagonal = false;
  const std::vector<int> start = DiagonalBlocks(t, &block_diagonal);
  if (block_diagonal) return BlockDiagonalLyapunov(t, q, transpose, start);
  // op(T) X + X op(T)' = -Q: dtrsyl3 with (TRANA, TRANB) = (N, T) or (T, N).
  const char* ta = transpose ? "T" : "N";
  const char* tb = transpose ? "N" : "T";
  Eigen::MatrixXd c = -q;
  double scale = 1.0;
  int info = 0, isgn = 1, liwork = -1, ldswork = -1;
  int iquery = 0;
  double squery[2] = {0, 0};
  dtrsyl3_(ta, tb, &isgn, &n, &n, t.data(), &n, t.data(), &n, c.data(), &n, &scale, &iquery, &liwork,
           squery, &ldswork, &info, 1, 1);
  liwork = std::max(1, iquery);
  ldswork = std::max(2, static_cast<int>(squery[0]));
  const int cols = std::max(1, static_cast<int>(squery[1]));
  std::vector<int> iwork(liwork);
  std::vector<double> swork(static_cast<size_t>(ldswork) * cols);
  info = 0;
  dtrsyl3_(ta, tb, &isgn, &n, &n, t.data(), &n, t.data(), &n, c.data(), &n, &scale, iwork.data(), &liwork,
           swork.data(), &ldswork, &info, 1, 1);
  if (info < 0) throw std::runtime_error("SchurLyapunov: dtrsyl3 argument error " + std::to_string(info));
  if (info == 1) throw std::runtime_error("SchurLyapunov: T and -T' have (nearly) common eigenvalues");
  c /= scale;
  return 0.5 * (c + c.transpose());
}

Eigen::MatrixXd ContinuousLyapunov(const Eigen::MatrixXd& a, const Eigen::MatrixXd& q) {
  CheckSquare(a, q, "ContinuousLyapunov");
  const int n = static_cast<int>(a.rows());
  if (n == 0) return Eigen::MatrixXd(0, 0);
  Eigen::MatrixXd t, u;
  RealSchur(a, &t, &u);
  // T Y + Y T' = -U' Q U
  Eigen::MatrixXd y;
  try {
    y = SchurLyapunov(t, u.transpose() * q * u, false);
  } catch (const std::runtime_error&) {
    throw std::runtime_error("ContinuousLyapunov: A and -A' have (nearly) common eigenvalues");
  }
  Eigen::MatrixXd x = u * y * u.transpose();
  return 0.5 * (x + x.transpose());
}

Eigen::MatrixXd DiscreteLyapunov(const Eigen::MatrixXd& a, const Eigen::MatrixXd& q) {
  CheckSquare(a, q, "DiscreteLyapunov");
  using C = std::complex<double>;
  const int n = static_cast<int>(a.rows());
  if (n == 0) return Eigen::MatrixXd(0, 0);
  Eigen::MatrixXcd t = a.cast<C>(), u(n, n);
  Eigen::VectorXcd w(n);
  std::vector<double> rwork(n);
  int sdim = 0, info = 0, lwork = -1;
  C query;
  zgees_("V", "N", nullptr, &n, t.data(), &n, &sdim, w.data(), u.data(), &n, &query, &lwork,
         rwork.data(), nullptr, &info, 1, 1);
  lwork = static_cast<int>(query.real());
  std::vector<C> work(std::max(1, lwork));
  zgees_("V", "N", nullptr, &n, t.data(), &n, &sdim, w.data(), u.data(), &n, work.data(), &lwork,
         rwork.data(), nullptr, &info, 1, 1);
  if (info != 0) throw std::runtime_error("DiscreteLyapunov: zgees failed, info " + std::to_string(info));
  // Y - T Y T^H = U^H Q U, column j from the last: (I - conj(t_jj) T) y_j = q_j + T sum_{k>j} conj(t_jk) y_k.
  const Eigen::MatrixXcd qt = u.adjoint() * q.cast<C>() * u;
  Eigen::MatrixXcd y = Eigen::MatrixXcd::Zero(n, n);
  for (int j = n - 1; j >= 0; --j) {
    Eigen::VectorXcd rhs = qt.col(j);
    if (j + 1 < n) {
      const Eigen::VectorXcd wsum = y.rightCols(n - j - 1) * t.row(j).tail(n - j - 1).adjoint();
      rhs += t.triangularView<Eigen::Upper>() * wsum;
    }
    Eigen::MatrixXcd m = -std::conj(t(j, j)) * t;
    m.diagonal().array() += 1.0;
    for (int i = 0; i < n; ++i) {
      if (std::abs(m(i, i)) < 1e-14) throw std::runtime_error("DiscreteLyapunov: lambda_i lambda_j = 1 (no unique solution)");
    }
    y.col(j) = m.triangularView<Eigen::Upper>().solve(rhs);
  }
  Eigen::MatrixXd x = (u * y * u.adjoint()).real();
  return 0.5 * (x + x.transpose());
}

}  // namespace rtw::control
