// The stepping loop and its Controller seam: one call per control period,
// the servo, the watchdog's power cut, starting at rest, and no step past a
// MuJoCo warning.
#include "rtwin/twin/stepping_loop.h"

#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "rtwin/twin/model.h"
#include "rtwin/twin/simulation.h"
#include "tests/mujoco_warnings.h"
#include "tests/test_support.h"

namespace rtw::twin {
namespace {

using testing::kMjcf;

// Holds the start configuration and counts what the loop asks of it.
class CountingController : public Controller {
 public:
  explicit CountingController(ActuatedJoints hold) : hold_(hold) {}
  void Update(const mjModel* m, const mjData*, double t, std::span<ServoTarget> targets) override {
    EXPECT_EQ(targets.size(), 1u);
    if (updates_ > 0) {
      EXPECT_NEAR(t - last_t_, m->opt.timestep, 1e-12);
    }
    last_t_ = t;
    ++updates_;
    targets[0].position = hold_;
  }
  void AfterServo(const mjModel*, mjData* d, double) override {
    ++after_servo_;
    if (poison_) d->ctrl[0] = std::numeric_limits<double>::quiet_NaN();
    if (poison_force_) d->qfrc_applied[0] = std::numeric_limits<double>::quiet_NaN();
  }
  std::string StopRequest() const override { return updates_ >= stop_after_ ? "enough" : ""; }
  int updates_ = 0, after_servo_ = 0;
  bool poison_ = false;
  bool poison_force_ = false;
  int stop_after_ = std::numeric_limits<int>::max();

