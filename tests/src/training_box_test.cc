#include "rtwin/src/training_box.h"

#include <gtest/gtest.h>

#include "rtwin/src/kinematics.h"

namespace rtw {
namespace {

TEST(TrainingBoxTest, PortsAsInTheSetup) {
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    const Pose<double> X_SF = PortFrameInTarget(arm);
    EXPECT_NEAR(X_SF.p.norm(), 0.20, 1e-12);  // 20 cm from the target
    EXPECT_NEAR(std::abs(X_SF.p.x()), 0.10, 1e-12);
    EXPECT_NEAR(X_SF.p.z(), 0.1732, 1e-4);
    // Tool axis 30 deg from vertical, pointing at the target.
    EXPECT_NEAR(std::acos(X_SF.R.col(2).z()) * 180 / kPi, 30.0, 1e-9);
    EXPECT_LT((X_SF.R.transpose() * X_SF.R - Eigen::Matrix3d::Identity()).norm(), 1e-14);
  }
  EXPECT_NEAR((PortFrameInTarget(Arm::kLeft).p - PortFrameInTarget(Arm::kRight).p).norm(),
              0.20, 1e-12);
}

TEST(TrainingBoxTest, ZeroConfigurationPutsTheTipOnTheTarget) {
  const SlaveGeometry g = ReferenceGeometry();
  const auto legs = SolveLegs(g, {0.0, 0.0, 0.0}, LegModel::kApproximate);
  const FkSolution<double> fk =
      SolveFk(g, {legs[0].length, legs[1].length, legs[2].length}, 0.0, 0.0, 0.0);
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    const Pose<double> X_SB = BaseFrameInTarget(g, arm);
    const Pose<double> X_ST = X_SB * g.X_BF * TipPose(g, fk.X_FE);
    EXPECT_LT(X_ST.p.norm(), 1e-12) << ArmName(arm);
  }
}

}  // namespace
}  // namespace rtw
