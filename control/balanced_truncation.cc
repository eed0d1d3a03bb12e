#include "rtwin/control/balanced_truncation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "rtwin/control/lapack.h"
#include "rtwin/control/lyapunov.h"

namespace rtw::control {
namespace {

// R (n x rank) with W = R R' by Cholesky with complete pivoting (dpstrf):
// P' W P = U' U, so R = P U(0:rank, :)'. Pivots with a diagonal at round-off
// level end the factorisation, so a semidefinite W gives its numerical rank.
Eigen::MatrixXd SemidefiniteFactor(const Eigen::MatrixXd& w_in) {
  const int n = static_cast<int>(w_in.rows());
  Eigen::MatrixXd w = 0.5 * (w_in + w_in.transpose());
  const double wmax = w.diagonal().cwiseAbs().maxCoeff();
  if (!(wmax > 0)) return Eigen::MatrixXd::Zero(n, 0);
  std::vector<int> piv(n);
  std::vector<double> work(2 * n);
  int rank = 0, info = 0;
  // Continue to the round-off level (the eigen-factor this replaces kept
  // all non-negative eigenvalues).
  const double tol = wmax * std::numeric_limits<double>::epsilon() * 1e-3;
  dpstrf_("U", &n, w.data(), &n, piv.data(), &rank, &tol, work.data(), &info, 1);
  if (info < 0) throw std::runtime_error("BalancedTruncation: dpstrf argument error");
  Eigen::MatrixXd r = Eigen::MatrixXd::Zero(n, rank);
  for (int k = 0; k < rank; ++k) {
    for (int j = k; j < n; ++j) r(piv[j] - 1, k) = w(k, j);
  }
  return r;
}

// Thin SVD m = U S V' (dgesdd).
void Svd(const Eigen::MatrixXd& m_in, Eigen::MatrixXd* u, Eigen::VectorXd* s, Eigen::MatrixXd* v) {
  Eigen::MatrixXd m = m_in;
  const int r = static_cast<int>(m.rows()), c = static_cast<int>(m.cols()), k = std::min(r, c);
  u->resize(r, k);
  s->resize(k);
  if (k == 0) {
    v->resize(c, 0);
    return;
  }
  Eigen::MatrixXd vt(k, c);
  int lwork = -1, info = 0;
  double query = 0;
  std::vector<int> iwork(8 * k);
  dgesdd_("S", &r, &c, m.data(), &r, s->data(), u->data(), &r, vt.data(), &k, &query, &lwork,
          iwork.data(), &info, 1);
  lwork = static_cast<int>(query);
  std::vector<double> work(std::max(1, lwork));
  dgesdd_("S", &r, &c, m.data(), &r, s->data(), u->data(), &r, vt.data(), &k, work.data(), &lwork,
          iwork.data(), &info, 1);
  if (info != 0) throw std::runtime_error("BalancedTruncation: dgesdd failed");
  *v = vt.transpose();
}

// Everything in Schur coordinates of A = U T U': both gramians, their
// factors rc, ro (P = U rc rc' U', Q = U ro ro' U'), the SVD of
// ro' rc = (U ro)' (U rc) and the HSVs (padded with zeros to n).
struct SchurBalancing {
  Eigen::MatrixXd t, u, rc, ro, su, sv;
  Eigen::VectorXd s, hsv;
};

// Eigenvalues of the diagonal blocks of a quasi-triangular T all in Re < 0.
bool SchurStable(const Eigen::MatrixXd& t) {
  const int n = static_cast<int>(t.rows());
  for (int i = 0; i < n;) {
    if (i + 1 < n && t(i + 1, i) != 0.0) {
      // 2x2 block: Re of its eigenvalues < 0 iff trace < 0 and det > 0.
      const double tr = t(i, i) + t(i + 1, i + 1), det = t(i, i) * t(i + 1, i + 1) - t(i, i + 1) * t(i + 1, i);
      if (!(tr < 0.0 && det > 0.0)) return false;
      i += 2;
    } else {
      if (!(t(i, i) < 0.0)) return false;
      ++i;
    }
  }
  return true;
}

// bs = U' B and cs = C U in Schur coordinates; b.t (and b.u, empty for U = I) set.
void BalanceSchur(const Eigen::MatrixXd& bs, const Eigen::MatrixXd& cs, SchurBalancing* b) {
  const int n = static_cast<int>(b->t.rows());
  b->rc = SemidefiniteFactor(SchurLyapunov(b->t, bs * bs.transpose(), false));
  b->ro = SemidefiniteFactor(SchurLyapunov(b->t, cs.transpose() * cs, true));
  Svd(b->ro.transpose() * b->rc, &b->su, &b->s, &b->sv);
  b->hsv = Eigen::VectorXd::Zero(n);
  b->hsv.head(b->s.size()) = b->s;
}

SchurBalancing Balance(const StateSpace& g) {
  if (g.discrete()) throw std::invalid_argument("BalancedTruncation: continuous-time systems only");
  const int n = g.states();
  SchurBalancing b;
  Eigen::VectorXcd eig;
  RealSchur(g.A, &b.t, &b.u, &eig);
  for (int i = 0; i < n; ++i) {
    if (!(eig(i).real() < 0.0)) throw std::invalid_argument("BalancedTruncation: the system is not stable");
  }
  BalanceSchur(b.u.transpose() * g.B, g.C * b.u, &b);
  return b;
}

BalancedTruncationResult Truncate(const StateSpace& g, const SchurBalancing& b, int order) {
  if (order < 0) throw std::invalid_argument("BalancedTruncation: negative order");
  const int n = g.states();
  BalancedTruncationResult res;
  res.hankel_singular_values = b.hsv;
  const Eigen::VectorXd& s = b.s;
  // Only states with HSV above round-off can be balanced.
  const double floor = s.size() ? s[0] * n * 1e-15 : 0.0;
  int r = std::min<int>(order, static_cast<int>(s.size()));
  while (r > 0 && !(s[r - 1] > floor)) --r;
  res.error_bound = 2.0 * b.hsv.tail(n - r).sum();
  const Eigen::VectorXd is = s.head(r).cwiseSqrt().cwiseInverse();
  // In Schur coordinates: right = rc V_r S^-1/2, left = S^-1/2 U_r' ro'.
  const Eigen::MatrixXd right_s = b.rc * b.sv.leftCols(r) * is.asDiagonal();
  const Eigen::MatrixXd left_s = is.asDiagonal() * b.su.leftCols(r).transpose() * b.ro.transpose();
  res.right = b.u.size() ? Eigen::MatrixXd(b.u * right_s) : right_s;
  res.left = b.u.size() ? Eigen::MatrixXd(left_s * b.u.transpose()) : left_s;
  res.reduced = StateSpace(left_s * b.t * right_s, res.left * g.B, g.C * res.right, g.D, 0.0);
  return res;
}

BalancedTruncationResult Empty(const StateSpace& g) {
  BalancedTruncationResult res;
  res.reduced = g;
  res.hankel_singular_values.resize(0);
  res.left.resize(0, 0);
  res.right.resize(0, 0);
  return res;
}

}  // namespace

GramianFactors ComputeGramianFactors(const StateSpace& g) {
  GramianFactors f;
  if (g.states() == 0) {
    if (g.discrete()) throw std::invalid_argument("BalancedTruncation: continuous-time systems only");
    return f;
  }
  const SchurBalancing b = Balance(g);
  f.lc = b.u * b.rc;
  f.lo = b.u * b.ro;
  return f;
}

Eigen::VectorXd HankelSingularValues(const StateSpace& g) {
  if (g.states() == 0) return Eigen::VectorXd(0);
  return Balance(g).hsv;
}

BalancedTruncationResult BalancedTruncation(const StateSpace& g, int order) {
  if (order < 0) throw std::invalid_argument("BalancedTruncation: negative order");
  if (g.states() == 0) return Empty(g);
  return Truncate(g, Balance(g), order);
}

BalancedTruncationResult BalancedTruncation(const StateSpace& g,
                                            const std::function<int(const Eigen::VectorXd&)>& choose_order) {
  if (g.states() == 0) return Empty(g);
  const SchurBalancing b = Balance(g);
  return Truncate(g, b, choose_order(b.hsv));
}

BalancedTruncationResult BalancedTruncationSchur(
    const StateSpace& g, const std::function<int(const Eigen::VectorXd&)>& choose_order) {
  if (g.discrete()) throw std::invalid_argument("BalancedTruncation: continuous-time systems only");
  if (g.states() == 0) return Empty(g);
  const int n = g.states();
  for (int j = 0; j < n; ++j) {
    for (int i = j + 2; i < n; ++i) {
      if (g.A(i, j) != 0.0) throw std::invalid_argument("BalancedTruncationSchur: A is not quasi upper triangular");
    }
  }
  for (int i = 0; i + 2 < n; ++i) {
    if (g.A(i + 1, i) != 0.0 && g.A(i + 2, i + 1) != 0.0) {
      throw std::invalid_argument("BalancedTruncationSchur: A has consecutive 2x2 blocks overlapping");
    }
  }
  if (!SchurStable(g.A)) throw std::invalid_argument("BalancedTruncation: the system is not stable");
  SchurBalancing b;
  b.t = g.A;
  BalanceSchur(g.B, g.C, &b);
  return Truncate(g, b, choose_order(b.hsv));
}

}  // namespace rtw::control
