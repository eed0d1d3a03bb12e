#include "control/balanced_truncation.h"

#include <gtest/gtest.h>

#include "control/norms.h"
#include "control/transfer_function.h"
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
  EXPECT_THROW(BalancedTruncation(
                   TransferFunction(Polynomial::Constant(1), Polynomial::Linear(-1, 1)).ToStateSpace(), 1),
               std::invalid_argument);
}

}  // namespace
}  // namespace rtw::control
