#include "rtwin/control/transfer_function.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace rtw::control {

Polynomial::Polynomial(std::vector<double> ascending) : c_(std::move(ascending)) {
  if (c_.empty()) c_.push_back(0.0);
  for (double v : c_) {
    if (!std::isfinite(v)) throw std::invalid_argument("Polynomial: coefficient is not finite");
  }
  Trim();
}

Polynomial Polynomial::FromDescending(std::vector<double> descending) {
  std::reverse(descending.begin(), descending.end());
  return Polynomial(std::move(descending));
}

void Polynomial::Trim() {
  while (c_.size() > 1 && c_.back() == 0.0) c_.pop_back();
}

std::complex<double> Polynomial::operator()(std::complex<double> s) const {
  std::complex<double> v = 0.0;
  for (auto it = c_.rbegin(); it != c_.rend(); ++it) v = v * s + *it;
  return v;
}

Eigen::VectorXcd Polynomial::Roots() const {
  const int n = degree();
  if (n <= 0) return Eigen::VectorXcd(0);
  Eigen::MatrixXd comp = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i) comp(0, i) = -c_[n - 1 - i] / c_[n];
  for (int i = 1; i < n; ++i) comp(i, i - 1) = 1.0;
  return Eigenvalues(comp);
}

Polynomial operator+(const Polynomial& a, const Polynomial& b) {
  std::vector<double> c(std::max(a.c_.size(), b.c_.size()), 0.0);
  for (size_t i = 0; i < c.size(); ++i) c[i] = a[static_cast<int>(i)] + b[static_cast<int>(i)];
  return Polynomial(std::move(c));
}

Polynomial operator-(const Polynomial& a, const Polynomial& b) { return a + (-1.0) * b; }

Polynomial operator*(const Polynomial& a, const Polynomial& b) {
  std::vector<double> c(a.c_.size() + b.c_.size() - 1, 0.0);
  for (size_t i = 0; i < a.c_.size(); ++i) {
    for (size_t j = 0; j < b.c_.size(); ++j) c[i + j] += a.c_[i] * b.c_[j];
  }
  return Polynomial(std::move(c));
}

Polynomial operator*(double k, const Polynomial& a) {
  std::vector<double> c = a.c_;
  for (double& v : c) v *= k;
  return Polynomial(std::move(c));
}

Polynomial Pow(const Polynomial& p, int k) {
  Polynomial r = Polynomial::Constant(1.0);
  for (int i = 0; i < k; ++i) r = r * p;
  return r;
}

TransferFunction::TransferFunction(Polynomial num, Polynomial den)
    : num_(std::move(num)), den_(std::move(den)) {
  if (den_.IsZero()) throw std::invalid_argument("TransferFunction: zero denominator");
}

bool TransferFunction::IsStable() const {
  const Eigen::VectorXcd p = Poles();
  for (const auto& z : p) {
    if (!(z.real() < 0.0)) return false;
  }
  return true;
}

StateSpace TransferFunction::ToStateSpace() const {
  if (!IsProper()) throw std::invalid_argument("TransferFunction::ToStateSpace: improper transfer function");
  const int n = den_.degree();
  const double an = den_[n];
  if (n == 0) return StateSpace::Gain(Eigen::MatrixXd::Constant(1, 1, num_[0] / an));
  // Frequency scale: the geometric mean of the root magnitudes (|a0/an|^(1/n)).
  double w0 = std::pow(std::abs(den_[0] / an), 1.0 / n);
  if (!(w0 > 0.0) || !std::isfinite(w0)) w0 = 1.0;
  // G(s) = Gt(s / w0) with Gt's coefficients a~_i = a_i w0^i / (an w0^n).
  std::vector<double> a(n + 1), b(n + 1);
  for (int i = 0; i <= n; ++i) {
    const double sc = std::pow(w0, i - n) / an;
    a[i] = den_[i] * sc;
    b[i] = num_[i] * sc;
  }
  // Observer canonical form of Gt (monic den): d = b_n; then strictly proper part.
  const double d = b[n];
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  Eigen::MatrixXd B(n, 1), C = Eigen::MatrixXd::Zero(1, n), D(1, 1);
  for (int i = 0; i < n; ++i) {
    A(i, 0) = -a[n - 1 - i];
    if (i + 1 < n) A(i, i + 1) = 1.0;
    B(i, 0) = b[n - 1 - i] - d * a[n - 1 - i];
  }
  C(0, 0) = 1.0;
  D(0, 0) = d;
  // Gt realised with (A, B, C, D); G(s) = Gt(s/w0) = realisation (w0 A, w0 B, C, D).
  return StateSpace(w0 * A, w0 * B, C, D);
}

TransferFunction operator+(const TransferFunction& a, const TransferFunction& b) {
  return TransferFunction(a.num_ * b.den_ + b.num_ * a.den_, a.den_ * b.den_);
}
TransferFunction operator-(const TransferFunction& a, const TransferFunction& b) {
  return TransferFunction(a.num_ * b.den_ - b.num_ * a.den_, a.den_ * b.den_);
}
TransferFunction operator*(const TransferFunction& a, const TransferFunction& b) {
  return TransferFunction(a.num_ * b.num_, a.den_ * b.den_);
}
TransferFunction operator/(const TransferFunction& a, const TransferFunction& b) {
  if (b.num_.IsZero()) throw std::invalid_argument("TransferFunction: division by zero");
  return TransferFunction(a.num_ * b.den_, a.den_ * b.num_);
}
TransferFunction operator*(double k, const TransferFunction& a) {
  return TransferFunction(k * a.num_, a.den_);
}

TransferFunction Feedback(const TransferFunction& g, const TransferFunction& h, int sign) {
  if (sign != 1 && sign != -1) throw std::invalid_argument("Feedback: sign must be +1 or -1");
  // g / (1 - s g h) = ng dh / (dg dh - s ng nh)
  return TransferFunction(g.num() * h.den(),
                          g.den() * h.den() - static_cast<double>(sign) * (g.num() * h.num()));
}

}  // namespace rtw::control
