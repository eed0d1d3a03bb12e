#include "rtwin/media/workspace.h"

#include <gtest/gtest.h>

#include "rtwin/src/base/errors.h"
#include "rtwin/src/kinematics.h"
#include "rtwin/twin/model.h"
#include "tests/test_support.h"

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

// The cloud as meshes: two geoms of 12 vertices and 20 faces a point, no
// contacts, and a still of it that is not the scene without it.
TEST(WorkspaceTest, CloudIsTwoMeshGeoms) {
  const std::vector<WorkspacePoint> points = {
      {Eigen::Vector3d(0, 0, 0.2), true}, {Eigen::Vector3d(0.01, 0, 0.2), true},
      {Eigen::Vector3d(0.02, 0, 0.2), false}};
  char error[512] = "";
  twin::SpecPtr spec(mj_parseXML((testing::kMjcf + "scene_training_box.xml").c_str(), nullptr,
                                 error, sizeof error));
  ASSERT_TRUE(spec) << error;
  AddWorkspaceCloud(spec.get(), points, 0.0025);
  const twin::ModelPtr m = twin::CompileSpec(spec.get(), "cloud");
  const int in_cone = mj_name2id(m.get(), mjOBJ_GEOM, "workspace_in_cone");
  const int reachable = mj_name2id(m.get(), mjOBJ_GEOM, "workspace_reachable");
  ASSERT_GE(in_cone, 0);
  ASSERT_GE(reachable, 0);
  EXPECT_EQ(m->mesh_vertnum[m->geom_dataid[in_cone]], 24);
  EXPECT_EQ(m->mesh_facenum[m->geom_dataid[in_cone]], 40);
  EXPECT_EQ(m->mesh_facenum[m->geom_dataid[reachable]], 20);
  EXPECT_EQ(m->geom_contype[in_cone] | m->geom_conaffinity[in_cone], 0);
}

TEST(WorkspaceTest, StillAndBadOptions) {
  WorkspaceOptions o;
  o.scene = testing::kMjcf + "scene_bimanual.xml";
  o.samples = 5;
  o.width = 96;
  o.height = 72;
  o.out = testing::TempPath("workspace_still.png");
  const WorkspaceResult r = RenderWorkspace(o);
  EXPECT_GT(r.points, 10);
  EXPECT_EQ(r.frames, 1);
  EXPECT_EQ(r.width, 96);
  o.samples = 3;
  RTW_EXPECT_THROWS_MESSAGE(RenderWorkspace(o), OptionError, R"(^samples: must be in \[4, 60\])");
  o.samples = 5;
  o.arm = "middle";
  RTW_EXPECT_THROWS_MESSAGE(RenderWorkspace(o), OptionError, "^arm: expected left or right");
}

}  // namespace
}  // namespace rtw::media
