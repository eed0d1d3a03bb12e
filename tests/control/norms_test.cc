#include "rtwin/control/norms.h"

#include <cmath>
#include <random>
#include <utility>

#include <gtest/gtest.h>

#include "rtwin/control/balanced_truncation.h"
#include "rtwin/control/transfer_function.h"
#include "tests/control/oracle.h"

namespace rtw::control {
namespace {

using testing::RelErr;

StateSpace SecondOrder(double wn, double zeta) {
  return TransferFunction(Polynomial::Constant(wn * wn),
                          Polynomial::FromDescending({1.0, 2 * zeta * wn, wn * wn}))
      .ToStateSpace();
}

TEST(NormsTest, FirstOrderLagAnalytic) {
  for (double a : {0.01, 1.0, 250.0}) {
    const StateSpace g = TransferFunction(Polynomial::Constant(1.0), Polynomial::Linear(a, 1.0)).ToStateSpace();
    const HinfResult h = HinfNorm(g);
    EXPECT_LT(RelErr(h.norm, 1.0 / a), 1e-9) << a;
    EXPECT_NEAR(h.peak_frequency, 0.0, 1e-12);
    EXPECT_LT(RelErr(H2Norm(g), 1.0 / std::sqrt(2.0 * a)), 1e-12) << a;
  }
}

TEST(NormsTest, SecondOrderResonancePeak) {
  for (double zeta : {0.5, 0.1, 0.01, 0.001}) {
    const double wn = 60.0;
    const HinfResult h = HinfNorm(SecondOrder(wn, zeta));
    const double peak = 1.0 / (2.0 * zeta * std::sqrt(1.0 - zeta * zeta));
    EXPECT_LT(RelErr(h.norm, peak), 1e-9) << zeta;
    EXPECT_LT(RelErr(h.peak_frequency, wn * std::sqrt(1.0 - 2.0 * zeta * zeta)), 1e-4) << zeta;
    EXPECT_LT(RelErr(H2Norm(SecondOrder(wn, zeta)), std::sqrt(wn / (4.0 * zeta))), 1e-10) << zeta;
  }
  // Above 1/sqrt(2) damping there is no resonance: the peak is the DC gain 1.
  EXPECT_LT(RelErr(HinfNorm(SecondOrder(10.0, 0.9)).norm, 1.0), 1e-12);
}

TEST(NormsTest, UnstableAndImproperCases) {
  const StateSpace unstable = TransferFunction(Polynomial::Constant(1), Polynomial::Linear(-1, 1)).ToStateSpace();
  EXPECT_TRUE(std::isinf(HinfNorm(unstable).norm));
  EXPECT_TRUE(std::isinf(H2Norm(unstable)));
  const StateSpace biproper = TransferFunction(Polynomial::Linear(1, 2), Polynomial::Linear(1, 1)).ToStateSpace();
  EXPECT_TRUE(std::isinf(H2Norm(biproper)));
  EXPECT_LT(RelErr(HinfNorm(biproper).norm, 2.0), 1e-9);  // (2s+1)/(s+1): sup at w -> inf
}

TEST(NormsTest, MatchesSlycotOnRandomSystems) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const StateSpace g = testing::RandomStable(12 + 4 * seed, 2, 3, seed);
    nlohmann::json req = testing::SystemJson(g);
    req["op"] = "hinf";
    const nlohmann::json o = testing::RunOracle(req);
    ASSERT_FALSE(o.is_null());
    const HinfResult h = HinfNorm(g);
    EXPECT_LT(RelErr(h.norm, o["norm"].get<double>()), 1e-8) << seed;
    // H2 needs D = 0.
    StateSpace g0 = g;
    g0.D.setZero();
    req = testing::SystemJson(g0);
    req["op"] = "h2";
    const nlohmann::json o2 = testing::RunOracle(req);
    ASSERT_FALSE(o2.is_null());
    EXPECT_LT(RelErr(H2Norm(g0), o2["norm"].get<double>()), 1e-8) << seed;
  }
}

TEST(NormsTest, DiscreteH2OfADelayLine) {
  // y[k] = u[k-1] + 0.5 u[k-2]: impulse response energy 1 + 0.25.
  Eigen::MatrixXd a(2, 2), b(2, 1), c(1, 2), d(1, 1);
  a << 0, 0, 1, 0;
  b << 1, 0;
  c << 1, 0.5;
  d << 0.0;
  EXPECT_LT(RelErr(H2Norm(StateSpace(a, b, c, d, 0.1)), std::sqrt(1.25)), 1e-14);
}

