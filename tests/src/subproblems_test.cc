#include "rtwin/src/subproblems.h"

#include <random>

#include <gtest/gtest.h>

namespace rtw {
namespace {

using V = Eigen::Vector3d;

TEST(Subproblem1Test, KnownSolution) {
  // Rotate (1, 0, 5) about z through the origin onto (0, 1, 5): +90 deg.
  const auto s = Subproblem1<double>(V::UnitZ(), V::Zero(), V(1, 0, 5), V(0, 1, 5));
  ASSERT_EQ(s.count, 1);
  EXPECT_FALSE(s.degenerate);
  EXPECT_NEAR(s.theta1[0], kPi / 2, 1e-15);
}

TEST(Subproblem1Test, AxisThroughAnOffsetPoint) {
  const V r(0.3, -0.2, 0.1), w = V(1, 1, 0).normalized();
  const V p(0.5, 0.4, -0.3);
  const V q = RotationAboutLine<double>(w, r, -2.5) * p;
  const auto s = Subproblem1<double>(w, r, p, q);
  ASSERT_EQ(s.count, 1);
  EXPECT_NEAR(s.theta1[0], -2.5, 1e-12);
}

TEST(Subproblem1Test, NoSolution) {
  // Different heights along the axis, or different distances to it.
  EXPECT_EQ(Subproblem1<double>(V::UnitZ(), V::Zero(), V(1, 0, 0), V(0, 1, 0.1)).count, 0);
  EXPECT_EQ(Subproblem1<double>(V::UnitZ(), V::Zero(), V(1, 0, 0), V(0, 2, 0)).count, 0);
}

TEST(Subproblem1Test, PointOnAxisIsDegenerate) {
  const auto s = Subproblem1<double>(V::UnitZ(), V::Zero(), V(0, 0, 2), V(0, 0, 2));
  EXPECT_EQ(s.count, 1);
  EXPECT_TRUE(s.degenerate);
  EXPECT_EQ(Subproblem1<double>(V::UnitZ(), V::Zero(), V(0, 0, 2), V(1, 0, 2)).count, 0);
}

TEST(Subproblem2Test, TwoSolutionsBothSolve) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  const V w1 = V::UnitZ(), w2 = V(1, 0.3, 0).normalized(), r(0.1, 0.2, 0.3);
  for (int k = 0; k < 200; ++k) {
    const double a = u(rng), b = u(rng);
    const V p = r + V(0.2, -0.1, 0.4);
    const V q = RotationAboutLine<double>(w1, r, a) * (RotationAboutLine<double>(w2, r, b) * p);
    const auto s = Subproblem2<double>(w1, w2, r, p, q);
    ASSERT_EQ(s.count, 2);
    bool found = false;
    for (int j = 0; j < 2; ++j) {
      const V qj = RotationAboutLine<double>(w1, r, s.theta1[j]) *
                   (RotationAboutLine<double>(w2, r, s.theta2[j]) * p);
      EXPECT_LT((qj - q).norm(), 1e-12);
      found = found || (std::abs(WrapToPi(s.theta1[j] - a)) < 1e-9 &&
                        std::abs(WrapToPi(s.theta2[j] - b)) < 1e-9);
    }
    EXPECT_TRUE(found) << "the generating angles are one of the two solutions";
  }
}

TEST(Subproblem2Test, TangentCaseHasOneSolution) {
  // p on the plane where the two circles touch: exactly one solution.
  const auto s = Subproblem2<double>(V::UnitZ(), V::UnitX(), V::Zero(), V(0, 0, 1),
                                     V(0, 0, 1));
  EXPECT_EQ(s.count, 1);
  EXPECT_NEAR(s.theta2[0], 0.0, 1e-12);
}

TEST(Subproblem2Test, NoSolution) {
  // |p - r| != |q - r|.
  EXPECT_EQ(Subproblem2<double>(V::UnitZ(), V::UnitX(), V::Zero(), V(1, 0, 0), V(0, 2, 0)).count,
            0);
  // Same distance but unreachable: p on the z axis can only reach the circle
  // swept by rotating about x then z, which does not contain this q.
  const auto s = Subproblem2<double>(V::UnitZ(), V::UnitX(), V::Zero(), V(1, 0, 0),
                                     V(0, 0, 1));
  EXPECT_EQ(s.count, 0);
}

TEST(Subproblem2Test, ParallelAxesAreDegenerate) {
  const auto s = Subproblem2<double>(V::UnitZ(), V::UnitZ(), V::Zero(), V(1, 0, 0), V(0, 1, 0));
  EXPECT_EQ(s.count, 0);
  EXPECT_TRUE(s.degenerate);
}

TEST(Subproblem2Test, TargetOnFirstAxisIsDegenerate) {
  // q on w1: th1 is arbitrary (the yaw singularity of the wrist).
  const auto s = Subproblem2<double>(V::UnitZ(), -V::UnitX(), V::Zero(), V(0, 0, 0.1),
                                     V(0, 0, 0.1));
  ASSERT_EQ(s.count, 1);
  EXPECT_TRUE(s.degenerate);
}

TEST(Subproblem3Test, TwoSolutions) {
  // Rotate (1, 0, 0) about z until its distance to (2, 0, 0) is sqrt(3):
  // 5 - 4 cos(th) = 3, th = +-60 deg.
  const auto s =
      Subproblem3<double>(V::UnitZ(), V::Zero(), V(1, 0, 0), V(2, 0, 0), std::sqrt(3.0));
  ASSERT_EQ(s.count, 2);
  EXPECT_NEAR(std::min(s.theta1[0], s.theta1[1]), -kPi / 3, 1e-12);
  EXPECT_NEAR(std::max(s.theta1[0], s.theta1[1]), kPi / 3, 1e-12);
}

TEST(Subproblem3Test, OneAndNoSolution) {
  const auto one = Subproblem3<double>(V::UnitZ(), V::Zero(), V(1, 0, 0), V(2, 0, 0), 3.0);
  ASSERT_EQ(one.count, 1);
  EXPECT_NEAR(std::abs(one.theta1[0]), kPi, 1e-12);
  const auto near = Subproblem3<double>(V::UnitZ(), V::Zero(), V(1, 0, 0), V(2, 0, 0), 1.0);
  ASSERT_EQ(near.count, 1);
  EXPECT_NEAR(near.theta1[0], 0.0, 1e-12);
  EXPECT_EQ(Subproblem3<double>(V::UnitZ(), V::Zero(), V(1, 0, 0), V(2, 0, 0), 3.5).count, 0);
  EXPECT_EQ(Subproblem3<double>(V::UnitZ(), V::Zero(), V(1, 0, 0), V(2, 0, 0), 0.5).count, 0);
}

TEST(Subproblem3Test, AxialOffsetCounts) {
  // delta includes the offset along the axis: 3 + 1 = 2^2.
  const auto s = Subproblem3<double>(V::UnitZ(), V::Zero(), V(1, 0, 0), V(2, 0, 1), 2.0);
  ASSERT_EQ(s.count, 2);
  EXPECT_NEAR(std::abs(s.theta1[0]), kPi / 3, 1e-12);
}

TEST(Subproblem3Test, PointOnAxisIsDegenerate) {
  const auto s = Subproblem3<double>(V::UnitZ(), V::Zero(), V(0, 0, 1), V(1, 0, 1), 1.0);
  EXPECT_EQ(s.count, 1);
  EXPECT_TRUE(s.degenerate);
  EXPECT_EQ(Subproblem3<double>(V::UnitZ(), V::Zero(), V(0, 0, 1), V(1, 0, 1), 2.0).count, 0);
}

}  // namespace
}  // namespace rtw
