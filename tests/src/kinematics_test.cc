#include "rtwin/src/kinematics.h"

#include <cmath>
#include <random>

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "rtwin/src/continuity.h"
#include "rtwin/src/kinematics_impl.h"
#include "rtwin/src/subproblems.h"
#include "rtwin/src/workspace_sampling.h"

namespace rtw {
namespace {


constexpr int kRoundTrips = 10000;

double PoseError(const Pose<double>& a, const Pose<double>& b, double* angle) {
  *angle = RotationDistance(a.R, b.R);
  return (a.p - b.p).norm();
}

void ExpectJointsNear(const SlaveJoints<double>& a, const SlaveJoints<double>& b,
                      double tol) {
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(a.l[i], b.l[i], tol) << "l" << i + 1;
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(WrapToPi(a.t[i] - b.t[i]), 0.0, tol) << "t" << i + 1;
  }
  EXPECT_NEAR(a.m4, b.m4, tol);
  EXPECT_NEAR(a.m5, b.m5, tol);
  EXPECT_NEAR(WrapToPi(a.m6 - b.m6), 0.0, tol);
}

TEST(KinematicsTest, ZeroConfigurationIsTheReference) {
  const SlaveGeometry g = ReferenceGeometry();
  const FkSolution<double> fk = SolveFk(g, {0.4, 0.4, 0.4}, 0.0, 0.0, 0.0,
                                        FkOptions{.warm_start = std::nullopt, .check_limits = false});
  // 0.400 m legs are only approximately the zero configuration (the table
  // gives A, B to 0.1 mm), so compare with the closed chain at zero.
  const auto legs0 = SolveLegs(g, {0.0, 0.0, 0.0}, LegModel::kApproximate);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(legs0[i].distance, 0.4, 2e-4);
  const FkSolution<double> fk0 =
      SolveFk(g, {legs0[0].length, legs0[1].length, legs0[2].length}, 0.0, 0.3, 0.0);
  ASSERT_EQ(fk0.status, Status::kOk);
  for (int k = 0; k < 5; ++k) EXPECT_NEAR(fk0.q.t[k], 0.0, 1e-12);
  EXPECT_NEAR(fk0.q.m4, 0.15, 1e-12);  // insertion at zero configuration
  EXPECT_NEAR(fk0.X_FE.p.norm(), 0.15, 1e-12);
  EXPECT_NEAR(fk0.X_FE.p.z(), -0.15, 1e-12);
  EXPECT_EQ(fk.status, Status::kOk);
}

TEST(KinematicsTest, RoundTripsOnRandomConfigurations) {
  const SlaveGeometry g = ReferenceGeometry();
  std::mt19937_64 rng(20261214);
  double max_p = 0, max_r = 0, max_q = 0;
  for (int n = 0; n < kRoundTrips; ++n) {
    const Configuration c = SampleConfiguration(g, rng);
    // IK(FK(q)) = q.
    const IkSolution<double> ik = SolveIk(g, c.fk.X_FE);
    ASSERT_EQ(ik.status, Status::kOk) << StatusWord(ik.status) << " at sample " << n;
    for (int i = 0; i < 3; ++i) max_q = std::max(max_q, std::abs(ik.q.l[i] - c.l[i]));
    max_q = std::max({max_q, std::abs(WrapToPi(ik.q.t[5] - c.t6)),
                      std::abs(ik.q.m5 - c.m5), std::abs(WrapToPi(ik.q.m6 - c.m6))});
    for (int k = 0; k < 5; ++k) max_q = std::max(max_q, std::abs(ik.q.t[k] - c.fk.q.t[k]));
    // FK(IK(X)) = X, from a cold start.
    const FkSolution<double> fk = SolveFk(g, ik.q.l, ik.q.t[5], ik.q.m5, ik.q.m6);
    ASSERT_EQ(fk.status, Status::kOk);
    double angle;
    max_p = std::max(max_p, PoseError(fk.X_FE, c.fk.X_FE, &angle));
    max_r = std::max(max_r, angle);
  }
  EXPECT_LT(max_p, 1e-9);
  EXPECT_LT(max_r, 1e-9);
  EXPECT_LT(max_q, 1e-9);
  RecordProperty("max_position_error_m", std::to_string(max_p));
}

TEST(KinematicsTest, ColdStartNewtonFindsTheUniqueBranch) {
  const SlaveGeometry g = ReferenceGeometry();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int n = 0; n < 2000; ++n) {
    const std::array<double, 3> t123{0.3 * u(rng), 0.3 * u(rng), 0.3 * u(rng)};
    const auto legs = SolveLegs(g, t123, LegModel::kApproximate);
    const FkSolution<double> fk =
        SolveFk(g, {legs[0].length, legs[1].length, legs[2].length}, 0.0, 0.5, 0.0,
                FkOptions{.warm_start = std::nullopt, .check_limits = false});
    ASSERT_EQ(fk.status, Status::kOk);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(fk.q.t[k], t123[k], 1e-10);
  }
}

