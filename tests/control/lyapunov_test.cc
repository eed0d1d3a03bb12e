#include "control/lyapunov.h"

#include <gtest/gtest.h>

#include "tests/control/oracle.h"

namespace rtw::control {
namespace {

using testing::RelErr;

TEST(LyapunovTest, ContinuousResidualAndOracle) {
  const StateSpace g = testing::RandomStable(30, 3, 1, 11);
  const Eigen::MatrixXd q = g.B * g.B.transpose();
  const Eigen::MatrixXd x = ContinuousLyapunov(g.A, q);
  EXPECT_LT((g.A * x + x * g.A.transpose() + q).norm(), 1e-11 * q.norm() * (1 + x.norm()));
  nlohmann::json req = {{"op", "lyap"}, {"A", testing::ToJson(g.A)}, {"Q", testing::ToJson(q)}};
  const nlohmann::json o = testing::RunOracle(req);
  ASSERT_FALSE(o.is_null());
  EXPECT_LT(RelErr(x, testing::FromJson(o["X"])), 1e-8);
}

TEST(LyapunovTest, DiscreteResidualAndOracle) {
  StateSpace g = testing::RandomStable(25, 2, 1, 12);
  const Eigen::MatrixXd a = g.A / (1.05 * Eigenvalues(g.A).cwiseAbs().maxCoeff());
  const Eigen::MatrixXd q = g.B * g.B.transpose() + Eigen::MatrixXd::Identity(25, 25);
  const Eigen::MatrixXd x = DiscreteLyapunov(a, q);
  EXPECT_LT((a * x * a.transpose() - x + q).norm(), 1e-10 * x.norm());
  nlohmann::json req = {{"op", "dlyap"}, {"A", testing::ToJson(a)}, {"Q", testing::ToJson(q)}};
  const nlohmann::json o = testing::RunOracle(req);
  ASSERT_FALSE(o.is_null());
  EXPECT_LT(RelErr(x, testing::FromJson(o["X"])), 1e-8);
}

TEST(LyapunovTest, ScalarAndErrors) {
  Eigen::MatrixXd a(1, 1), q(1, 1);
  a << -2.0;
  q << 3.0;
  EXPECT_NEAR(ContinuousLyapunov(a, q)(0, 0), 0.75, 1e-15);
  a << 0.5;
  EXPECT_NEAR(DiscreteLyapunov(a, q)(0, 0), 4.0, 1e-14);
  a << 1.0;
  EXPECT_THROW(DiscreteLyapunov(a, q), std::runtime_error);
  EXPECT_THROW(ContinuousLyapunov(Eigen::MatrixXd::Zero(2, 3), q), std::invalid_argument);
}

}  // namespace
}  // namespace rtw::control
