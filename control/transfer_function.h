// SISO rational transfer functions G(s) = num(s) / den(s) (rtw::control).
//
// Polynomials are stored with ASCENDING powers: coefficient i multiplies s^i
// (the JSON model files and python-control use descending powers; see
// FromDescending). Continuous time only.
#ifndef RTW_CONTROL_TRANSFER_FUNCTION_H_
#define RTW_CONTROL_TRANSFER_FUNCTION_H_

#include <complex>
#include <vector>

#include <Eigen/Dense>

#include "rtwin/control/state_space.h"

namespace rtw::control {

// A real polynomial, ascending coefficients, trailing zeros trimmed.
class Polynomial {
 public:
  Polynomial() : c_(1, 0.0) {}
  explicit Polynomial(std::vector<double> ascending);
  static Polynomial FromDescending(std::vector<double> descending);
  static Polynomial Constant(double c) { return Polynomial({c}); }
  // s + a  ->  {a, 1}
  static Polynomial Linear(double c0, double c1) { return Polynomial({c0, c1}); }

  int degree() const { return static_cast<int>(c_.size()) - 1; }
  const std::vector<double>& coefficients() const { return c_; }
  double operator[](int i) const { return i < static_cast<int>(c_.size()) ? c_[i] : 0.0; }
  bool IsZero() const { return c_.size() == 1 && c_[0] == 0.0; }
  std::complex<double> operator()(std::complex<double> s) const;
  // Roots (eigenvalues of the companion matrix, LAPACK).
  Eigen::VectorXcd Roots() const;

  friend Polynomial operator+(const Polynomial& a, const Polynomial& b);
  friend Polynomial operator-(const Polynomial& a, const Polynomial& b);
  friend Polynomial operator*(const Polynomial& a, const Polynomial& b);
  friend Polynomial operator*(double k, const Polynomial& a);

 private:
  void Trim();
  std::vector<double> c_;
};

Polynomial Pow(const Polynomial& p, int k);

class TransferFunction {
 public:
  TransferFunction() : num_(Polynomial::Constant(0.0)), den_(Polynomial::Constant(1.0)) {}
  // Throws std::invalid_argument for a zero denominator or non-finite coefficients.
  TransferFunction(Polynomial num, Polynomial den);
  static TransferFunction Constant(double k) {
    return TransferFunction(Polynomial::Constant(k), Polynomial::Constant(1.0));
  }

  const Polynomial& num() const { return num_; }
  const Polynomial& den() const { return den_; }
  bool IsProper() const { return num_.degree() <= den_.degree(); }
  bool IsStrictlyProper() const { return num_.IsZero() || num_.degree() < den_.degree(); }

  std::complex<double> operator()(std::complex<double> s) const { return num_(s) / den_(s); }
  Eigen::VectorXcd Poles() const { return den_.Roots(); }
  Eigen::VectorXcd Zeros() const { return num_.Roots(); }
  // All poles in the open left half-plane.
  bool IsStable() const;

  // A minimal-order (no cancellation is attempted) real realization in
  // observer canonical form with a frequency scaling that keeps the companion
  // entries near 1: A = w0 * companion(normalised den). Throws for improper G.
  StateSpace ToStateSpace() const;

  friend TransferFunction operator+(const TransferFunction& a, const TransferFunction& b);
  friend TransferFunction operator-(const TransferFunction& a, const TransferFunction& b);
  friend TransferFunction operator*(const TransferFunction& a, const TransferFunction& b);
  friend TransferFunction operator/(const TransferFunction& a, const TransferFunction& b);
  friend TransferFunction operator*(double k, const TransferFunction& a);

 private:
  Polynomial num_, den_;
};

// g / (1 - sign * g * h): the closed loop of g with h in the feedback path.
TransferFunction Feedback(const TransferFunction& g, const TransferFunction& h, int sign = -1);

}  // namespace rtw::control

#endif  // RTW_CONTROL_TRANSFER_FUNCTION_H_