TEST(KinematicsTest, WarmStartConvergesFaster) {
  const SlaveGeometry g = ReferenceGeometry();
  std::mt19937_64 rng(3);
  const Configuration c = SampleConfiguration(g, rng);
  FkOptions warm;
  warm.warm_start = std::array<double, 3>{c.fk.q.t[0] + 1e-4, c.fk.q.t[1] - 1e-4,
                                          c.fk.q.t[2]};
  const FkSolution<double> fw = SolveFk(g, c.l, c.t6, c.m5, c.m6, warm);
  ASSERT_EQ(fw.status, Status::kOk);
  EXPECT_LT(fw.iterations, c.fk.iterations);
  EXPECT_LE(fw.iterations, 3);
}

TEST(KinematicsTest, ExactLegModelRoundTrips) {
  const SlaveGeometry g = ReferenceGeometry();
  std::mt19937_64 rng(11);
  IkOptions ik_options;
  ik_options.legs = LegModel::kExact;
  FkOptions fk_options;
  fk_options.legs = LegModel::kExact;
  double max_screw = 0;
  for (int n = 0; n < 2000; ++n) {
    const Configuration c = SampleConfiguration(g, rng, LegModel::kExact);
    const IkSolution<double> ik = SolveIk(g, c.fk.X_FE, ik_options);
    ASSERT_EQ(ik.status, Status::kOk);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(ik.q.l[i], c.l[i], 1e-10);
      // The screw term is h th_l4: small but not zero away from zero config.
      max_screw = std::max(max_screw, std::abs(ik.legs[i].distance - ik.legs[i].length));
      EXPECT_NEAR(ik.legs[i].distance - ik.legs[i].length, g.h * ik.legs[i].th_l4, 1e-15);
    }
    const FkSolution<double> fk = SolveFk(g, ik.q.l, ik.q.t[5], ik.q.m5, ik.q.m6, fk_options);
    ASSERT_EQ(fk.status, Status::kOk);
    double angle;
    EXPECT_LT(PoseError(fk.X_FE, c.fk.X_FE, &angle), 1e-9);
    EXPECT_LT(angle, 1e-9);
  }
  EXPECT_GT(max_screw, 1e-6);  // the exact model differs from the approximation
  EXPECT_LT(max_screw, 1e-3);
}

TEST(KinematicsTest, ExactLegModelAtZeroConfigurationHasNoScrewTurn) {
  const SlaveGeometry g = ReferenceGeometry();
  const auto legs = SolveLegs(g, {0.0, 0.0, 0.0}, LegModel::kExact);
  for (const auto& leg : legs) {
    EXPECT_TRUE(leg.ok);
    EXPECT_NEAR(leg.th_l1, 0.0, 1e-12);
    EXPECT_NEAR(leg.th_l2, 0.0, 1e-12);
    EXPECT_NEAR(leg.th_l4, 0.0, 1e-12);
    EXPECT_NEAR(leg.th_l5, 0.0, 1e-12);
    EXPECT_DOUBLE_EQ(leg.length, leg.distance);
  }
}

TEST(KinematicsTest, MillirobotMatchesSerialEquivalent) {
  const SlaveGeometry g = ReferenceGeometry();
  std::mt19937_64 rng(5);
  for (int n = 0; n < 500; ++n) {
    const Configuration c = SampleConfiguration(g, rng);
    const MillirobotSolution<double> ms = SolveMillirobotIk(c.fk.X_FE);
    ASSERT_EQ(ms.status, Status::kOk);
    const Pose<double> X = MillirobotFk(ms.m123, ms.m4, ms.m5, ms.m6);
    EXPECT_LT((X.p - c.fk.X_FE.p).norm(), 1e-12);
    EXPECT_LT(RotationDistance(X.R, c.fk.X_FE.R), 1e-12);
  }
}

