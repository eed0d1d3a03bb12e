// ReadJointTrajectories (regressions): samples far in the future used to make
// `sim` and `render --joints` run for ever; negative times ran 0 steps.
#include "rtwin/twin/simulation.h"

#include <gtest/gtest.h>

#include "rtwin/src/base/errors.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"
#include "tests/test_support.h"

namespace rtw::twin {
namespace {

using rtw::testing::WriteTemp;

class TrajectoryReaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    model_ = LoadModel(std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/rtw_arm.xml");
    arms_ = {BindArm(model_.get(), "")};
  }
  std::vector<ArmTrajectory> Read(const std::string& name, const std::string& rows) {
    double t_end = 0;
    return ReadJointTrajectories(WriteTemp(name, "t,arm,l1,l2,l3,t6,m5,m6,grip\n" + rows), arms_,
                                 &t_end);
  }
  ModelPtr model_;
  std::vector<ArmBinding> arms_;
};

TEST_F(TrajectoryReaderTest, TimesAreBounded) {
  const std::string row = ",left,0.2,0.2,0.2,0,0,0,0\n";
  EXPECT_EQ(Read("traj_ok.csv", "0" + row + "1.5" + row)[0].samples.size(), 2u);
  RTW_EXPECT_THROWS_MESSAGE(Read("traj_far.csv", "0" + row + "1e6" + row), InputError,
                            "traj_far\\.csv:3:1: column 't': time 1e\\+06 s is beyond the longest "
                            "simulated run \\(3600 s\\)");
  RTW_EXPECT_THROWS_MESSAGE(Read("traj_gap.csv", "0" + row + "100" + row), InputError,
                            "traj_gap\\.csv:3:1: column 't': 100 s after the previous sample of "
                            "this arm \\(at 0 s\\): gaps longer than 60 s are refused");
  RTW_EXPECT_THROWS_MESSAGE(Read("traj_neg.csv", "-2" + row + "-1" + row), InputError,
                            "traj_neg\\.csv:2:1: column 't': time -2 s is negative");
}

}  // namespace
}  // namespace rtw::twin
