#include "rtwin/src/demo_trajectory.h"

#include <gtest/gtest.h>

#include "rtwin/src/kinematics.h"

namespace rtw {
namespace {

TEST(DemoTrajectoryTest, SampledSmoothAndMostlyReachable) {
  const SlaveGeometry g = ReferenceGeometry();
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    const auto traj = DemoWristTrajectory(g, arm, 10.0, 100.0);
    ASSERT_EQ(traj.size(), 1001u);
    EXPECT_DOUBLE_EQ(traj.back().t, 10.0);
    int ok = 0;
    double max_step = 0;
    for (std::size_t k = 0; k < traj.size(); ++k) {
      if (k > 0) max_step = std::max(max_step, (traj[k].X.p - traj[k - 1].X.p).norm());
      IkOptions options;
      options.check_limits = false;
      ok += SolveIk(g, traj[k].X, options).status == Status::kOk;
    }
    EXPECT_EQ(ok, 1001) << ArmName(arm) << ": kinematically reachable everywhere";
    EXPECT_LT(max_step, 0.002) << "hand speed below 0.2 m/s";
  }
}

TEST(DemoTrajectoryTest, NeedleDriveExceedsTheAsBuiltYaw) {
  // The thesis finding the demo illustrates: driving a needle needs more
  // yaw than the as-built 90 deg for some of the motion.
  const SlaveGeometry g = ReferenceGeometry();
  int yaw_out = 0;
  for (const TimedPose& s : DemoWristTrajectory(g, Arm::kRight)) {
    yaw_out += SolveIk(g, s.X).status == Status::kYawOutOfRange;
  }
  EXPECT_GT(yaw_out, 0);
}

}  // namespace
}  // namespace rtw