TEST(KinematicsTest, EnumerationHasOneFeasibleBranchAndAllSolveThePose) {
  const SlaveGeometry g = ReferenceGeometry();
  std::mt19937_64 rng(13);
  for (int n = 0; n < 200; ++n) {
    const Configuration c = SampleConfiguration(g, rng);
    const auto all = EnumerateIk(g, c.fk.X_FE);
    ASSERT_GE(all.size(), 2u);
    int feasible = 0;
    for (const IkSolution<double>& s : all) {
      if (s.status == Status::kOk) {
        ++feasible;
        ExpectJointsNear(s.q, SolveIk(g, c.fk.X_FE).q, 1e-12);
      }
      // Every branch that got through the serial chain reproduces the pose.
      if (s.status == Status::kOk || s.status == Status::kBranchOutOfRange) {
        if (s.branch.t45 < 0) continue;
        const Pose<double> X = ChainFk(g, s.q.t, s.q.m5, s.q.m6);
        EXPECT_LT((X.p - c.fk.X_FE.p).norm(), 1e-9);
        EXPECT_LT(RotationDistance(X.R, c.fk.X_FE.R), 1e-9);
      }
    }
    EXPECT_EQ(feasible, 1);
  }
}

// ---- The IK's specialised subproblems against the generic ones -----------

// Same number of solutions, in the same order: the generic subproblems lose
// digits near their tangent cases (sqrt of a difference), so the values only
// agree loosely; the residual checks below hold the specialised ones to
// round-off.
template <typename A, typename B>
void ExpectSameBranches(const A& fast, const B& generic, bool two_angles) {
  ASSERT_EQ(fast.count, generic.count);
  for (int k = 0; k < generic.count; ++k) {
    EXPECT_NEAR(fast.sin1[k], generic.sin1[k], 1e-6) << "solution " << k;
    EXPECT_NEAR(fast.cos1[k], generic.cos1[k], 1e-6) << "solution " << k;
    if (!two_angles) continue;
    EXPECT_NEAR(fast.sin2[k], generic.sin2[k], 1e-6) << "solution " << k;
    EXPECT_NEAR(fast.cos2[k], generic.cos2[k], 1e-6) << "solution " << k;
  }
}