TEST(NormsTest, BlockDiagonalSystemEqualsItsDenseSimilarity) {
  // Lightly damped 2x2 modes (block diagonal A, the fast path) against the
  // same system after a dense orthogonal change of coordinates.
  const int modes = 30;
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(2 * modes, 2 * modes);
  for (int i = 0; i < modes; ++i) {
    const double w = 1.0 + 0.37 * i, z = 0.01 + 0.002 * (i % 5);
    a.block<2, 2>(2 * i, 2 * i) << -z * w, w, -w, -z * w;
  }
  const StateSpace base = testing::RandomStable(2 * modes, 2, 2, 41);
  const StateSpace block(a, base.B, base.C, base.D);
  const Eigen::MatrixXd q = Eigen::HouseholderQR<Eigen::MatrixXd>(testing::RandomStable(2 * modes, 1, 1, 42).A).householderQ();
  const StateSpace dense(q * a * q.transpose(), q * base.B, base.C * q.transpose(), base.D);
  const HinfResult hb = HinfNorm(block), hd = HinfNorm(dense);
  EXPECT_LT(RelErr(hb.norm, hd.norm), 1e-9);
  EXPECT_LT(RelErr(hb.peak_frequency, hd.peak_frequency), 1e-4);
}

// A modal system: `modes` 2x2 blocks (lightly damped to overdamped), a few
// real poles, m inputs, p outputs; random B, C and (when asked) D.
StateSpace Modal(int modes, int reals, int m, int p, unsigned seed, bool with_d) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int n = 2 * modes + reals;
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < modes; ++i) {
    const double w = 0.5 + 40.0 * u(rng), z = i % 3 == 0 ? 0.002 + 0.01 * u(rng) : 0.05 + 0.9 * u(rng);
    a.block<2, 2>(2 * i, 2 * i) << -z * w, w * std::sqrt(1.0 - z * z), -w * std::sqrt(1.0 - z * z), -z * w;
  }
  for (int i = 0; i < reals; ++i) a(2 * modes + i, 2 * modes + i) = -(0.1 + 10.0 * u(rng));
  const StateSpace base = testing::RandomStable(n, m, p, seed + 1, with_d);
  return StateSpace(a, base.B, base.C, base.D);
}

// The structured certificate (block-diagonal A, HinfOptions::structured)
// against the Hamiltonian level-set iteration on the same systems: SISO and
// MIMO, with and without D, sharp and flat peaks.
TEST(NormsTest, StructuredPathMatchesTheHamiltonian) {
  HinfOptions hamiltonian;
  hamiltonian.structured = false;
  int k = 0;
  for (const auto& [m, p] : {std::pair{1, 1}, std::pair{2, 2}, std::pair{3, 2}}) {
    for (const bool with_d : {false, true}) {
      for (unsigned seed = 1; seed <= 3; ++seed, ++k) {
        const StateSpace g = Modal(25, 4, m, p, 100 * seed + k, with_d);
        const HinfResult fast = HinfNorm(g), ref = HinfNorm(g, hamiltonian);
        EXPECT_EQ(fast.iterations, 0) << k;  // no Hamiltonian: the bound certified it
        EXPECT_GT(fast.intervals, 0) << k;
        EXPECT_GE(ref.iterations, 1) << k;
        EXPECT_LT(RelErr(fast.norm, ref.norm), 5e-10) << k << " m " << m << " p " << p;
      }
    }
  }
}

// A small difference of large systems, G - G_r with G_r a truncation of G,
// as the reduction's error norm: the bound keeps the cancellation.
TEST(NormsTest, StructuredPathOnAReductionError) {
  // Modes that matter less and less (inputs decaying along the states), so
  // that order 30 of 80 leaves a small error.
  StateSpace g = Modal(40, 0, 2, 2, 7, false);
  for (int i = 0; i < g.states(); ++i) g.B.row(i) *= std::exp(-0.25 * i);
  const BalancedTruncationResult bt = BalancedTruncation(g, 30);
  const StateSpace error = Difference(g, bt.reduced);
  HinfOptions hamiltonian;
  hamiltonian.structured = false;
  const HinfResult fast = HinfNorm(error), ref = HinfNorm(error, hamiltonian);
  EXPECT_EQ(fast.iterations, 0);
  EXPECT_LT(fast.norm, 1e-3 * HinfNorm(g).norm);  // the error is small
  EXPECT_LT(RelErr(fast.norm, ref.norm), 1e-8);
  EXPECT_LE(fast.norm, bt.error_bound * (1 + 1e-9));
}

// One dense block: nothing to exploit, the Hamiltonian path.
TEST(NormsTest, DenseSystemTakesTheHamiltonianPath) {
  const HinfResult h = HinfNorm(testing::RandomStable(12, 1, 1, 5));
  EXPECT_GE(h.iterations, 1);
  EXPECT_EQ(h.intervals, 0);
}

}  // namespace
}  // namespace rtw::control
