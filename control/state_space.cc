#include "rtwin/control/state_space.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "rtwin/control/lapack.h"

namespace rtw::control {
namespace {

void CheckFinite(const Eigen::MatrixXd& m, const char* name) {
  if (!m.allFinite()) throw std::invalid_argument(std::string("StateSpace: ") + name + " is not finite");
}

void CheckSameTime(const StateSpace& a, const StateSpace& b) {
  if (a.sample_time != b.sample_time) {
    throw std::invalid_argument("StateSpace: systems with different sample times");
  }
}

}  // namespace

StateSpace::StateSpace(Eigen::MatrixXd a, Eigen::MatrixXd b, Eigen::MatrixXd c,
                       Eigen::MatrixXd d, double ts)
    : A(std::move(a)), B(std::move(b)), C(std::move(c)), D(std::move(d)), sample_time(ts) {
  const auto n = A.rows();
  if (A.cols() != n) throw std::invalid_argument("StateSpace: A is not square");
  if (B.rows() != n) throw std::invalid_argument("StateSpace: B has " + std::to_string(B.rows()) + " rows, A has " + std::to_string(n));
  if (C.cols() != n) throw std::invalid_argument("StateSpace: C has " + std::to_string(C.cols()) + " columns, A has " + std::to_string(n));
  if (D.rows() != C.rows() || D.cols() != B.cols()) {
    throw std::invalid_argument("StateSpace: D must be outputs x inputs");
  }
  if (!(ts >= 0.0) || !std::isfinite(ts)) throw std::invalid_argument("StateSpace: sample time must be >= 0");
  CheckFinite(A, "A");
  CheckFinite(B, "B");
  CheckFinite(C, "C");
  CheckFinite(D, "D");
}

StateSpace StateSpace::Gain(const Eigen::MatrixXd& d, double ts) {
  return StateSpace(Eigen::MatrixXd(0, 0), Eigen::MatrixXd(0, d.cols()),
                    Eigen::MatrixXd(d.rows(), 0), d, ts);
}

StateSpace Series(const StateSpace& g1, const StateSpace& g2) {
  CheckSameTime(g1, g2);
  if (g2.inputs() != g1.outputs()) throw std::invalid_argument("Series: g2 inputs != g1 outputs");
  const int n1 = g1.states(), n2 = g2.states();
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n1 + n2, n1 + n2);
  a.topLeftCorner(n1, n1) = g1.A;
  a.bottomLeftCorner(n2, n1) = g2.B * g1.C;
  a.bottomRightCorner(n2, n2) = g2.A;
  Eigen::MatrixXd b(n1 + n2, g1.inputs());
  b << g1.B, g2.B * g1.D;
  Eigen::MatrixXd c(g2.outputs(), n1 + n2);
  c << g2.D * g1.C, g2.C;
  return StateSpace(a, b, c, g2.D * g1.D, g1.sample_time);
}

StateSpace Parallel(const StateSpace& g1, const StateSpace& g2) {
  CheckSameTime(g1, g2);
  if (g1.inputs() != g2.inputs() || g1.outputs() != g2.outputs()) {
    throw std::invalid_argument("Parallel: systems of different shapes");
  }
  const int n1 = g1.states(), n2 = g2.states();
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n1 + n2, n1 + n2);
  a.topLeftCorner(n1, n1) = g1.A;
  a.bottomRightCorner(n2, n2) = g2.A;
  Eigen::MatrixXd b(n1 + n2, g1.inputs());
  b << g1.B, g2.B;
  Eigen::MatrixXd c(g1.outputs(), n1 + n2);
  c << g1.C, g2.C;
  return StateSpace(a, b, c, g1.D + g2.D, g1.sample_time);
}

StateSpace Scale(const StateSpace& g, double k) {
  return StateSpace(g.A, g.B, k * g.C, k * g.D, g.sample_time);
}

StateSpace Difference(const StateSpace& g1, const StateSpace& g2) {
  return Parallel(g1, Scale(g2, -1.0));
}

