#include "rtwin/src/continuity.h"

#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "rtwin/src/kinematics.h"

namespace rtw {
namespace {

// RoundHalfAway is std::round bit for bit: halves, the largest double below
// a half, signed zeros, 2^52 and beyond, inf, NaN, and random values.
TEST(ContinuityTest, RoundHalfAwayIsStdRound) {
  const auto same = [](double x) {
    const double want = std::round(x), got = RoundHalfAway(x);
    if (std::isnan(want)) return std::isnan(got);
    return got == want && std::signbit(got) == std::signbit(want);
  };
  const double inf = std::numeric_limits<double>::infinity();
  for (const double x : {0.0, -0.0, 0.5, -0.5, 1.5, -1.5, 2.5, -2.5, 0.49999999999999994,
                         -0.49999999999999994, 0.3, -0.3, 4503599627370495.5, 4503599627370496.0,
                         -4503599627370497.0, 9007199254740993.0, 1e300, -1e300, inf, -inf,
                         std::numeric_limits<double>::quiet_NaN(),
                         std::numeric_limits<double>::denorm_min(),
                         -std::numeric_limits<double>::denorm_min()}) {
    EXPECT_TRUE(same(x)) << x;
  }
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-20.0, 20.0);
  for (int k = 0; k < 100000; ++k) {
    const double x = k % 4 == 0 ? 0.5 * std::floor(u(rng) * 2.0) : u(rng);
    ASSERT_TRUE(same(x)) << x;
  }
}

TEST(ContinuityTest, UnwrapAcrossPlusMinusPi) {
  // Crossing +pi from below: the principal value jumps to -pi + eps.
  EXPECT_NEAR(UnwrapNear(-kPi + 0.01, kPi - 0.01), kPi + 0.01, 1e-12);
  EXPECT_NEAR(UnwrapNear(kPi - 0.01, -kPi + 0.01), -kPi - 0.01, 1e-12);
  // Several turns away.
  EXPECT_NEAR(UnwrapNear(0.1, 4 * kPi), 4 * kPi + 0.1, 1e-12);
  EXPECT_DOUBLE_EQ(UnwrapNear(0.3, 0.2), 0.3);
}

TEST(ContinuityTest, UnwrapsAMultiTurnSweep) {
  // A gross rotation sweeping 700 deg, sampled as principal values.
  SlaveJoints<double> previous;
  previous.t[5] = 0.0;
  previous.m6 = 0.0;
  for (int k = 1; k <= 700; ++k) {
    const double truth = k * kPi / 180.0;
    SlaveJoints<double> q;
    q.t[5] = WrapToPi(truth);
    q.m6 = WrapToPi(-truth / 2);
    UnwrapMultiTurn(previous, &q);
    ASSERT_NEAR(q.t[5], truth, 1e-12);
    ASSERT_NEAR(q.m6, -truth / 2, 1e-12);
    previous = q;
  }
}

TEST(ContinuityTest, SplitKeepsTheDifferenceAndMovesLeast) {
  double t6 = 3.0, m6 = 0.0;  // pose demands t6 - m6 = 3.0 (mod 2 pi)
  ContinuousSplit(-2.0, 1.5, &t6, &m6);  // previous difference -3.5
  // New difference 3.0 = -3.5 + 6.5 -> wraps to -3.5 + (6.5 - 2 pi).
  const double delta = 6.5 - 2 * kPi;
  EXPECT_NEAR(t6, -2.0 + delta / 2, 1e-12);
  EXPECT_NEAR(m6, 1.5 - delta / 2, 1e-12);
  EXPECT_NEAR(WrapToPi(t6 - m6 - 3.0), 0.0, 1e-12);
}

}  // namespace
}  // namespace rtw
