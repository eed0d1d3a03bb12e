#include "control/balanced_truncation.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "control/lapack.h"
#include "control/lyapunov.h"

namespace rtw::control {
namespace {

// L with W = L L' from the eigendecomposition of the symmetric W (dsyevd).
Eigen::MatrixXd SymmetricFactor(const Eigen::MatrixXd& w_in) {
  const int n = static_cast<int>(w_in.rows());
  Eigen::MatrixXd v = 0.5 * (w_in + w_in.transpose());
  Eigen::VectorXd l(n);
  int lwork = -1, liwork = -1, info = 0, iquery = 0;
  double query = 0;
  dsyevd_("V", "L", &n, v.data(), &n, l.data(), &query, &lwork, &iquery, &liwork, &info, 1, 1);
  lwork = static_cast<int>(query);
  liwork = iquery;
  std::vector<double> work(std::max(1, lwork));
  std::vector<int> iwork(std::max(1, liwork));
  dsyevd_("V", "L", &n, v.data(), &n, l.data(), work.data(), &lwork, iwork.data(), &liwork, &info, 1, 1);
  if (info != 0) throw std::runtime_error("BalancedTruncation: dsyevd failed");
  for (int i = 0; i < n; ++i) v.col(i) *= std::sqrt(std::max(0.0, l[i]));
  return v;
}

// Thin SVD m = U S V' (dgesdd).
void Svd(const Eigen::MatrixXd& m_in, Eigen::MatrixXd* u, Eigen::VectorXd* s, Eigen::MatrixXd* v) {
  Eigen::MatrixXd m = m_in;
  const int r = static_cast<int>(m.rows()), c = static_cast<int>(m.cols()), k = std::min(r, c);
  u->resize(r, k);
  s->resize(k);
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

void CheckStableContinuous(const StateSpace& g) {
  if (g.discrete()) throw std::invalid_argument("BalancedTruncation: continuous-time systems only");
  if (!IsStable(g)) throw std::invalid_argument("BalancedTruncation: the system is not stable");
}

}  // namespace

GramianFactors ComputeGramianFactors(const StateSpace& g) {
  CheckStableContinuous(g);
  GramianFactors f;
  f.lc = SymmetricFactor(ContinuousLyapunov(g.A, g.B * g.B.transpose()));
  f.lo = SymmetricFactor(ContinuousLyapunov(g.A.transpose(), g.C.transpose() * g.C));
  return f;
}

Eigen::VectorXd HankelSingularValues(const StateSpace& g) {
  if (g.states() == 0) return Eigen::VectorXd(0);
  const GramianFactors f = ComputeGramianFactors(g);
  Eigen::MatrixXd u, v;
  Eigen::VectorXd s;
  Svd(f.lo.transpose() * f.lc, &u, &s, &v);
  return s;
}

BalancedTruncationResult BalancedTruncation(const StateSpace& g, int order) {
  if (order < 0) throw std::invalid_argument("BalancedTruncation: negative order");
  BalancedTruncationResult res;
  const int n = g.states();
  if (n == 0) {
    res.reduced = g;
    res.hankel_singular_values.resize(0);
    return res;
  }
  const GramianFactors f = ComputeGramianFactors(g);
  Eigen::MatrixXd u, v;
  Eigen::VectorXd s;
  Svd(f.lo.transpose() * f.lc, &u, &s, &v);
  res.hankel_singular_values = s;
  // Only states with HSV above round-off can be balanced.
  const double floor = s.size() ? s[0] * n * 1e-15 : 0.0;
  int r = std::min(order, n);
  while (r > 0 && !(s[r - 1] > floor)) --r;
  res.error_bound = 2.0 * s.tail(n - r).sum();
  const Eigen::VectorXd is = s.head(r).cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd tr = f.lc * v.leftCols(r) * is.asDiagonal();
  const Eigen::MatrixXd tl = is.asDiagonal() * u.leftCols(r).transpose() * f.lo.transpose();
  res.reduced = StateSpace(tl * g.A * tr, tl * g.B, g.C * tr, g.D, 0.0);
  return res;
}

}  // namespace rtw::control
