#include "media/workspace.h"

#include <gtest/gtest.h>

#include "src/kinematics.h"

namespace rtw::media {
namespace {

TEST(WorkspaceTest, PointsAreReachableAndTheConeSubsetGrowsWithTheAngle) {
  const SlaveGeometry g = ReferenceGeometry();
  const Pose<double> X_WB;  // identity: world = base
  const auto narrow = GrossStageWorkspace(g, X_WB, 8, Eigen::Vector3d(1, 0, 0), 0.0);
  const auto wide = GrossStageWorkspace(g, X_WB, 8, Eigen::Vector3d(1, 0, 0), kPi);
  ASSERT_GT(narrow.size(), 100u);
  ASSERT_EQ(narrow.size(), wide.size());
  int n_narrow = 0, n_wide = 0;
  for (std::size_t i = 0; i < wide.size(); ++i) {
    n_narrow += narrow[i].in_cone;
    n_wide += wide[i].in_cone;
    // Each point is a wrist centre the IK reaches with the legs in stroke.
    const Pose<double> X_FE = Pose<double>::Make(Eigen::Matrix3d::Identity(),
                                                 g.X_BF.inverse() * wide[i].p_W);
    const MillirobotSolution<double> ms = SolveMillirobotIk(X_FE);
    EXPECT_GT(ms.m4, 0.0);
  }
  EXPECT_EQ(n_wide, static_cast<int>(wide.size()));
  EXPECT_LT(n_narrow, n_wide) << "pointing along +x needs more than the yaw range";
}

}  // namespace
}  // namespace rtw::media