TEST(KinematicsSubproblemTest, SpecialisedSubproblemsSolveTheirEquationsInTheGenericOrder) {
  const SlaveGeometry g = ReferenceGeometry();
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY(),
                        z = Eigen::Vector3d::UnitZ(), o = Eigen::Vector3d::Zero();
  const Eigen::Vector3d p_h0(g.d2, 0, g.d1), pivot(0, 0, g.d1);
  int two = 0;
  for (int n = 0; n < 2000; ++n) {
    SCOPED_TRACE("sample " + std::to_string(n));
    {
      SCOPED_TRACE("t3");  // distances inside and beyond the reach
      const double reach = g.d1 + g.d2;
      const double dist = n % 50 == 0 ? reach * (1.0 + 1e-3)
                                      : reach * (0.05 + 0.95 * std::abs(u(rng)));
      const auto s3 = internal::HolderDistanceSp3(g, dist * dist);
      ExpectSameBranches(s3, Subproblem3(y, pivot, p_h0, o, dist, kSubproblemTolerance, false),
                         false);
      for (int k = 0; k < s3.count; ++k) {
        const Eigen::Vector3d r = pivot + RotY(s3.sin1[k], s3.cos1[k]) * (p_h0 - pivot);
        EXPECT_NEAR(r.norm(), dist, 1e-14);
      }
    }
    {
      SCOPED_TRACE("t12");  // p in the xz plane, q = Rz(a) Ry(b) p
      const Eigen::Vector3d p(0.3 * u(rng), 0, 0.3 * u(rng));
      const bool on_axis = n % 100 == 1;
      const Eigen::Vector3d q = on_axis ? Eigen::Vector3d(0, 0, p.norm())
                                        : Eigen::Vector3d(RotZ(3.0 * u(rng)) * RotY(3.0 * u(rng)) * p);
      const auto s12 = internal::StageSp2(p.x(), p.z(), q);
      if (on_axis) {
        EXPECT_EQ(s12.count, 1);
        EXPECT_TRUE(s12.degenerate);
      } else {
        ExpectSameBranches(s12, Subproblem2(z, y, o, p, q, kSubproblemTolerance, false), true);
      }
      for (int k = 0; k < s12.count; ++k) {
        const Eigen::Vector3d r = RotZ(s12.sin1[k], s12.cos1[k]) * RotY(s12.sin2[k], s12.cos2[k]) * p;
        EXPECT_LT((r - q).norm(), 1e-15);
      }
      two += s12.count == 2;
    }
    {
      SCOPED_TRACE("t45");  // v = Rx(a) Ry(b) (0, 0, -d1), from p_h0
      const Eigen::Vector3d w(0, 0, -g.d1);
      const bool tangent = n % 100 == 2;  // th_t5 = -pi/2
      const Eigen::Vector3d v = tangent ? Eigen::Vector3d(g.d1, 0, 0)
                                        : Eigen::Vector3d(RotX(3.0 * u(rng)) * RotY(3.0 * u(rng)) * w);
      const auto s45 = internal::HolderSp2(g.d1, v);
      ExpectSameBranches(s45, Subproblem2(x, y, p_h0, Eigen::Vector3d(p_h0 + w),
                                          Eigen::Vector3d(p_h0 + v), kSubproblemTolerance, false),
                         true);
      EXPECT_EQ(s45.count, tangent ? 1 : 2);
      for (int k = 0; k < s45.count; ++k) {
        const Eigen::Vector3d r = RotX(s45.sin1[k], s45.cos1[k]) * RotY(s45.sin2[k], s45.cos2[k]) * w;
        EXPECT_LT((r - v).norm(), 1e-15);
      }
    }
    {
      SCOPED_TRACE("millirobot");  // both SP2 solutions, in the generic order
      const bool straight = n % 100 == 3;  // yaw 0
      const Pose<double> X_FE = MillirobotFk<double>(
          {0.5 * u(rng), 0.5 * u(rng), 0.5 * u(rng)}, 0.05 + 0.1 * std::abs(u(rng)),
          straight ? 0.0 : 1.5 * u(rng), 3.0 * u(rng));
      const Eigen::Vector3d pe = -(X_FE.R.transpose() * X_FE.p);
      const auto generic =
          Subproblem2(z, Eigen::Vector3d(-x), o, Eigen::Vector3d(0, 0, pe.norm()), pe, 1e-7, false);
      ASSERT_EQ(generic.count, straight ? 1 : 2);
      for (int k = 0; k < generic.count; ++k) {
        const MillirobotSolution<double> ms = SolveMillirobotIk(X_FE, k, false);
        ASSERT_EQ(ms.count, generic.count);
        EXPECT_NEAR(ms.m6, std::atan2(generic.sin1[k], generic.cos1[k]), 1e-6);
        EXPECT_NEAR(ms.m5, std::atan2(generic.sin2[k], generic.cos2[k]), 1e-6);
        EXPECT_EQ(ms.yaw_singular, straight);
        // Same wrist pose through the serial equivalent.
        const MillirobotSolution<double> full = SolveMillirobotIk(X_FE, k, true);
        const Pose<double> X = MillirobotFk(full.m123, full.m4, full.m5, full.m6);
        EXPECT_LT((X.p - X_FE.p).norm(), 1e-15);
        EXPECT_LT(RotationDistance(X.R, X_FE.R), 1e-14);
      }
    }
  }
  EXPECT_GT(two, 1900);
}

// ---- Every status is reachable -------------------------------------------

class StatusTest : public ::testing::Test {
 protected:
  SlaveGeometry g_ = ReferenceGeometry();
  // A pose of the zero-configuration family: straight down, insertion m4,
  // wrist bent by yaw about x_F, rolled by roll.
  Pose<double> Straight(double m4, double yaw = 0.5, double roll = 0.0) const {
    return MillirobotFk<double>({0.0, 0.0, 0.0}, m4, yaw, roll);
  }
};

TEST_F(StatusTest, Ok) { EXPECT_EQ(SolveIk(g_, Straight(0.15)).status, Status::kOk); }

TEST_F(StatusTest, InvalidInput) {
  Pose<double> X = Straight(0.15);
  X.p.x() = std::nan("");
  EXPECT_EQ(SolveIk(g_, X).status, Status::kInvalidInput);
  EXPECT_EQ(SolveFk(g_, {0.4, std::nan(""), 0.4}, 0.0, 0.5, 0.0).status,
            Status::kInvalidInput);
}