 private:
  ActuatedJoints hold_;
  double last_t_ = 0;
};

// The one-arm model at its home keyframe, with its binding and geometry.
struct SingleArm {
  ModelPtr model = LoadModel(kMjcf + "rtw_arm.xml");
  DataPtr data = MakeData(model.get());
  ArmBinding arm = BindArm(model.get(), "");
  SlaveGeometry geometry = GeometryFromModel(model.get(), arm);
  ActuatedJoints start() {
    mj_resetDataKeyframe(model.get(), data.get(), mj_name2id(model.get(), mjOBJ_KEY, "home"));
    return ActuatedFromQpos(arm, data->qpos);
  }
};

TEST(SteppingLoopTest, CallsTheControllerOncePerPeriodAndServoHoldsTheArm) {
  SingleArm a;
  const ActuatedJoints home = a.start();
  CountingController c(home);
  SteppingLoop loop(a.model.get(), a.data.get(), {a.arm}, &c);
  ASSERT_TRUE(loop.StartAtRest({a.geometry}, {home}).ok());
  loop.StepUntil(0.5);
  EXPECT_EQ(loop.steps(), static_cast<int>(std::lround(0.5 / a.model->opt.timestep)));
  EXPECT_EQ(c.updates_, loop.steps());
  EXPECT_EQ(c.after_servo_, loop.steps());
  EXPECT_NEAR(loop.time(), 0.5, 1e-9);
  // The servo holds the start: every leg within 0.1 mm.
  const ActuatedJoints now = ActuatedFromQpos(a.arm, a.data->qpos);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(now.l[i], home.l[i], 1e-4);
  EXPECT_FALSE(loop.watchdog().tripped);
}

TEST(SteppingLoopTest, WatchdogCutsThePowerAndTheControllerNoLongerCommands) {
  SingleArm a;
  const ActuatedJoints home = a.start();
  CountingController c(home);
  LoopOptions o;
  o.heartbeat_stop_at = 0.1;
  o.watchdog_timeout = 0.005;
  SteppingLoop loop(a.model.get(), a.data.get(), {a.arm}, &c, o);
  ASSERT_TRUE(loop.StartAtRest({a.geometry}, {home}).ok());
  loop.StepUntil(0.2);
  ASSERT_TRUE(loop.watchdog().tripped);
  EXPECT_NEAR(loop.watchdog().tripped_at - (a.data->time - loop.time()), 0.105, 0.0025);
  for (int i = 0; i < a.model->nu; ++i) EXPECT_EQ(a.data->ctrl[i], 0.0) << i;
  EXPECT_LT(c.after_servo_, c.updates_);
}

TEST(SteppingLoopTest, StartAtRestReportsTheUnreachableArm) {
  SingleArm a;
  ActuatedJoints far = a.start();
  far.l = {5.0, 5.0, 5.0};
  CountingController c(far);
  SteppingLoop loop(a.model.get(), a.data.get(), {a.arm}, &c);
  const StartStatus s = loop.StartAtRest({a.geometry}, {far});
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.arm, 0);
  EXPECT_NE(s.status, Status::kOk);
}

TEST(SteppingLoopTest, NeverStepsPastAMujocoWarning) {
  const testing::ExpectMujocoWarnings expected;  // the test raises them
  SingleArm a;
  const ActuatedJoints home = a.start();
  CountingController c(home);
  SteppingLoop loop(a.model.get(), a.data.get(), {a.arm}, &c);
  ASSERT_TRUE(loop.StartAtRest({a.geometry}, {home}).ok());
  loop.StepUntil(0.01);
  c.poison_ = true;
  RTW_EXPECT_THROWS_MESSAGE(loop.Step(), SimulationError,
      "at t = [-+0-9.eE]+ s: MuJoCo warning: bad ctrl \\(info 0, 1 time\\(s\\)\\)");
}

// A NaN force from a controller: MuJoCo warns of a bad qacc and resets the
// data (time 0 again). The loop keeps the fault with the time of the step
// that failed in its own clock, and the cause; it never steps again.
TEST(SteppingLoopTest, KeepsAFaultWithItsTimeAndCause) {
  const testing::ExpectMujocoWarnings expected;  // the test raises them
  SingleArm a;
  const ActuatedJoints home = a.start();
  CountingController c(home);
  SteppingLoop loop(a.model.get(), a.data.get(), {a.arm}, &c);
  ASSERT_TRUE(loop.StartAtRest({a.geometry}, {home}).ok());
  loop.StepUntil(0.05);
  ASSERT_EQ(loop.steps(), 50);
  EXPECT_FALSE(loop.fault().has_value());
  c.poison_force_ = true;
  RTW_EXPECT_THROWS_MESSAGE(loop.Step(), SimulationError, "^at t = 0\\.0510 s: MuJoCo warning: bad qacc");
  ASSERT_TRUE(loop.fault().has_value());
  EXPECT_NEAR(loop.fault()->time_s, 0.051, 1e-9);
  EXPECT_NE(loop.fault()->cause.find("MuJoCo warning: bad qacc"), std::string::npos) << loop.fault()->cause;
  EXPECT_EQ(loop.steps(), 50);
  const int updates = c.updates_;
  RTW_EXPECT_THROWS_MESSAGE(loop.Step(), SimulationError,
      "at t = [-+0-9.eE]+ s: MuJoCo warning: bad qacc \\(NaN or huge\\), simulation reset \\(info 0, 1 time\\(s\\)\\)");
  RTW_EXPECT_THROWS_MESSAGE(loop.Advance(), SimulationError,
      "at t = [-+0-9.eE]+ s: MuJoCo warning: bad qacc \\(NaN or huge\\), simulation reset \\(info 0, 1 time\\(s\\)\\)");
  EXPECT_EQ(c.updates_, updates);  // the controller is not asked again
  // A NaN command: MuJoCo's bad ctrl (no reset), at the loop's time too.
  SingleArm b;
  CountingController cb(b.start());
  SteppingLoop loop_b(b.model.get(), b.data.get(), {b.arm}, &cb);
  ASSERT_TRUE(loop_b.StartAtRest({b.geometry}, {b.start()}).ok());
  loop_b.StepUntil(0.02);
  cb.poison_ = true;
  RTW_EXPECT_THROWS_MESSAGE(loop_b.Step(), SimulationError,
      "at t = [-+0-9.eE]+ s: MuJoCo warning: bad ctrl \\(info 0, 1 time\\(s\\)\\)");
  ASSERT_TRUE(loop_b.fault().has_value());
  EXPECT_NEAR(loop_b.fault()->time_s, 0.021, 1e-9);
  EXPECT_NE(loop_b.fault()->cause.find("bad ctrl"), std::string::npos) << loop_b.fault()->cause;
}

// The run owns the loop: to its end, to the controller's stop request, or to a
// fault, each a status with its reason, time and message, never a throw.
TEST(SteppingLoopTest, RunReturnsWhyItStopped) {
  const testing::ExpectMujocoWarnings expected;  // the test raises them
  SingleArm a;
  const ActuatedJoints home = a.start();
  CountingController c(home);
  SteppingLoop loop(a.model.get(), a.data.get(), {a.arm}, &c);
  ASSERT_TRUE(loop.StartAtRest({a.geometry}, {home}).ok());
  int observed = 0;
  const RunStatus end = loop.Run(0.05, [&] { ++observed; });
  EXPECT_EQ(end.reason, StopReason::kReachedEnd);
  EXPECT_TRUE(end.reached_end());
  EXPECT_TRUE(end.message.empty());
  EXPECT_NEAR(end.time_s, 0.05, 1e-9);
  EXPECT_EQ(loop.steps(), 50);
  EXPECT_EQ(observed, 50);
  EXPECT_STREQ(StopReasonName(end.reason), "reached_end");

  c.stop_after_ = 60;
  const RunStatus stopped = loop.Run(1.0);
  EXPECT_EQ(stopped.reason, StopReason::kControllerStop);
  EXPECT_EQ(stopped.message, "enough");
  EXPECT_NEAR(stopped.time_s, 0.060, 1e-9);
  EXPECT_EQ(loop.steps(), 60);
  EXPECT_STREQ(StopReasonName(stopped.reason), "controller_stop");

  c.stop_after_ = std::numeric_limits<int>::max();
  c.poison_force_ = true;
  const RunStatus fault = loop.Run(1.0);
  EXPECT_EQ(fault.reason, StopReason::kFault);
  EXPECT_NEAR(fault.time_s, 0.061, 1e-9);  // the step that failed, in the loop's clock
  EXPECT_EQ(fault.message.rfind("at t = 0.0610 s: MuJoCo warning: bad qacc", 0), 0u) << fault.message;
  EXPECT_EQ(loop.steps(), 60);
  EXPECT_STREQ(StopReasonName(fault.reason), "fault");
  // A faulted loop runs no further.
  EXPECT_EQ(loop.Run(2.0).reason, StopReason::kFault);
  EXPECT_EQ(loop.steps(), 60);
}

TEST(SteppingLoopDeathTest, ABindingOfAnotherModelIsABug) {
  SingleArm a;
  ModelPtr other = LoadModel(kMjcf + "scene_bimanual.xml");
  DataPtr d = MakeData(other.get());
  CountingController c(a.start());
  EXPECT_DEATH(SteppingLoop(other.get(), d.get(), {a.arm}, &c), "arm binding of another model");
}

}  // namespace
}  // namespace rtw::twin
