#include "control/lyapunov.h"

#include <complex>
#include <stdexcept>
#include <string>
#include <vector>

#include "control/lapack.h"

namespace rtw::control {
namespace {

void CheckSquare(const Eigen::MatrixXd& a, const Eigen::MatrixXd& q, const char* who) {
  if (a.rows() != a.cols() || q.rows() != a.rows() || q.cols() != a.rows()) {
    throw std::invalid_argument(std::string(who) + ": A and Q must be square and of one size");
  }
  if (!a.allFinite() || !q.allFinite()) throw std::invalid_argument(std::string(who) + ": non-finite entry");
}

}  // namespace

void RealSchur(const Eigen::MatrixXd& a, Eigen::MatrixXd* t, Eigen::MatrixXd* u) {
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
}

Eigen::MatrixXd ContinuousLyapunov(const Eigen::MatrixXd& a, const Eigen::MatrixXd& q) {
  CheckSquare(a, q, "ContinuousLyapunov");
  const int n = static_cast<int>(a.rows());
  if (n == 0) return Eigen::MatrixXd(0, 0);
  Eigen::MatrixXd t, u;
  RealSchur(a, &t, &u);
  // T Y + Y T' = -U' Q U
  Eigen::MatrixXd c = -(u.transpose() * q * u);
  double scale = 1.0;
  int info = 0, isgn = 1;
  dtrsyl_("N", "T", &isgn, &n, &n, t.data(), &n, t.data(), &n, c.data(), &n, &scale, &info, 1, 1);
  if (info < 0) throw std::runtime_error("ContinuousLyapunov: dtrsyl argument error");
  if (info == 1) throw std::runtime_error("ContinuousLyapunov: A and -A' have (nearly) common eigenvalues");
  Eigen::MatrixXd x = u * (c / scale) * u.transpose();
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