TEST_F(StatusTest, WristAtPort) {
  EXPECT_EQ(SolveIk(g_, Pose<double>::Identity()).status, Status::kWristAtPort);
}

TEST_F(StatusTest, OutOfReach) {
  // Insertion beyond the holder-to-wrist distance plus the stage's reach.
  EXPECT_EQ(SolveIk(g_, Straight(1.5)).status, Status::kOutOfReach);
}

TEST_F(StatusTest, BranchOutOfRange) {
  // The wrist above the port (negative true insertion): only the mirror
  // solution exists, through far-off branches of the gross stage.
  const Pose<double> X = Pose<double>::Make(Eigen::Matrix3d::Identity(),
                                            Eigen::Vector3d(0, 0, 0.08));
  EXPECT_EQ(SolveIk(g_, X).status, Status::kBranchOutOfRange);
}

TEST_F(StatusTest, LegStrokeExceeded) {
  // Deep insertion pulls the holder down: legs shorter than the stroke.
  const IkSolution<double> s = SolveIk(g_, Straight(0.28));
  EXPECT_EQ(s.status, Status::kLegStrokeExceeded);
  EXPECT_LT(std::min({s.legs[0].distance, s.legs[1].distance, s.legs[2].distance}), 0.33);
}

TEST_F(StatusTest, YawOutOfRange) {
  EXPECT_EQ(SolveIk(g_, Straight(0.15, 2.0)).status, Status::kYawOutOfRange);
}

TEST_F(StatusTest, RollOutOfRange) {
  EXPECT_EQ(SolveIk(g_, Straight(0.15, 0.5, 2.8)).status, Status::kRollOutOfRange);
  IkOptions no_limits;
  no_limits.check_limits = false;
  EXPECT_EQ(SolveIk(g_, Straight(0.15, 0.5, 2.8), no_limits).status, Status::kOk);
}

TEST_F(StatusTest, GrossRotationOutOfRange) {
  SlaveGeometry g = g_;
  g.t6_limits = {-0.1, 0.1};
  const Pose<double> X = ChainFk<double>(g, {0, 0, 0, 0, 0, 1.0}, 0.5, 0.0);
  EXPECT_EQ(SolveIk(g, X).status, Status::kGrossRotationOutOfRange);
  EXPECT_EQ(SolveFk(g_, {0.4, 0.4, 0.4}, 7.0, 0.5, 0.0).status,
            Status::kGrossRotationOutOfRange);
}

TEST_F(StatusTest, NoConvergence) {
  FkOptions options;
  options.max_iterations = 1;
  EXPECT_EQ(SolveFk(g_, {0.36, 0.44, 0.40}, 0.0, 0.5, 0.0, options).status,
            Status::kNoConvergence);
  // Leg lengths no configuration can have.
  EXPECT_EQ(SolveFk(g_, {0.05, 0.9, 0.05}, 0.0, 0.5, 0.0).status, Status::kNoConvergence);
}

TEST_F(StatusTest, SingularLegJacobian) {
  // All three legs attached on the b3 axis: th_b3 moves none of them.
  SlaveGeometry g = g_;
  for (auto& a : g.p_BoA_B) a = Eigen::Vector3d(0, 0, g.d3);
  EXPECT_EQ(SolveFk(g, {0.4, 0.4, 0.4}, 0.0, 0.5, 0.0).status, Status::kSingular);
}

TEST_F(StatusTest, WordsRoundTrip) {
  for (int k = 0; k <= static_cast<int>(Status::kSingular); ++k) {
    const Status s = static_cast<Status>(k);
    EXPECT_EQ(StatusFromWord(StatusWord(s)), s);
  }
  EXPECT_FALSE(StatusFromWord("fine").has_value());
}