StateSpace Feedback(const StateSpace& g, const StateSpace& h, int sign) {
  CheckSameTime(g, h);
  if (h.inputs() != g.outputs() || h.outputs() != g.inputs()) {
    throw std::invalid_argument("Feedback: h must map g's outputs to g's inputs");
  }
  if (sign != 1 && sign != -1) throw std::invalid_argument("Feedback: sign must be +1 or -1");
  const double s = sign;
  // u = r + s (Ch xh + Dh y), y = Cg xg + Dg u  =>  (I - s Dg Dh) y = Cg xg + s Dg Ch xh + Dg r.
  const int m = g.outputs();
  const Eigen::MatrixXd e = Eigen::MatrixXd::Identity(m, m) - s * g.D * h.D;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(e);
  if (!lu.isInvertible()) throw std::invalid_argument("Feedback: algebraic loop I - sign Dg Dh is singular");
  const Eigen::MatrixXd ei = lu.inverse();
  const int ng = g.states(), nh = h.states();
  // y = Y1 xg + Y2 xh + Y3 r
  const Eigen::MatrixXd y1 = ei * g.C, y2 = ei * (s * g.D * h.C), y3 = ei * g.D;
  // u = s Dh y + s Ch xh + r
  const Eigen::MatrixXd u1 = s * h.D * y1;
  const Eigen::MatrixXd u2 = s * h.D * y2 + s * h.C;
  const Eigen::MatrixXd u3 = s * h.D * y3 + Eigen::MatrixXd::Identity(g.inputs(), g.inputs());
  Eigen::MatrixXd a(ng + nh, ng + nh);
  a.topLeftCorner(ng, ng) = g.A + g.B * u1;
  a.topRightCorner(ng, nh) = g.B * u2;
  a.bottomLeftCorner(nh, ng) = h.B * y1;
  a.bottomRightCorner(nh, nh) = h.A + h.B * y2;
  Eigen::MatrixXd b(ng + nh, g.inputs());
  b << g.B * u3, h.B * y3;
  Eigen::MatrixXd c(m, ng + nh);
  c << y1, y2;
  return StateSpace(a, b, c, y3, g.sample_time);
}

Eigen::VectorXcd Eigenvalues(const Eigen::MatrixXd& a_in) {
  const int n = static_cast<int>(a_in.rows());
  if (n == 0) return Eigen::VectorXcd(0);
  // LAPACK's xerbla would end the process on NaN input.
  if (!a_in.allFinite()) throw std::invalid_argument("Eigenvalues: non-finite matrix entry");
  Eigen::MatrixXd a = a_in;
  Eigen::VectorXd wr(n), wi(n);
  int lwork = -1, info = 0, one = 1;
  double query = 0, dummy = 0;
  dgeev_("N", "N", &n, a.data(), &n, wr.data(), wi.data(), &dummy, &one, &dummy, &one, &query,
         &lwork, &info, 1, 1);
  lwork = static_cast<int>(query);
  std::vector<double> work(std::max(1, lwork));
  dgeev_("N", "N", &n, a.data(), &n, wr.data(), wi.data(), &dummy, &one, &dummy, &one,
         work.data(), &lwork, &info, 1, 1);
  if (info != 0) throw std::runtime_error("Eigenvalues: dgeev failed, info " + std::to_string(info));
  Eigen::VectorXcd ev(n);
  for (int i = 0; i < n; ++i) ev[i] = {wr[i], wi[i]};
  return ev;
}

Eigen::VectorXcd Poles(const StateSpace& g) { return Eigenvalues(g.A); }

std::vector<int> DiagonalBlockStarts(const Eigen::MatrixXd& a) {
  const int n = static_cast<int>(a.rows());
  if (a.cols() != n) throw std::invalid_argument("DiagonalBlockStarts: A is not square");
  // reach[k]: the largest index coupled to k (a nonzero a(k, j) or a(j, k)).
  std::vector<int> reach(n);
  for (int k = 0; k < n; ++k) reach[k] = k;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      if (a(i, j) != 0.0) {
        reach[i] = std::max(reach[i], j);
        reach[j] = std::max(reach[j], i);
      }
    }
  }
  // A block ends at k when nothing before k + 1 reaches past k.
  std::vector<int> start;
  int end = -1;
  for (int k = 0; k < n; ++k) {
    if (k > end) start.push_back(k);
    end = std::max(end, reach[k]);
  }
  start.push_back(n);
  return start;
}

Eigen::VectorXcd BlockEigenvalues(const Eigen::MatrixXd& a) {
  const std::vector<int> start = DiagonalBlockStarts(a);
  if (start.size() <= 2) return Eigenvalues(a);
  Eigen::VectorXcd ev(a.rows());
  for (size_t b = 0; b + 1 < start.size(); ++b) {
    const int s = start[b], nb = start[b + 1] - s;
    ev.segment(s, nb) = Eigenvalues(a.block(s, s, nb, nb));
  }
  return ev;
}

bool IsStable(const StateSpace& g) {
  const Eigen::VectorXcd p = Poles(g);
  for (const auto& z : p) {
    if (g.discrete() ? !(std::abs(z) < 1.0) : !(z.real() < 0.0)) return false;
  }
  return true;
}

Eigen::MatrixXcd Evaluate(const StateSpace& g, std::complex<double> s) {
  const int n = g.states();
  if (n == 0) return g.D.cast<std::complex<double>>();
  const Eigen::MatrixXcd m = s * Eigen::MatrixXcd::Identity(n, n) - g.A.cast<std::complex<double>>();
  return g.C.cast<std::complex<double>>() * m.partialPivLu().solve(g.B.cast<std::complex<double>>()) +
         g.D.cast<std::complex<double>>();
}

