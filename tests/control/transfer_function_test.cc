#include "rtwin/control/transfer_function.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "tests/test_support.h"

namespace rtw::control {
namespace {

using C = std::complex<double>;

TEST(TransferFunctionTest, PolynomialArithmeticAndRoots) {
  const Polynomial p = Polynomial::FromDescending({1, -3, 2});  // (s-1)(s-2)
  EXPECT_EQ(p.degree(), 2);
  EXPECT_DOUBLE_EQ(p[0], 2.0);
  const Polynomial q = p * Polynomial::Linear(3, 1);
  EXPECT_EQ(q.degree(), 3);
  EXPECT_NEAR(std::abs(q(C(-3, 0))), 0.0, 1e-12);
  Eigen::VectorXcd r = p.Roots();
  std::vector<double> re = {r[0].real(), r[1].real()};
  std::sort(re.begin(), re.end());
  EXPECT_NEAR(re[0], 1.0, 1e-12);
  EXPECT_NEAR(re[1], 2.0, 1e-12);
  EXPECT_EQ((p - p).degree(), 0);
  EXPECT_TRUE((p - p).IsZero());
  RTW_EXPECT_THROWS_MESSAGE(Polynomial({1.0, std::nan("")}), std::invalid_argument,
      "Polynomial: coefficient is not finite");
}

TEST(TransferFunctionTest, ProperRealisationMatchesAtManyFrequencies) {
  // Widely spread roots: the frequency scaling keeps the realisation accurate.
  const TransferFunction g(
      Polynomial::FromDescending({3e-4, 2.0, 50.0, 1e3}),
      Polynomial::FromDescending({1e-6, 1e-3, 0.5, 20.0, 100.0}));
  const StateSpace s = g.ToStateSpace();
  EXPECT_EQ(s.states(), 4);
  for (double w : {0.0, 1.0, 30.0, 1e3, 1e5}) {
    const C v = Evaluate(s, C(0, w))(0, 0);
    EXPECT_LT(std::abs(v - g(C(0, w))), 1e-11 * std::abs(g(C(0, w)))) << w;
  }
  const TransferFunction biproper(Polynomial::FromDescending({2, 3}), Polynomial::FromDescending({1, 5}));
  EXPECT_NEAR(biproper.ToStateSpace().D(0, 0), 2.0, 1e-15);
  const TransferFunction improper(Polynomial::FromDescending({1, 0, 0}), Polynomial::FromDescending({1, 1}));
  EXPECT_FALSE(improper.IsProper());
  RTW_EXPECT_THROWS_MESSAGE(improper.ToStateSpace(), std::invalid_argument,
      "TransferFunction::ToStateSpace: improper transfer function");
  RTW_EXPECT_THROWS_MESSAGE(TransferFunction(Polynomial::Constant(1), Polynomial::Constant(0)), std::invalid_argument,
      "TransferFunction: zero denominator");
}

TEST(TransferFunctionTest, AlgebraPolesZerosFeedback) {
  const TransferFunction g(Polynomial::Linear(1, 1), Polynomial::FromDescending({1, 0, 4}));
  const TransferFunction h = TransferFunction::Constant(2.0);
  const TransferFunction cl = Feedback(g, h);  // (s+1) / (s^2 + 2 s + 6)
  EXPECT_NEAR(cl.den()[1], 2.0, 1e-15);
  EXPECT_NEAR(cl.den()[0], 6.0, 1e-15);
  EXPECT_TRUE(cl.IsStable());
  EXPECT_FALSE(g.IsStable());
  EXPECT_NEAR(g.Zeros()[0].real(), -1.0, 1e-14);
  const C s(0.2, 1.3);
  EXPECT_LT(std::abs((g * h)(s) - 2.0 * g(s)), 1e-14);
  EXPECT_LT(std::abs((g / g)(s) - 1.0), 1e-14);
  EXPECT_LT(std::abs((g - g)(s)), 1e-14);
}

}  // namespace
}  // namespace rtw::control