TEST_F(StatusTest, YawSingularityIsFlaggedAndSplitContinuously) {
  const IkSolution<double> s = SolveIk(g_, Straight(0.15, 0.0, 0.0));
  EXPECT_EQ(s.status, Status::kOk);
  EXPECT_TRUE(s.yaw_singular);
  SlaveJoints<double> previous = s.q;
  previous.t[5] = 0.7;
  previous.m6 = 0.9;  // t6 - m6 = -0.2
  const Pose<double> X = ChainFk<double>(g_, s.q.t, 0.0, 0.0);  // t6 - m6 = t6
  IkOptions options;
  options.previous = &previous;
  const IkSolution<double> c = SolveIk(g_, X, options);
  EXPECT_TRUE(c.yaw_singular);
  // Same difference as the pose demands, split evenly from the previous.
  EXPECT_NEAR(WrapToPi(c.q.t[5] - c.q.m6 - s.q.t[5]), 0.0, 1e-12);
  EXPECT_NEAR(c.q.t[5] - previous.t[5], -(c.q.m6 - previous.m6), 1e-12);
  const Pose<double> Xc = ChainFk(g_, c.q.t, c.q.m5, c.q.m6);
  EXPECT_LT((Xc.p - X.p).norm(), 1e-12);
  EXPECT_LT(RotationDistance(Xc.R, X.R), 1e-9);
}

// ---- Jet derivatives against central finite differences ------------------

// The 12 joints the IK returns, as a vector.
template <typename T>
std::array<T, 12> Flatten(const SlaveJoints<T>& q) {
  return {q.l[0], q.l[1], q.l[2], q.t[0], q.t[1], q.t[2],
          q.t[3], q.t[4], q.t[5], q.m4,   q.m5,   q.m6};
}

// X_FE perturbed by delta (3 Euler angles, 3 translations).
template <typename T>
Pose<T> Perturb(const Pose<double>& X0, const std::array<T, 6>& d) {
  const Pose<T> X = X0.cast<T>();
  return Pose<T>::Make(Mat3<T>(X.R * RotX(d[0]) * RotY(d[1]) * RotZ(d[2])),
                       Vec3<T>(X.p + Vec3<T>(d[3], d[4], d[5])));
}

TEST(KinematicsDerivativeTest, IkJetMatchesFiniteDifferencesInPose) {
  using J6 = ceres::Jet<double, 6>;
  const SlaveGeometry g = ReferenceGeometry();
  std::mt19937_64 rng(17);
  for (LegModel model : {LegModel::kApproximate, LegModel::kExact}) {
    IkOptions options;
    options.legs = model;
    for (int n = 0; n < 50; ++n) {
      const Configuration c = SampleConfiguration(g, rng);
      std::array<J6, 6> d;
      for (int k = 0; k < 6; ++k) d[k] = J6(0.0, k);
      const IkSolution<J6> sj = SolveIk(g.Cast<J6>(), Perturb(c.fk.X_FE, d), options);
      ASSERT_EQ(sj.status, Status::kOk);
      const auto qj = Flatten(sj.q);
      for (int k = 0; k < 6; ++k) {
        const double h = 1e-6;
        std::array<double, 6> dp{}, dm{};
        dp[k] = h;
        dm[k] = -h;
        const auto qp = Flatten(SolveIk(g, Perturb(c.fk.X_FE, dp), options).q);
        const auto qm = Flatten(SolveIk(g, Perturb(c.fk.X_FE, dm), options).q);
        for (int j = 0; j < 12; ++j) {
          const double fd = WrapToPi(qp[j] - qm[j]) / (2 * h);
          EXPECT_NEAR(qj[j].v[k], fd, 2e-6 * (1 + std::abs(fd)))
              << "joint " << j << " input " << k << " sample " << n;
        }
      }
    }
  }
}

// Geometry perturbation: d1, d2, d3, d4, A_1.x, B_2.y, p_BF.z.
template <typename T>
SlaveGeometryT<T> PerturbGeometry(const SlaveGeometry& g0, const std::array<T, 7>& d) {
  SlaveGeometryT<T> g = g0.Cast<T>();
  g.d1 += d[0];
  g.d2 += d[1];
  g.d3 += d[2];
  g.d4 += d[3];
  g.p_BoA_B[0].x() += d[4];
  g.p_BoU_B[1].y() += d[5];
  g.X_BF.p.z() += d[6];
  return g;
}