FrequencyResponse::FrequencyResponse(const StateSpace& g) : d_(g.D), ts_(g.sample_time) {
  if (g.states() == 0) {
    h_.resize(0, 0);
    b_.resize(0, g.inputs());
    c_.resize(g.outputs(), 0);
    return;
  }
  const std::vector<int> start = DiagonalBlockStarts(g.A);
  if (start.size() > 2) {
    // Block by block: H and Q block diagonal too.
    blocks_ = start;
    const int n = g.states();
    h_ = Eigen::MatrixXd::Zero(n, n);
    b_.resize(n, g.inputs());
    c_.resize(g.outputs(), n);
    for (size_t k = 0; k + 1 < start.size(); ++k) {
      const int s = start[k], nb = start[k + 1] - s;
      if (nb <= 2) {  // already Hessenberg
        h_.block(s, s, nb, nb) = g.A.block(s, s, nb, nb);
        b_.middleRows(s, nb) = g.B.middleRows(s, nb);
        c_.middleCols(s, nb) = g.C.middleCols(s, nb);
        continue;
      }
      Eigen::HessenbergDecomposition<Eigen::MatrixXd> hd(g.A.block(s, s, nb, nb));
      h_.block(s, s, nb, nb) = hd.matrixH();
      const Eigen::MatrixXd q = hd.matrixQ();
      b_.middleRows(s, nb) = q.transpose() * g.B.middleRows(s, nb);
      c_.middleCols(s, nb) = g.C.middleCols(s, nb) * q;
    }
    return;
  }
  Eigen::HessenbergDecomposition<Eigen::MatrixXd> hd(g.A);
  h_ = hd.matrixH();
  const Eigen::MatrixXd q = hd.matrixQ();
  b_ = q.transpose() * g.B;
  c_ = g.C * q;
}

Eigen::MatrixXcd FrequencyResponse::At(std::complex<double> s) const {
  using C = std::complex<double>;
  const int n = static_cast<int>(h_.rows());
  if (n == 0) return d_.cast<C>();
  if (!blocks_.empty()) {
    // G = D + sum_b C_b (s I - H_b)^-1 B_b, each block solved as below.
    Eigen::MatrixXcd g = d_.cast<C>();
    for (size_t k = 0; k + 1 < blocks_.size(); ++k) {
      const int s0 = blocks_[k], nb = blocks_[k + 1] - s0;
      Eigen::MatrixXcd m = -h_.block(s0, s0, nb, nb).cast<C>();
      m.diagonal().array() += s;
      Eigen::MatrixXcd x = b_.middleRows(s0, nb).cast<C>();
      for (int i = 0; i + 1 < nb; ++i) {
        if (std::abs(m(i + 1, i)) > std::abs(m(i, i))) {
          m.row(i).tail(nb - i).swap(m.row(i + 1).tail(nb - i));
          x.row(i).swap(x.row(i + 1));
        }
        if (m(i + 1, i) == C(0.0)) continue;
        const C f = m(i + 1, i) / m(i, i);
        m.row(i + 1).tail(nb - i - 1) -= f * m.row(i).tail(nb - i - 1);
        m(i + 1, i) = 0.0;
        x.row(i + 1) -= f * x.row(i);
      }
      for (int i = nb - 1; i >= 0; --i) {
        if (i + 1 < nb) x.row(i) -= m.row(i).tail(nb - i - 1) * x.bottomRows(nb - i - 1);
        x.row(i) /= m(i, i);
      }
      g.noalias() += c_.middleCols(s0, nb).cast<C>() * x;
    }
    return g;
  }
  // Gaussian elimination with partial pivoting on the upper Hessenberg matrix
  // s I - H: only the subdiagonal entry of each column needs elimination.
  Eigen::MatrixXcd m = -h_.cast<C>();
  m.diagonal().array() += s;
  Eigen::MatrixXcd x = b_.cast<C>();
  for (int k = 0; k + 1 < n; ++k) {
    if (std::abs(m(k + 1, k)) > std::abs(m(k, k))) {
      m.row(k).tail(n - k).swap(m.row(k + 1).tail(n - k));
      x.row(k).swap(x.row(k + 1));
    }
    if (m(k + 1, k) == C(0.0)) continue;
    const C f = m(k + 1, k) / m(k, k);
    m.row(k + 1).tail(n - k - 1) -= f * m.row(k).tail(n - k - 1);
    m(k + 1, k) = 0.0;
    x.row(k + 1) -= f * x.row(k);
  }
  // Back substitution (upper triangular now).
  for (int k = n - 1; k >= 0; --k) {
    if (k + 1 < n) x.row(k) -= m.row(k).tail(n - k - 1) * x.bottomRows(n - k - 1);
    x.row(k) /= m(k, k);
  }
  return c_.cast<C>() * x + d_.cast<C>();
}

Eigen::MatrixXcd FrequencyResponse::AtFrequency(double w) const {
  const std::complex<double> s =
      ts_ > 0.0 ? std::exp(std::complex<double>(0.0, w * ts_)) : std::complex<double>(0.0, w);
  return At(s);
}

double FrequencyResponse::MaxSingularValue(double w) const {
  const Eigen::MatrixXcd g = AtFrequency(w);
  if (g.size() == 1) return std::abs(g(0, 0));
  return Eigen::JacobiSVD<Eigen::MatrixXcd>(g).singularValues()(0);
}

}  // namespace rtw::control
