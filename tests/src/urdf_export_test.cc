#include "rtwin/src/urdf_export.h"

#include <random>

#include <gtest/gtest.h>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/frames.hpp>
#include <kdl_parser/kdl_parser.hpp>
#include <urdf_parser/urdf_parser.h>

#include "rtwin/src/kinematics.h"

namespace rtw {
namespace {

TEST(UrdfExportTest, ParsesWithUrdfdomWithTheGeometryLimits) {
  const SlaveGeometry g = ReferenceGeometry();
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(MillirobotUrdf(g));
  ASSERT_NE(model, nullptr);
  EXPECT_EQ(model->getRoot()->name, "fulcrum");
  for (const char* j : {"m1", "m2", "m3", "m4", "m5", "m6"}) {
    ASSERT_NE(model->getJoint(j), nullptr) << j;
  }
  // urdfdom's exporter prints limits with 6 significant digits.
  EXPECT_NEAR(model->getJoint("m5")->limits->upper, g.m5_limits.hi, 1e-5);
  EXPECT_NEAR(model->getJoint("m6")->limits->lower, g.m6_limits.lo, 1e-5);
  EXPECT_EQ(model->getJoint("m4")->type, urdf::Joint::PRISMATIC);
}

// One algorithm against another: KDL's FK of the exported chain equals our
// serial-equivalent FK, and so X_FE of the full kinematics.
TEST(UrdfExportTest, KdlChainReproducesTheMillirobotKinematics) {
  const SlaveGeometry g = ReferenceGeometry();
  KDL::Tree tree;
  ASSERT_TRUE(kdl_parser::treeFromString(MillirobotUrdf(g), tree));
  KDL::Chain chain;
  ASSERT_TRUE(tree.getChain("fulcrum", "wrist_center", chain));
  ASSERT_EQ(chain.getNrOfJoints(), 6u);
  KDL::ChainFkSolverPos_recursive fk(chain);
  std::mt19937_64 rng(29);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int n = 0; n < 500; ++n) {
    const std::array<double, 3> m123{0.5 * u(rng), 0.5 * u(rng), 3.0 * u(rng)};
    const double m4 = 0.1 + 0.05 * u(rng), m5 = 0.8 + 0.7 * u(rng), m6 = 2.0 * u(rng);
    KDL::JntArray q(6);
    q(0) = m123[0];
    q(1) = m123[1];
    q(2) = m123[2];
    q(3) = m4;
    q(4) = m5;
    q(5) = m6;
    KDL::Frame f;
    ASSERT_GE(fk.JntToCart(q, f), 0);
    const Pose<double> X = MillirobotFk(m123, m4, m5, m6);
    for (int r = 0; r < 3; ++r) {
      EXPECT_NEAR(f.p(r), X.p[r], 1e-12);
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(f.M(r, c), X.R(r, c), 1e-12);
    }
    // And our IK recovers the same serial joints.
    const MillirobotSolution<double> ms = SolveMillirobotIk(X);
    EXPECT_NEAR(ms.m4, m4, 1e-12);
    EXPECT_NEAR(ms.m5, std::abs(m5), 1e-9);
  }
}

}  // namespace
}  // namespace rtw
