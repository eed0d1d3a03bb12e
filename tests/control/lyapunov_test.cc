#include "rtwin/control/lyapunov.h"

#include <gtest/gtest.h>

#include "tests/test_support.h"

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

TEST(LyapunovTest, SchurFormBothSidesAndBlockDiagonalPath) {
  const StateSpace g = testing::RandomStable(24, 2, 2, 31);
  Eigen::MatrixXd t, u;
  RealSchur(g.A, &t, &u);
  const Eigen::MatrixXd q = u.transpose() * g.B * g.B.transpose() * u;
  // op(T) X + X op(T)' + Q = 0 for both op (dtrsyl3 path).
  const Eigen::MatrixXd x = SchurLyapunov(t, q, false), y = SchurLyapunov(t, q, true);
  EXPECT_LT((t * x + x * t.transpose() + q).norm(), 1e-11 * q.norm() * (1 + x.norm()));
  EXPECT_LT((t.transpose() * y + y * t + q).norm(), 1e-11 * q.norm() * (1 + y.norm()));
  EXPECT_LT(RelErr(u * x * u.transpose(), ContinuousLyapunov(g.A, g.B * g.B.transpose())), 1e-9);
  // A block-diagonal T (standard 2x2 blocks from RealSchur2x2 and 1x1
  // blocks) takes the decoupled path; it must agree with the general one.
  Eigen::MatrixXd bd = Eigen::MatrixXd::Zero(7, 7);
  Eigen::Matrix2d blk, tb, qb;
  blk << 0, 1, -40, -0.3;  // complex pair
  RealSchur2x2(blk, &tb, &qb);
  EXPECT_LT((qb * tb * qb.transpose() - blk).norm(), 1e-13 * blk.norm());
  EXPECT_DOUBLE_EQ(tb(0, 0), tb(1, 1));
  EXPECT_LT(tb(0, 1) * tb(1, 0), 0.0);
  bd.block<2, 2>(0, 0) = tb;
  bd(2, 2) = -1.5;
  blk << 0, 1, -2, -5;  // real eigenvalues: triangular
  RealSchur2x2(blk, &tb, &qb);
  EXPECT_EQ(tb(1, 0), 0.0);
  bd.block<2, 2>(3, 3) = tb;
  blk << -1, 3, -2, -1;
  RealSchur2x2(blk, &tb, &qb);
  bd.block<2, 2>(5, 5) = tb;
  Eigen::MatrixXd qq = Eigen::MatrixXd::Random(7, 3);
  qq = qq * qq.transpose();
  for (bool tr : {false, true}) {
    const Eigen::MatrixXd xb = SchurLyapunov(bd, qq, tr);
    const Eigen::MatrixXd op = tr ? Eigen::MatrixXd(bd.transpose()) : bd;
    EXPECT_LT((op * xb + xb * op.transpose() + qq).norm(), 1e-12 * qq.norm() * (1 + xb.norm())) << tr;
    EXPECT_LT(RelErr(xb, ContinuousLyapunov(op, qq)), 1e-11) << tr;
  }
}

TEST(LyapunovTest, ScalarAndErrors) {
  Eigen::MatrixXd a(1, 1), q(1, 1);
  a << -2.0;
  q << 3.0;
  EXPECT_NEAR(ContinuousLyapunov(a, q)(0, 0), 0.75, 1e-15);
  a << 0.5;
  EXPECT_NEAR(DiscreteLyapunov(a, q)(0, 0), 4.0, 1e-14);
  a << 1.0;
  RTW_EXPECT_THROWS_MESSAGE(DiscreteLyapunov(a, q), std::runtime_error,
      "DiscreteLyapunov: lambda_i lambda_j = 1 \\(no unique solution\\)");
  RTW_EXPECT_THROWS_MESSAGE(ContinuousLyapunov(Eigen::MatrixXd::Zero(2, 3), q), std::invalid_argument,
      "ContinuousLyapunov: A and Q must be square and of one size");
}

}  // namespace
}  // namespace rtw::control
