#include "rtwin/control/discrete.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <utility>

#include <gtest/gtest.h>

#include "tests/test_support.h"

#include "rtwin/control/balanced_truncation.h"
#include "rtwin/control/lyapunov.h"
#include "tests/control/oracle.h"

namespace rtw::control {
namespace {

using testing::RelErr;

TEST(DiscreteTest, DoubleIntegratorZohAndVanLoan) {
  const double t = 0.01, q = 2.5;
  Eigen::MatrixXd a(2, 2), b(2, 1), g(2, 1), qc(1, 1);
  a << 0, 1, 0, 0;
  b << 0, 1;
  g << 0, 1;
  qc << q;
  const StateSpace d = DiscretizeZoh(StateSpace(a, b, Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Zero(2, 1)), t);
  Eigen::MatrixXd ad(2, 2), bd(2, 1), qd(2, 2);
  ad << 1, t, 0, 1;
  bd << t * t / 2, t;
  qd << t * t * t / 3, t * t / 2, t * t / 2, t;
  qd *= q;
  EXPECT_LT(RelErr(d.A, ad), 1e-15);
  EXPECT_LT(RelErr(d.B, bd), 1e-14);
  EXPECT_DOUBLE_EQ(d.sample_time, t);
  const VanLoanResult v = VanLoanDiscretize(a, g, qc, t);
  EXPECT_LT(RelErr(v.ad, ad), 1e-14);
  EXPECT_LT(RelErr(v.qd, qd), 1e-12);
  EXPECT_LT(std::abs(v.qd(0, 0) - qd(0, 0)) / qd(0, 0), 1e-10);  // the small entry too
}

TEST(DiscreteTest, ZohMatchesPythonControl) {
  const StateSpace g = testing::RandomStable(10, 2, 2, 31);
  const StateSpace d = DiscretizeZoh(g, 0.05);
  nlohmann::json req = testing::SystemJson(g);
  req["op"] = "c2d";
  req["T"] = 0.05;
  const nlohmann::json o = testing::RunOracle(req);
  ASSERT_FALSE(o.is_null());
  EXPECT_LT(RelErr(d.A, testing::FromJson(o["A"])), 1e-10);
  EXPECT_LT(RelErr(d.B, testing::FromJson(o["B"])), 1e-10);
}

TEST(DiscreteTest, BilinearRoundTripAndFrequencyMap) {
  const StateSpace g = testing::RandomStable(9, 2, 3, 57);
  const double t = 0.02, a = 2 / t;
  const StateSpace d = BilinearToDiscrete(g, t);
  EXPECT_TRUE(d.discrete());
  EXPECT_TRUE(IsStable(d));
  const StateSpace back = BilinearToContinuous(d);
  EXPECT_FALSE(back.discrete());
  for (const auto& [x, y] : {std::pair{&back.A, &g.A}, {&back.B, &g.B}, {&back.C, &g.C}, {&back.D, &g.D}}) {
    EXPECT_LT(RelErr(*x, *y), 1e-11);
  }
  // G(j w) = G_d(e^{j theta}) with w = a tan(theta / 2).
  const FrequencyResponse fc(g), fd(d);
  for (double theta : {0.01, 0.3, 1.0, 2.5, 3.1}) {
    const Eigen::MatrixXcd gc = fc.At({0, a * std::tan(theta / 2)});
    const Eigen::MatrixXcd gd = fd.At(std::polar(1.0, theta));
    EXPECT_LT((gc - gd).norm() / gc.norm(), 1e-10) << theta;
  }
}

TEST(DiscreteTest, BilinearKeepsTheHankelSingularValues) {
  // Discrete gramians from the Stein equations against the continuous
  // image's (its own Lyapunov equations): equal, so the HSVs are.
  const StateSpace d = BilinearToDiscrete(testing::RandomStable(12, 3, 2, 58), 0.05);
  const Eigen::MatrixXd p = DiscreteLyapunov(d.A, d.B * d.B.transpose());
  const Eigen::MatrixXd q = DiscreteLyapunov(d.A.transpose(), d.C.transpose() * d.C);
  Eigen::VectorXd hsv_d = (p * q).eigenvalues().real().cwiseMax(0).cwiseSqrt();
  std::sort(hsv_d.data(), hsv_d.data() + hsv_d.size(), std::greater<>());
  const Eigen::VectorXd hsv_c = HankelSingularValues(BilinearToContinuous(d));
  ASSERT_EQ(hsv_c.size(), hsv_d.size());
  for (int i = 0; i < hsv_c.size(); ++i) EXPECT_LT(std::abs(hsv_c(i) - hsv_d(i)), 1e-9 * hsv_d(0)) << i;
}

TEST(DiscreteTest, BilinearMatchesPythonControl) {
  const StateSpace g = testing::RandomStable(8, 2, 2, 59);
  const double t = 0.05;
  const StateSpace d = BilinearToDiscrete(g, t);
  nlohmann::json req = testing::SystemJson(g);
  req["op"] = "c2d";
  req["T"] = t;
  req["method"] = "bilinear";
  const nlohmann::json o = testing::RunOracle(req);
  ASSERT_FALSE(o.is_null());
  // scipy scales B and C differently (B_d = T N B, C_d = C N): A_d, D_d and
  // every Markov parameter C_d A_d^k B_d agree.
  const Eigen::MatrixXd ao = testing::FromJson(o["A"]), bo = testing::FromJson(o["B"]),
                        co = testing::FromJson(o["C"]), dd = testing::FromJson(o["D"]);
  EXPECT_LT(RelErr(d.A, ao), 1e-12);
  EXPECT_LT(RelErr(d.D, dd), 1e-12);
  Eigen::MatrixXd ak = Eigen::MatrixXd::Identity(8, 8);
  for (int k = 0; k < 4; ++k, ak = ak * d.A) EXPECT_LT(RelErr(d.C * ak * d.B, co * ak * bo), 1e-11) << k;
}

TEST(DiscreteTest, BilinearErrors) {
  const StateSpace g = testing::RandomStable(3, 1, 1, 60);
  RTW_EXPECT_THROWS_MESSAGE(BilinearToContinuous(g), std::invalid_argument,
      "BilinearToContinuous: the system is continuous");
  RTW_EXPECT_THROWS_MESSAGE(BilinearToDiscrete(g, 0.0), std::invalid_argument,
      "BilinearToDiscrete: sample time must be > 0");
  RTW_EXPECT_THROWS_MESSAGE(BilinearToDiscrete(BilinearToDiscrete(g, 0.1), 0.1), std::invalid_argument,
      "BilinearToDiscrete: the system is already discrete");
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(1, 1);
  a(0, 0) = -1;  // a pole at z = -1 has no continuous image
  RTW_EXPECT_THROWS_MESSAGE(BilinearToContinuous(StateSpace(a, Eigen::MatrixXd::Ones(1, 1), Eigen::MatrixXd::Ones(1, 1),
                                               Eigen::MatrixXd::Zero(1, 1), 0.1)), std::invalid_argument,
      "BilinearToContinuous: A_d has an eigenvalue at -1 \\(no continuous image\\)");
}

TEST(DiscreteTest, ScalarDareAnalytic) {
  for (double a : {0.5, 1.0, 1.7}) {
    const double b = 0.8, q = 2.0, r = 0.3;
    const double c1 = r - a * a * r - q * b * b;
    const double x = (-c1 + std::sqrt(c1 * c1 + 4 * b * b * q * r)) / (2 * b * b);
    const Eigen::MatrixXd X = SolveDare(Eigen::MatrixXd::Constant(1, 1, a), Eigen::MatrixXd::Constant(1, 1, b),
                                        Eigen::MatrixXd::Constant(1, 1, q), Eigen::MatrixXd::Constant(1, 1, r));
    EXPECT_LT(RelErr(X(0, 0), x), 1e-12) << a;
  }
}

TEST(DiscreteTest, DareMatchesSlycotAndKalmanConventions) {
  StateSpace g = testing::RandomStable(12, 3, 2, 41);
  const StateSpace d = DiscretizeZoh(g, 0.1);
  const Eigen::MatrixXd q = d.C.transpose() * d.C + 0.1 * Eigen::MatrixXd::Identity(12, 12);
  const Eigen::MatrixXd r = Eigen::MatrixXd::Identity(3, 3) * 0.5;
  const Eigen::MatrixXd x = SolveDare(d.A, d.B, q, r);
  nlohmann::json req = {{"op", "dare"}, {"A", testing::ToJson(d.A)}, {"B", testing::ToJson(d.B)},
                        {"Q", testing::ToJson(q)}, {"R", testing::ToJson(r)}};
  const nlohmann::json o = testing::RunOracle(req);
  ASSERT_FALSE(o.is_null());
  EXPECT_LT(RelErr(x, testing::FromJson(o["X"])), 1e-8);
  // Kalman: P = A P+ A' + Q, P+ = P - K C P, K = P C'(C P C' + R)^-1.
  const Eigen::MatrixXd c = d.C;  // 2 outputs
  const Eigen::MatrixXd rk = 0.01 * Eigen::MatrixXd::Identity(2, 2);
  const KalmanResult k = SteadyKalman(d.A, c, q, rk);
  EXPECT_LT(RelErr(d.A * k.p_post * d.A.transpose() + q, k.p_prior), 1e-10);
  EXPECT_LT(RelErr(k.gain, k.p_prior * c.transpose() * (c * k.p_prior * c.transpose() + rk).inverse()), 1e-10);
  EXPECT_LT(RelErr(k.p_post, k.p_prior - k.gain * c * k.p_prior), 1e-10);
  EXPECT_LT(k.p_post.trace(), k.p_prior.trace());
}

TEST(DiscreteTest, DareErrors) {
  Eigen::MatrixXd a(1, 1), b(1, 1), q(1, 1), r(1, 1);
  a << 2.0;
  b << 0.0;  // unstabilisable
  q << 1.0;
  r << 1.0;
  RTW_EXPECT_THROWS_MESSAGE(SolveDare(a, b, q, r), std::runtime_error,
      "SolveDare: the doubling iteration did not converge \\(is \\(A, B\\) stabilisable and \\(A, Q\\) detectable\\?\\)");
  r << -1.0;
  RTW_EXPECT_THROWS_MESSAGE(SolveDare(a, b, q, r), std::invalid_argument,
      "SolveDare: R is not positive definite");
}

}  // namespace
}  // namespace rtw::control
