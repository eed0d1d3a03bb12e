#include "control/discrete.h"

#include <cmath>

#include <gtest/gtest.h>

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
  EXPECT_THROW(SolveDare(a, b, q, r), std::runtime_error);
  r << -1.0;
  EXPECT_THROW(SolveDare(a, b, q, r), std::invalid_argument);
}

}  // namespace
}  // namespace rtw::control
