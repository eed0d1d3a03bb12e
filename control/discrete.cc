#include "rtwin/control/discrete.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include <unsupported/Eigen/MatrixFunctions>

namespace rtw::control {
#ifdef RTW_CONTROL_AVX2
namespace internal {
bool DoublingIterateAvx2(int n, const double* a, const double* g, double* h, double tol, int max_iterations);
}  // namespace internal
#endif
namespace {
#include "rtwin/control/dare_doubling.inc"

// The AVX2/FMA build of the iteration where the CPU has it (about 3x the
// matrix-product speed of the baseline SSE2 one); the same algorithm, results
// equal to round-off.
bool Doubling(int n, const double* a, const double* g, double* h, double tol, int max_iterations) {
#ifdef RTW_CONTROL_AVX2
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  if (avx2) return internal::DoublingIterateAvx2(n, a, g, h, tol, max_iterations);
#endif
  return DoublingIterate(n, a, g, h, tol, max_iterations);
}

}  // namespace

StateSpace DiscretizeZoh(const StateSpace& g, double t) {
  if (!(t > 0.0) || !std::isfinite(t)) throw std::invalid_argument("DiscretizeZoh: sample time must be > 0");
  if (g.discrete()) throw std::invalid_argument("DiscretizeZoh: the system is already discrete");
  const int n = g.states(), m = g.inputs();
  Eigen::MatrixXd big = Eigen::MatrixXd::Zero(n + m, n + m);
  big.topLeftCorner(n, n) = g.A * t;
  big.topRightCorner(n, m) = g.B * t;
  const Eigen::MatrixXd e = big.exp();
  return StateSpace(e.topLeftCorner(n, n), e.topRightCorner(n, m), g.C, g.D, t);
}

StateSpace BilinearToContinuous(const StateSpace& g) {
  if (!g.discrete()) throw std::invalid_argument("BilinearToContinuous: the system is continuous");
  const int n = g.states();
  const double a = 2.0 / g.sample_time, s = std::sqrt(2.0 * a);
  const Eigen::MatrixXd i = Eigen::MatrixXd::Identity(n, n);
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(g.A + i);
  // Partial-pivot LU does not report singularity: check the reciprocal condition.
  if (n > 0 && !(lu.rcond() > 1e-13)) {
    throw std::invalid_argument("BilinearToContinuous: A_d has an eigenvalue at -1 (no continuous image)");
  }
  const Eigen::MatrixXd mb = lu.solve(g.B);  // M B_d
  const Eigen::MatrixXd cm = g.C * lu.inverse();
  return StateSpace(a * lu.solve(g.A - i), s * mb, s * cm, g.D - g.C * mb, 0.0);
}

StateSpace BilinearToDiscrete(const StateSpace& g, double t) {
  if (!(t > 0.0) || !std::isfinite(t)) throw std::invalid_argument("BilinearToDiscrete: sample time must be > 0");
  if (g.discrete()) throw std::invalid_argument("BilinearToDiscrete: the system is already discrete");
  const int n = g.states();
  const double a = 2.0 / t, s = std::sqrt(2.0 * a);
  const Eigen::MatrixXd i = Eigen::MatrixXd::Identity(n, n);
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(a * i - g.A);
  if (n > 0 && !(lu.rcond() > 1e-13)) {
    throw std::invalid_argument("BilinearToDiscrete: A has an eigenvalue at 2 / T (no discrete image)");
  }
  const Eigen::MatrixXd nb = lu.solve(g.B);
  const Eigen::MatrixXd cn = g.C * lu.inverse();
  // (aI + A) N = N (aI + A) (they commute); solve instead of forming N.
  return StateSpace(lu.solve(a * i + g.A), s * nb, s * cn, g.D + g.C * nb, t);
}

VanLoanResult VanLoanDiscretize(const Eigen::MatrixXd& a, const Eigen::MatrixXd& g,
                                const Eigen::MatrixXd& qc, double t) {
  const auto n = a.rows();
  if (a.cols() != n || g.rows() != n || qc.rows() != g.cols() || qc.cols() != g.cols()) {
    throw std::invalid_argument("VanLoanDiscretize: shapes of A, G, Qc do not match");
  }
  if (!(t > 0.0) || !std::isfinite(t)) throw std::invalid_argument("VanLoanDiscretize: sample time must be > 0");
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  m.topLeftCorner(n, n) = -a * t;
  m.topRightCorner(n, n) = g * qc * g.transpose() * t;
  m.bottomRightCorner(n, n) = a.transpose() * t;
  const Eigen::MatrixXd e = m.exp();
  VanLoanResult r;
  r.ad = e.bottomRightCorner(n, n).transpose();
  r.qd = r.ad * e.topRightCorner(n, n);
  r.qd = 0.5 * (r.qd + r.qd.transpose());
  return r;
}

Eigen::MatrixXd SolveDare(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b,
                          const Eigen::MatrixXd& q, const Eigen::MatrixXd& r,
                          const DareOptions& opt) {
  const auto n = a.rows(), m = b.cols();
  if (a.cols() != n || b.rows() != n || q.rows() != n || q.cols() != n || r.rows() != m ||
      r.cols() != m) {
    throw std::invalid_argument("SolveDare: shapes of A, B, Q, R do not match");
  }
  if (!a.allFinite() || !b.allFinite() || !q.allFinite() || !r.allFinite()) {
    throw std::invalid_argument("SolveDare: non-finite entry");
  }
  const Eigen::LLT<Eigen::MatrixXd> rl(0.5 * (r + r.transpose()));
  if (rl.info() != Eigen::Success) throw std::invalid_argument("SolveDare: R is not positive definite");
  // The doubling iteration (dare_doubling.inc) from A0 = A, G0 = B R^-1 B', H0 = Q.
  const Eigen::MatrixXd g0 = b * rl.solve(b.transpose());
  Eigen::MatrixXd hk = 0.5 * (q + q.transpose());
  if (Doubling(static_cast<int>(n), a.data(), g0.data(), hk.data(), opt.tolerance, opt.max_iterations)) {
    // The stabilising solution makes A - B K Schur stable.
    const Eigen::MatrixXd k = (r + b.transpose() * hk * b).ldlt().solve(b.transpose() * hk * a);
    if (Eigenvalues(a - b * k).cwiseAbs().maxCoeff() < 1.0) return hk;
  }
  throw std::runtime_error("SolveDare: the doubling iteration did not converge (is (A, B) stabilisable and (A, Q) detectable?)");
}

KalmanResult SteadyKalman(const Eigen::MatrixXd& a, const Eigen::MatrixXd& c,
                          const Eigen::MatrixXd& q, const Eigen::MatrixXd& r) {
  if (c.cols() != a.rows()) throw std::invalid_argument("SteadyKalman: C columns != states");
  KalmanResult k;
  // The filter DARE is the control DARE of the dual (A', C').
  k.p_prior = SolveDare(a.transpose(), c.transpose(), q, r);
  const Eigen::MatrixXd s = c * k.p_prior * c.transpose() + r;
  k.gain = s.ldlt().solve(c * k.p_prior).transpose();
  k.p_post = k.p_prior - k.gain * c * k.p_prior;
  k.p_post = 0.5 * (k.p_post + k.p_post.transpose());
  return k;
}

}  // namespace rtw::control
