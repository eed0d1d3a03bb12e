#include "rtwin/src/se3.h"

#include <cmath>
#include <limits>
#include <random>

#include <ceres/jet.h>
#include <gtest/gtest.h>

namespace rtw {
namespace {

Eigen::Vector3d RandomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
}

TEST(Se3Test, RevoluteTwistExponentialRotatesAboutTheLine) {
  std::mt19937_64 rng(1);
  for (int k = 0; k < 100; ++k) {
    const Eigen::Vector3d w = RandomUnit(rng), q = RandomUnit(rng) * 0.3;
    const double th = 2.0 * (k - 50) / 50.0;
    const Pose<double> X = ExpTwist(RevoluteTwist(w, q), th);
    const Pose<double> Y = RotationAboutLine(w, q, th);
    EXPECT_LT((X.matrix() - Y.matrix()).norm(), 1e-14);
    EXPECT_LT((X * q - q).norm(), 1e-14);            // points on the axis stay
    EXPECT_LT((X.R * w - w).norm(), 1e-14);          // the axis stays
    EXPECT_NEAR(X.R.determinant(), 1.0, 1e-14);
  }
}

TEST(Se3Test, PrismaticAndScrewTwists) {
  const Pose<double> P = ExpTwist(PrismaticTwist(Eigen::Vector3d(0, 0, -1.0)), 0.2);
  EXPECT_TRUE(P.R.isIdentity());
  EXPECT_TRUE(P.p.isApprox(Eigen::Vector3d(0, 0, -0.2)));
  // Screw about z through the origin, pitch h: one turn advances 2 pi h.
  const double h = 0.002 / (2 * kPi);
  const Pose<double> S =
      ExpTwist(ScrewTwist<double>(Eigen::Vector3d(0, 0, 1.0), Eigen::Vector3d::Zero(), h), 2 * kPi);
  EXPECT_LT((S.R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(S.p.z(), 0.002, 1e-15);
}

TEST(Se3Test, InverseAndComposition) {
  std::mt19937_64 rng(2);
  const Pose<double> X = RotationAboutLine(RandomUnit(rng), RandomUnit(rng), 0.7);
  const Pose<double> I = X * X.inverse();
  EXPECT_LT((I.matrix() - Eigen::Matrix4d::Identity()).norm(), 1e-14);
  const Eigen::Vector3d p(0.1, -0.2, 0.3);
  EXPECT_LT((X.inverse() * (X * p) - p).norm(), 1e-15);
}

TEST(Se3Test, AdjointConjugatesExponentials) {
  std::mt19937_64 rng(3);
  const Pose<double> X = RotationAboutLine(RandomUnit(rng), RandomUnit(rng), 1.1);
  const Twist<double> xi = RevoluteTwist(RandomUnit(rng), Eigen::Vector3d(RandomUnit(rng)));
  const Pose<double> lhs = ExpTwist(Adjoint(X, xi), 0.4);
  const Pose<double> rhs = X * ExpTwist(xi, 0.4) * X.inverse();
  EXPECT_LT((lhs.matrix() - rhs.matrix()).norm(), 1e-14);
}

TEST(Se3Test, WrapToPiIsHalfOpen) {
  EXPECT_DOUBLE_EQ(WrapToPi(kPi), kPi);
  EXPECT_DOUBLE_EQ(WrapToPi(-kPi), kPi);
  EXPECT_NEAR(WrapToPi(3 * kPi + 0.1), -kPi + 0.1, 1e-12);
  EXPECT_NEAR(WrapToPi(-7.0), -7.0 + 2 * kPi, 1e-12);
  EXPECT_DOUBLE_EQ(WrapToPi(0.3), 0.3);
}

TEST(Se3Test, JetsCarryDerivativesThroughRotations) {
  using J = ceres::Jet<double, 1>;
  const J th(0.3, 0);
  const Mat3<J> R = RotationAboutAxis(Vec3<J>(J(0), J(0), J(1)), th);
  EXPECT_NEAR(R(0, 0).v[0], -std::sin(0.3), 1e-15);
  EXPECT_NEAR(R(1, 0).v[0], std::cos(0.3), 1e-15);
  EXPECT_DOUBLE_EQ(Value(WrapToPi(J(7.0, 0))), 7.0 - 2 * kPi);
  EXPECT_DOUBLE_EQ(WrapToPi(J(7.0, 0)).v[0], 1.0);
}

TEST(Se3Test, Atan2IsWithinTwoUlpOfTheLibrary) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> e(-300, 300);
  double worst = 0;
  for (int k = 0; k < 2000000; ++k) {
    double y = u(rng), x = u(rng);
    if (k % 3 == 1) {  // every ratio of magnitudes
      y = std::ldexp(y, e(rng));
      x = std::ldexp(x, e(rng));
    }
    if (k % 7 == 2) y = x * (1.0 + 1e-9 * u(rng));  // at the octant boundary
    const double want = std::atan2(y, x);
    const double ulp = std::nextafter(std::abs(want), 10.0) - std::abs(want);
    worst = std::max(worst, std::abs(Atan2(y, x) - want) / ulp);
  }
  EXPECT_LE(worst, 2.0);
  const double inf = std::numeric_limits<double>::infinity();
  const double special[][2] = {{0.0, 1.0}, {-0.0, 1.0}, {0.0, -1.0}, {-0.0, -1.0},
                               {1.0, 0.0}, {-1.0, -0.0}, {0.0, 0.0},  {-0.0, -0.0},
                               {inf, 1.0}, {1.0, -inf},  {inf, inf}};
  for (const auto& s : special) {
    EXPECT_EQ(Atan2(s[0], s[1]), std::atan2(s[0], s[1])) << s[0] << ", " << s[1];
    EXPECT_EQ(std::signbit(Atan2(s[0], s[1])), std::signbit(std::atan2(s[0], s[1])));
  }
  EXPECT_TRUE(std::isnan(Atan2(std::nan(""), 1.0)));
  EXPECT_TRUE(std::isnan(Atan2(1.0, std::nan(""))));
}

TEST(Se3Test, JetAtan2HasTheDoubleValueAndTheJetDerivative) {
  using J2 = ceres::Jet<double, 2>;
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int k = 0; k < 1000; ++k) {
    const J2 y(u(rng), 0), x(u(rng), 1);
    const J2 a = Atan2(y, x), b = ceres::atan2(y, x);
    EXPECT_EQ(a.a, Atan2(y.a, x.a));
    EXPECT_NEAR(a.a, b.a, 1e-15);
    EXPECT_EQ(a.v[0], b.v[0]);
    EXPECT_EQ(a.v[1], b.v[1]);
  }
}

TEST(Se3Test, QuaternionRepresentativeHasNonNegativeW) {
  const Eigen::Matrix3d R = RotX(3.0);
  const Eigen::Quaterniond q = QuaternionFromRotation(R);
  EXPECT_GE(q.w(), 0.0);
  EXPECT_LT((q.toRotationMatrix() - R).norm(), 1e-14);
  EXPECT_NEAR(RotationDistance(R, RotX(2.5)), 0.5, 1e-12);
}

}  // namespace
}  // namespace rtw
