#include "rtwin/control/state_space.h"

#include <cmath>

#include <gtest/gtest.h>

#include "tests/test_support.h"

#include "rtwin/control/transfer_function.h"
#include "tests/control/oracle.h"

namespace rtw::control {
namespace {

using C = std::complex<double>;

TransferFunction Tf(std::vector<double> num_desc, std::vector<double> den_desc) {
  return TransferFunction(Polynomial::FromDescending(num_desc), Polynomial::FromDescending(den_desc));
}

TEST(StateSpaceTest, RejectsBadShapesAndNaN) {
  RTW_EXPECT_THROWS_MESSAGE(StateSpace(Eigen::MatrixXd::Zero(2, 3), Eigen::MatrixXd::Zero(2, 1),
                          Eigen::MatrixXd::Zero(1, 2), Eigen::MatrixXd::Zero(1, 1)), std::invalid_argument,
      "StateSpace: A is not square");
  Eigen::MatrixXd a = Eigen::MatrixXd::Identity(2, 2);
  a(0, 1) = std::nan("");
  RTW_EXPECT_THROWS_MESSAGE(StateSpace(a, Eigen::MatrixXd::Zero(2, 1), Eigen::MatrixXd::Zero(1, 2),
                          Eigen::MatrixXd::Zero(1, 1)), std::invalid_argument,
      "StateSpace: A is not finite");
}

TEST(StateSpaceTest, SeriesParallelFeedbackMatchTransferFunctionAlgebra) {
  const TransferFunction g1 = Tf({1, 2}, {1, 3, 5});
  const TransferFunction g2 = Tf({4}, {1, 7});
  const StateSpace s1 = g1.ToStateSpace(), s2 = g2.ToStateSpace();
  const StateSpace ser = Series(s1, s2), par = Parallel(s1, s2), fb = Feedback(s1, s2, -1),
                   pfb = Feedback(s1, s2, +1);
  for (double w : {0.0, 0.3, 1.0, 4.0, 50.0}) {
    const C s(0.0, w);
    EXPECT_LT(std::abs(Evaluate(ser, s)(0, 0) - g1(s) * g2(s)), 1e-12 * std::abs(g1(s) * g2(s)));
    EXPECT_LT(std::abs(Evaluate(par, s)(0, 0) - (g1(s) + g2(s))), 1e-12 * std::abs(g1(s) + g2(s)));
    const C closed = g1(s) / (1.0 + g1(s) * g2(s));
    EXPECT_LT(std::abs(Evaluate(fb, s)(0, 0) - closed), 1e-12 * std::abs(closed));
    EXPECT_LT(std::abs(Evaluate(fb, s)(0, 0) - Feedback(g1, g2)(s)), 1e-12 * std::abs(closed));
    const C pos = g1(s) / (1.0 - g1(s) * g2(s));
    EXPECT_LT(std::abs(Evaluate(pfb, s)(0, 0) - pos), 1e-12 * std::abs(pos));
  }
}

TEST(StateSpaceTest, FeedbackWithDirectFeedthroughAndSingularLoop) {
  const StateSpace g = Tf({2, 1}, {1, 4}).ToStateSpace();  // biproper, D = 2
  const StateSpace k = StateSpace::Gain(Eigen::MatrixXd::Constant(1, 1, 0.5));
  const StateSpace fb = Feedback(g, k);
  const C s(0.0, 2.0);
  const C gs = (2.0 * s + 1.0) / (s + 4.0);
  EXPECT_LT(std::abs(Evaluate(fb, s)(0, 0) - gs / (1.0 + 0.5 * gs)), 1e-13);
  // u = r + (+1) * 0.5 y with D = 2: I - Dg Dh = 0, no solution.
  RTW_EXPECT_THROWS_MESSAGE(Feedback(g, k, +1), std::invalid_argument,
      "Feedback: algebraic loop I - sign Dg Dh is singular");
}

TEST(StateSpaceTest, PolesAndStability) {
  const StateSpace g = Tf({1}, {1, 3, 2}).ToStateSpace();  // poles -1, -2
  Eigen::VectorXcd p = Poles(g);
  std::vector<double> re = {p[0].real(), p[1].real()};
  std::sort(re.begin(), re.end());
  EXPECT_NEAR(re[0], -2.0, 1e-12);
  EXPECT_NEAR(re[1], -1.0, 1e-12);
  EXPECT_TRUE(IsStable(g));
  EXPECT_FALSE(IsStable(Tf({1}, {1, -1, 2}).ToStateSpace()));
  EXPECT_FALSE(IsStable(Tf({1}, {1, 0}).ToStateSpace()));  // integrator: not asymptotically stable
}

TEST(StateSpaceTest, HessenbergFrequencyResponseMatchesDenseSolve) {
  const StateSpace g = testing::RandomStable(40, 2, 3, 7);
  const FrequencyResponse fr(g);
  for (double w : {0.0, 0.01, 0.7, 3.0, 100.0}) {
    const Eigen::MatrixXcd a = fr.AtFrequency(w), b = Evaluate(g, C(0.0, w));
    EXPECT_LT((a - b).norm(), 1e-10 * b.norm()) << w;
  }
  // Discrete: z = exp(j w T).
  StateSpace d = g;
  d.A = 0.1 * Eigen::MatrixXd::Identity(40, 40) + 0.01 * g.A;
  d.sample_time = 0.01;
  const FrequencyResponse frd(d);
  const C z = std::exp(C(0.0, 30.0 * 0.01));
  EXPECT_LT((frd.AtFrequency(30.0) - Evaluate(d, z)).norm(), 1e-10 * Evaluate(d, z).norm());
}

TEST(StateSpaceTest, BlockDiagonalSystemsAreSolvedBlockByBlock) {
  // Difference of two random systems: A = blkdiag(A1, A2) (sizes 7, 5), and
  // a few 1x1 / 2x2 blocks in front (modal coordinates).
  const StateSpace g1 = testing::RandomStable(7, 2, 3, 11), g2 = testing::RandomStable(5, 2, 3, 12);
  StateSpace modal = testing::RandomStable(3, 2, 3, 13);
  modal.A << -1.0, 2.0, 0.0, -3.0, -1.0, 0.0, 0.0, 0.0, -0.5;
  const StateSpace g = Parallel(modal, Difference(g1, g2));
  EXPECT_EQ(DiagonalBlockStarts(g.A), (std::vector<int>{0, 2, 3, 10, 15}));
  EXPECT_EQ(DiagonalBlockStarts(g1.A), (std::vector<int>{0, 7}));
  EXPECT_EQ(DiagonalBlockStarts(Eigen::MatrixXd(0, 0)), (std::vector<int>{0}));
  // A coupling entry below the diagonal joins blocks too.
  Eigen::MatrixXd lower = g.A;
  lower(12, 1) = 1e-300;
  EXPECT_EQ(DiagonalBlockStarts(lower), (std::vector<int>{0, 15}));
  // The same spectrum as the dense eigenvalue problem.
  const Eigen::VectorXcd be = BlockEigenvalues(g.A), de = Eigenvalues(g.A);
  ASSERT_EQ(be.size(), de.size());
  for (int i = 0; i < de.size(); ++i) EXPECT_LT((be.array() - de(i)).abs().minCoeff(), 1e-10) << de(i);
  const FrequencyResponse fr(g);
  for (double w : {0.0, 0.01, 0.7, 3.0, 100.0}) {
    const Eigen::MatrixXcd a = fr.AtFrequency(w), b = Evaluate(g, C(0.0, w));
    EXPECT_LT((a - b).norm(), 1e-10 * b.norm()) << w;
  }
}

}  // namespace
}  // namespace rtw::control
