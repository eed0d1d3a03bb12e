#include "rtwin/control/balanced_truncation.h"

#include <random>

#include <gtest/gtest.h>

#include "tests/test_support.h"

#include "rtwin/control/lyapunov.h"

#include "rtwin/control/norms.h"
#include "rtwin/control/transfer_function.h"
#include "tests/control/oracle.h"

namespace rtw::control {
namespace {

using testing::RelErr;

TEST(BalancedTruncationTest, FirstOrderHankelValue) {
  for (double a : {0.5, 3.0}) {
    const StateSpace g = TransferFunction(Polynomial::Constant(1.0), Polynomial::Linear(a, 1.0)).ToStateSpace();
    const Eigen::VectorXd hsv = HankelSingularValues(g);
    ASSERT_EQ(hsv.size(), 1);
    EXPECT_LT(RelErr(hsv[0], 1.0 / (2.0 * a)), 1e-13);
  }
}

TEST(BalancedTruncationTest, MatchesSlycotAndKeepsTheBound) {
  const StateSpace g = testing::RandomStable(40, 2, 2, 21);
  const int r = 8;
  const BalancedTruncationResult bt = BalancedTruncation(g, r);
  ASSERT_EQ(bt.reduced.states(), r);
  nlohmann::json req = testing::SystemJson(g);
  req["op"] = "bt";
  req["order"] = r;
  const nlohmann::json o = testing::RunOracle(req);
  ASSERT_FALSE(o.is_null());
  const std::vector<double> hsv = o["hsv"].get<std::vector<double>>();
  // Relative 1e-8 on the leading values; the small ones come from gramians in
  // both codes (eigen-factors here, Hammarling in SLICOT) and agree only
  // to about sqrt(eps) relative to sigma_1.
  for (int i = 0; i < 5; ++i) EXPECT_LT(RelErr(bt.hankel_singular_values[i], hsv[i]), 1e-8) << i;
  for (int i = 0; i < 40; ++i) {
    EXPECT_LT(std::abs(bt.hankel_singular_values[i] - hsv[i]), 1e-8 * hsv[i] + 3e-8 * hsv[0]) << i;
  }
  // The reduced systems agree as transfer functions (realisations differ by signs).
  const StateSpace ref(testing::FromJson(o["A"]), testing::FromJson(o["B"]),
                       testing::FromJson(o["C"]), testing::FromJson(o["D"]));
  for (double w : {0.0, 0.5, 2.0, 10.0}) {
    const Eigen::MatrixXcd a = Evaluate(bt.reduced, {0.0, w}), b = Evaluate(ref, {0.0, w});
    EXPECT_LT((a - b).norm(), 1e-7 * b.norm()) << w;
  }
  const double err = HinfNorm(Difference(g, bt.reduced)).norm;
  EXPECT_LE(err, bt.error_bound * (1 + 1e-9));
  EXPECT_GE(err, bt.hankel_singular_values[r] * (1 - 1e-6));  // sigma_{r+1} is a lower bound
  EXPECT_LT(RelErr(bt.error_bound, 2.0 * bt.hankel_singular_values.tail(40 - r).sum()), 1e-15);
}

TEST(BalancedTruncationTest, SemidefiniteGramiansStillReduce) {
  // Half the states are neither driven nor seen: both gramians are singular,
  // a Cholesky factorisation would fail.
  StateSpace g = testing::RandomStable(20, 1, 1, 5);
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(40, 40);
  a.topLeftCorner(20, 20) = g.A;
  a.bottomRightCorner(20, 20) = -Eigen::MatrixXd::Identity(20, 20);
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(40, 1), c = Eigen::MatrixXd::Zero(1, 40);
  b.topRows(20) = g.B;
  c.leftCols(20) = g.C;
  const StateSpace big(a, b, c, g.D);
  const BalancedTruncationResult bt = BalancedTruncation(big, 30);
  EXPECT_LE(bt.reduced.states(), 20);  // only the minimal part is balanced
  EXPECT_LT(HinfNorm(Difference(big, bt.reduced)).norm, 1e-6 * HinfNorm(big).norm);
  RTW_EXPECT_THROWS_MESSAGE(BalancedTruncation(
                   TransferFunction(Polynomial::Constant(1), Polynomial::Linear(-1, 1)).ToStateSpace(), 1), std::invalid_argument,
      "BalancedTruncation: the system is not stable");
}

TEST(BalancedTruncationTest, SchurCoordinatesGiveTheSameReduction) {
  // A system built in block-diagonal real Schur form, then hidden by a
  // random similarity: the Schur entry point (no dgees, O(n^2) gramians) and
  // the general one must give the same HSVs and reduced transfer function.
  const int nb = 10, n = 2 * nb + 3;
  Eigen::MatrixXd t = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < nb; ++i) {
    Eigen::Matrix2d blk, tb, qb;
    blk << 0, 1, -(1.0 + 3.0 * i * i), -(0.2 + 0.05 * i);
    RealSchur2x2(blk, &tb, &qb);
    t.block<2, 2>(2 * i, 2 * i) = tb;
  }
  for (int i = 2 * nb; i < n; ++i) t(i, i) = -1.0 - i;
  std::mt19937 rng(3);
  std::normal_distribution<double> nd;
  Eigen::MatrixXd b(n, 2), c(2, n), x(n, n);
  for (int i = 0; i < n; ++i) {
    b(i, 0) = nd(rng), b(i, 1) = nd(rng), c(0, i) = nd(rng), c(1, i) = nd(rng);
    for (int j = 0; j < n; ++j) x(i, j) = (i == j ? 3.0 : 0.0) + 0.3 * nd(rng);
  }
  const StateSpace gs(t, b, c, Eigen::MatrixXd::Zero(2, 2));
  const StateSpace gx(x * t * x.inverse(), x * b, c * x.inverse(), Eigen::MatrixXd::Zero(2, 2));
  const int r = 6;
  const BalancedTruncationResult a = BalancedTruncationSchur(gs, [](const Eigen::VectorXd&) { return r; });
  const BalancedTruncationResult g = BalancedTruncation(gx, r);
  ASSERT_EQ(a.reduced.states(), r);
  for (int i = 0; i < n; ++i) {
    EXPECT_LT(std::abs(a.hankel_singular_values[i] - g.hankel_singular_values[i]),
              1e-9 * g.hankel_singular_values[i] + 1e-10 * g.hankel_singular_values[0]) << i;
  }
  for (double w : {0.0, 1.0, 4.0, 20.0}) {
    const Eigen::MatrixXcd ea = Evaluate(a.reduced, {0.0, w}), eg = Evaluate(g.reduced, {0.0, w});
    EXPECT_LT((ea - eg).norm(), 1e-8 * eg.norm()) << w;
  }
  EXPECT_LT((a.left * a.right - Eigen::MatrixXd::Identity(r, r)).norm(), 1e-9);
  EXPECT_LT((g.left * g.right - Eigen::MatrixXd::Identity(r, r)).norm(), 1e-9);
  EXPECT_LE(HinfNorm(Difference(gs, a.reduced)).norm, a.error_bound * (1 + 1e-9));
  // Not quasi triangular / unstable.
  RTW_EXPECT_THROWS_MESSAGE(BalancedTruncationSchur(gx, [](const Eigen::VectorXd&) { return 2; }), std::invalid_argument,
      "BalancedTruncationSchur: A is not quasi upper triangular");
  StateSpace bad = gs;
  bad.A(n - 1, n - 1) = 0.5;
  RTW_EXPECT_THROWS_MESSAGE(BalancedTruncationSchur(bad, [](const Eigen::VectorXd&) { return 2; }), std::invalid_argument,
      "BalancedTruncation: the system is not stable");
}

}  // namespace
}  // namespace rtw::control
