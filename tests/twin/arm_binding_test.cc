#include "rtwin/twin/arm_binding.h"

#include <random>

#include <gtest/gtest.h>

#include "rtwin/src/workspace_sampling.h"
#include "rtwin/twin/model.h"
#include "tests/test_support.h"

namespace rtw::twin {
namespace {

using testing::kMjcf;

TEST(ArmBindingTest, GeometryFromModelReproducesTheReference) {
  for (const char* file : {"rtw_arm.xml", "scene_training_box.xml", "scene_bimanual.xml"}) {
    ModelPtr m = LoadModel(kMjcf + file);
    const auto prefixes = ArmPrefixes(m.get());
    ASSERT_FALSE(prefixes.empty());
    const SlaveGeometry ref = ReferenceGeometry();
    for (const std::string& p : prefixes) {
      const SlaveGeometry g = GeometryFromModel(m.get(), BindArm(m.get(), p));
      EXPECT_NEAR(g.d1, ref.d1, 1e-12) << file << " " << p;
      EXPECT_NEAR(g.d2, ref.d2, 1e-12);
      EXPECT_NEAR(g.d3, ref.d3, 1e-12);
      EXPECT_NEAR(g.d4, ref.d4, 1e-12);
      EXPECT_NEAR(g.h, ref.h, 1e-15);
      EXPECT_LT((g.X_BF.p - ref.X_BF.p).norm(), 1e-12);
      EXPECT_LT((g.X_BF.R - ref.X_BF.R).norm(), 1e-12);
      for (int i = 0; i < 3; ++i) {
        EXPECT_LT((g.p_BoA_B[i] - ref.p_BoA_B[i]).norm(), 1e-12) << "A" << i;
        EXPECT_LT((g.p_BoU_B[i] - ref.p_BoU_B[i]).norm(), 1e-12) << "U" << i;
        EXPECT_DOUBLE_EQ(g.stroke[i].lo, ref.stroke[i].lo);
        EXPECT_DOUBLE_EQ(g.stroke[i].hi, ref.stroke[i].hi);
      }
      EXPECT_NEAR(g.m5_limits.hi, ref.m5_limits.hi, 1e-9);
      EXPECT_NEAR(g.m6_limits.lo, ref.m6_limits.lo, 1e-9);
      EXPECT_NEAR(g.t6_limits.hi, ref.t6_limits.hi, 1e-9);
      EXPECT_NEAR(g.wrist_to_tip, ref.wrist_to_tip, 1e-12);
    }
  }
}

TEST(ArmBindingTest, MissingNamesAreReported) {
  ModelPtr m = LoadModel(kMjcf + "rtw_arm.xml");
  RTW_EXPECT_THROWS_MESSAGE(BindArm(m.get(), "left_"), std::invalid_argument,
                            "^model has no joint named 'left_t1'$");
}

// IK -> FullQpos -> mj_kinematics: MuJoCo's wrist_center equals the analytic
// FK and every equality constraint holds.
TEST(ArmBindingTest, FullQposIsKinematicallyConsistent) {
  ModelPtr m = LoadModel(kMjcf + "scene_bimanual.xml");
  DataPtr d = MakeData(m.get());
  DataPtr scratch = MakeData(m.get());
  std::mt19937_64 rng(41);
  std::uniform_real_distribution<double> grip(0.0, 0.01);
  double worst_p = 0, worst_r = 0, worst_eq = 0;
  for (const std::string& p : ArmPrefixes(m.get())) {
    const ArmBinding arm = BindArm(m.get(), p);
    const SlaveGeometry g = GeometryFromModel(m.get(), arm);
    const Pose<double> X_WB = BaseInWorld(m.get(), arm);
    for (int n = 0; n < 600; ++n) {
      const Configuration c = SampleConfiguration(g, rng);
      const IkSolution<double> ik = SolveIk(g, c.fk.X_FE);
      ASSERT_EQ(ik.status, Status::kOk);
      const ActuatedJoints j = ActuatedFromIk(ik.q, grip(rng));
      std::vector<double> q(m->qpos0, m->qpos0 + m->nq);
      ASSERT_EQ(FullQpos(m.get(), scratch.get(), arm, g, j, q.data()), Status::kOk);
      mju_copy(d->qpos, q.data(), m->nq);
      worst_eq = std::max(worst_eq, MaxEqualityResidual(m.get(), d.get()));
      const Pose<double> X_W_E = X_WB * g.X_BF * c.fk.X_FE;
      const int s = arm.site_wrist;
      Eigen::Matrix3d R;
      for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) R(r, k) = d->site_xmat[9 * s + 3 * r + k];
      worst_p = std::max(worst_p, (Eigen::Vector3d(d->site_xpos + 3 * s) - X_W_E.p).norm());
      worst_r = std::max(worst_r, RotationDistance(R, X_W_E.R));
    }
  }
  EXPECT_LT(worst_p, 1e-6);
  EXPECT_LT(worst_r, 1e-6);
  EXPECT_LT(worst_eq, 1e-6);
  RecordProperty("worst_position_m", std::to_string(worst_p));
  RecordProperty("worst_equality", std::to_string(worst_eq));
}

TEST(ArmBindingTest, CouplingIsNonDiagonalAndInvertible) {
  ModelPtr m = LoadModel(kMjcf + "rtw_arm.xml");
  const ArmBinding arm = BindArm(m.get(), "");
  for (int r = 0; r < 3; ++r) {
    int motors = 0;
    for (int k = 0; k < 3; ++k) motors += arm.coupling(r, k) != 0.0;
    EXPECT_GE(motors, 2) << "row " << r << " depends on one motor only";
  }
  const Eigen::Vector3d mot = MotorAngles(arm, 0.4, -0.3, 0.006);
  EXPECT_LT((arm.coupling * mot - Eigen::Vector3d(0.4, -0.3, 0.006)).norm(), 1e-15);
}

}  // namespace
}  // namespace rtw::twin
