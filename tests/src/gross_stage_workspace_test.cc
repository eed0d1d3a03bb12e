#include "rtwin/src/gross_stage_workspace.h"

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

#include "tests/test_support.h"

#include "rtwin/src/kinematics.h"

namespace rtw {
namespace {

// A wrist pose at p_F with the shaft through the port (z_E = -p / |p|, zero
// yaw); the rotation about the shaft is arbitrary.
Pose<double> ShaftPose(const Eigen::Vector3d& p_F) {
  const Eigen::Vector3d z = -p_F.normalized();
  const Eigen::Vector3d x = z.unitOrthogonal();
  Eigen::Matrix3d R;
  R << x, z.cross(x), z;
  return Pose<double>::Make(R, p_F);
}

// The legs of the gross stage depend on the wrist centre alone (the shaft
// passes through the port): the IK of each point returns leg lengths on the
// sampling grid, inside the strokes.
TEST(GrossStageWorkspaceTest, EveryPointHasItsGridLegLengths) {
  const SlaveGeometry g = ReferenceGeometry();
  const Pose<double> X_WB = Pose<double>::Make(RotZ(0.3), Eigen::Vector3d(0.1, -0.2, 0.05));
  constexpr int kPerLeg = 5;
  const auto points = GrossStageWorkspace(g, X_WB, kPerLeg, Eigen::Vector3d(0, 0, -1), 0.0);
  ASSERT_GT(points.size(), 60u);
  ASSERT_LE(points.size(), static_cast<std::size_t>(kPerLeg * kPerLeg * kPerLeg));
  IkOptions options;
  options.check_limits = false;  // arbitrary roll about the shaft
  for (const WorkspacePoint& p : points) {
    const Eigen::Vector3d p_F = (X_WB * g.X_BF).inverse() * p.p_W;
    const IkSolution<double> ik = SolveIk(g, ShaftPose(p_F), options);
    ASSERT_EQ(ik.status, Status::kOk);
    for (int i = 0; i < 3; ++i) {
      const double step = (g.stroke[i].hi - g.stroke[i].lo) / (kPerLeg - 1);
      const double k = (ik.q.l[i] - g.stroke[i].lo) / step;
      EXPECT_NEAR(k, std::round(k), 1e-6) << "leg " << i + 1 << " off the grid";
      EXPECT_GE(ik.q.l[i], g.stroke[i].lo - 1e-9) << "leg " << i + 1;  // grid ends: round-off
      EXPECT_LE(ik.q.l[i], g.stroke[i].hi + 1e-9) << "leg " << i + 1;
    }
  }
}

TEST(GrossStageWorkspaceTest, ConeSubsetFollowsTheAxis) {
  const SlaveGeometry g = ReferenceGeometry();
  const Pose<double> X_WB;
  // Down the shaft (about -z of B at zero configuration): every point; a
  // horizontal axis needs more than the yaw range from most points.
  const auto down = GrossStageWorkspace(g, X_WB, 6, g.X_BF.R * Eigen::Vector3d(0, 0, -1), 0.0);
  const auto side = GrossStageWorkspace(g, X_WB, 6, Eigen::Vector3d(1, 0, 0), 0.0);
  ASSERT_EQ(down.size(), side.size());
  int n_down = 0, n_side = 0;
  for (std::size_t i = 0; i < down.size(); ++i) {
    EXPECT_EQ(down[i].p_W, side[i].p_W);
    n_down += down[i].in_cone;
    n_side += side[i].in_cone;
  }
  EXPECT_EQ(n_down, static_cast<int>(down.size()));
  EXPECT_LT(n_side, n_down);
  RTW_EXPECT_THROWS_MESSAGE(GrossStageWorkspace(g, X_WB, 1, Eigen::Vector3d(1, 0, 0), 0.0), std::invalid_argument,
      "GrossStageWorkspace: per_leg must be >= 2");
}

}  // namespace
}  // namespace rtw