TEST(KinematicsDerivativeTest, IkAndFkJetsMatchFiniteDifferencesInGeometry) {
  using J7 = ceres::Jet<double, 7>;
  const SlaveGeometry g = ReferenceGeometry();
  std::mt19937_64 rng(19);
  for (int n = 0; n < 30; ++n) {
    const Configuration c = SampleConfiguration(g, rng);
    std::array<J7, 7> d;
    for (int k = 0; k < 7; ++k) d[k] = J7(0.0, k);
    const SlaveGeometryT<J7> gj = PerturbGeometry(g, d);
    const auto qj = Flatten(SolveIk(gj, c.fk.X_FE.cast<J7>()).q);
    std::array<J7, 3> lj{J7(c.l[0]), J7(c.l[1]), J7(c.l[2])};
    const FkSolution<J7> fj = SolveFk(gj, lj, J7(c.t6), J7(c.m5), J7(c.m6));
    ASSERT_EQ(fj.status, Status::kOk);
    for (int k = 0; k < 7; ++k) {
      const double h = 1e-7;
      std::array<double, 7> dp{}, dm{};
      dp[k] = h;
      dm[k] = -h;
      const SlaveGeometry gp = PerturbGeometry(g, dp), gm = PerturbGeometry(g, dm);
      const auto qp = Flatten(SolveIk(gp, c.fk.X_FE).q);
      const auto qm = Flatten(SolveIk(gm, c.fk.X_FE).q);
      for (int j = 0; j < 12; ++j) {
        const double fd = WrapToPi(qp[j] - qm[j]) / (2 * h);
        EXPECT_NEAR(qj[j].v[k], fd, 1e-5 * (1 + std::abs(fd))) << "ik joint " << j << " param " << k;
      }
      const FkSolution<double> fp = SolveFk(gp, c.l, c.t6, c.m5, c.m6);
      const FkSolution<double> fm = SolveFk(gm, c.l, c.t6, c.m5, c.m6);
      for (int r = 0; r < 3; ++r) {
        const double fdp = (fp.X_FE.p[r] - fm.X_FE.p[r]) / (2 * h);
        EXPECT_NEAR(fj.X_FE.p[r].v[k], fdp, 1e-5 * (1 + std::abs(fdp))) << "fk p" << r;
        for (int s = 0; s < 3; ++s) {
          const double fdr = (fp.X_FE.R(r, s) - fm.X_FE.R(r, s)) / (2 * h);
          EXPECT_NEAR(fj.X_FE.R(r, s).v[k], fdr, 1e-5 * (1 + std::abs(fdr)));
        }
      }
    }
  }
}

TEST(KinematicsDerivativeTest, FkJetMatchesFiniteDifferencesInJoints) {
  using J6 = ceres::Jet<double, 6>;
  const SlaveGeometry g = ReferenceGeometry();
  std::mt19937_64 rng(23);
  for (LegModel model : {LegModel::kApproximate, LegModel::kExact}) {
    FkOptions options;
    options.legs = model;
    for (int n = 0; n < 50; ++n) {
      const Configuration c = SampleConfiguration(g, rng, model);
      const double x0[6] = {c.l[0], c.l[1], c.l[2], c.t6, c.m5, c.m6};
      J6 x[6];
      for (int k = 0; k < 6; ++k) x[k] = J6(x0[k], k);
      const FkSolution<J6> fj =
          SolveFk(g.Cast<J6>(), {x[0], x[1], x[2]}, x[3], x[4], x[5], options);
      ASSERT_EQ(fj.status, Status::kOk);
      for (int k = 0; k < 6; ++k) {
        const double h = 1e-7;
        double xp[6], xm[6];
        std::copy(x0, x0 + 6, xp);
        std::copy(x0, x0 + 6, xm);
        xp[k] += h;
        xm[k] -= h;
        const auto fp = SolveFk(g, {xp[0], xp[1], xp[2]}, xp[3], xp[4], xp[5], options);
        const auto fm = SolveFk(g, {xm[0], xm[1], xm[2]}, xm[3], xm[4], xm[5], options);
        for (int r = 0; r < 3; ++r) {
          const double fdp = (fp.X_FE.p[r] - fm.X_FE.p[r]) / (2 * h);
          EXPECT_NEAR(fj.X_FE.p[r].v[k], fdp, 1e-6 * (1 + std::abs(fdp)));
          for (int s = 0; s < 3; ++s) {
            const double fdr = (fp.X_FE.R(r, s) - fm.X_FE.R(r, s)) / (2 * h);
            EXPECT_NEAR(fj.X_FE.R(r, s).v[k], fdr, 1e-6 * (1 + std::abs(fdr)));
          }
        }
        const double fd4 = (fp.q.m4 - fm.q.m4) / (2 * h);
        EXPECT_NEAR(fj.q.m4.v[k], fd4, 1e-6 * (1 + std::abs(fd4)));
      }
    }
  }
}

}  // namespace
}  // namespace rtw
