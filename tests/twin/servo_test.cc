#include "twin/servo.h"

#include <random>

#include <gtest/gtest.h>

#include "src/workspace_sampling.h"
#include "twin/model.h"
#include "twin/simulation.h"

namespace rtw::twin {
namespace {

const std::string kMjcf = std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/";

ActuatedJoints FromIk(const SlaveJoints<double>& q, double grip) {
  ActuatedJoints j;
  j.l = q.l;
  j.t6 = q.t[5];
  j.m5 = q.m5;
  j.m6 = q.m6;
  j.grip = grip;
  return j;
}

// Servo from home to 20 random poses under gravity: the settled wrist centre
// matches the analytic FK of the command, and the loops stay closed.
TEST(ServoTest, SettlesOnTheAnalyticForwardKinematics) {
  ModelPtr m = LoadModel(kMjcf + "rtw_arm.xml");
  const ArmBinding arm = BindArm(m.get(), "");
  const SlaveGeometry g = GeometryFromModel(m.get(), arm);
  const Pose<double> X_WB = BaseInWorld(m.get(), arm);
  DataPtr d = MakeData(m.get());
  std::mt19937_64 rng(43);
  double worst_p = 0, worst_r = 0, worst_eq = 0;
  for (int n = 0; n < 20; ++n) {
    const Configuration c = SampleConfiguration(g, rng);
    mj_resetData(m.get(), d.get());
    ArmTrajectory traj;
    traj.samples.push_back({0.0, ActuatedFromQpos(arm, d->qpos)});
    traj.samples.push_back({1.0, FromIk(SolveIk(g, c.fk.X_FE).q, 0.004)});
    SimulationOptions options;
    options.duration = 2.5;
    Pose<double> last;
    const SimulationSummary s = Simulate(m.get(), d.get(), {arm}, {g}, {traj}, options,
                                         [&](const ArmStepRecord& r) { last = r.X_WE; });
    worst_eq = std::max(worst_eq, s.max_equality_residual);
    const Pose<double> X_W_E = X_WB * g.X_BF * c.fk.X_FE;
    worst_p = std::max(worst_p, (last.p - X_W_E.p).norm());
    worst_r = std::max(worst_r, RotationDistance(last.R, X_W_E.R));
  }
  EXPECT_LT(worst_p, 0.5e-3);
  EXPECT_LT(worst_r, 0.5 * kPi / 180);
  EXPECT_LT(worst_eq, 1e-4);
  RecordProperty("worst_position_m", std::to_string(worst_p));
  RecordProperty("worst_angle_rad", std::to_string(worst_r));
  RecordProperty("worst_equality", std::to_string(worst_eq));
  std::printf("settled: worst position %.3g m, angle %.3g rad, equality %.3g\n", worst_p,
              worst_r, worst_eq);
}

TEST(ServoTest, HeartbeatLossCutsPowerWithinOnePeriodAndTheArmRests) {
  ModelPtr m = LoadModel(kMjcf + "rtw_arm.xml");
  const ArmBinding arm = BindArm(m.get(), "");
  const SlaveGeometry g = GeometryFromModel(m.get(), arm);
  DataPtr d = MakeData(m.get());
  std::mt19937_64 rng(47);
  const Configuration c = SampleConfiguration(g, rng);
  ArmTrajectory traj;
  traj.samples.push_back({0.0, ActuatedFromQpos(arm, d->qpos)});
  traj.samples.push_back({2.0, FromIk(SolveIk(g, c.fk.X_FE).q, 0.004)});
  SimulationOptions options;
  options.duration = 3.0;
  options.loop.heartbeat_stop_at = 0.8;  // mid-motion
  options.loop.watchdog_timeout = 0.001;
  double cut_at = -1;
  double max_ctrl_after = 0;
  const SimulationSummary s = Simulate(m.get(), d.get(), {arm}, {g}, {traj}, options,
                                       [&](const ArmStepRecord& r) {
                                         if (!r.heartbeat_ok) {
                                           if (cut_at < 0) cut_at = r.t;
                                           for (int i = 0; i < m->nu; ++i) {
                                             max_ctrl_after = std::max(max_ctrl_after,
                                                                       std::abs(d->ctrl[i]));
                                           }
                                         }
                                       });
  ASSERT_TRUE(s.watchdog_tripped);
  // Tripped within one control period of the timeout after the last beat.
  EXPECT_LE(s.watchdog_tripped_at, 0.8 + options.loop.watchdog_timeout + 2 * m->opt.timestep);
  EXPECT_EQ(max_ctrl_after, 0.0);
  // At rest by the end: no joint moving.
  double speed = 0;
  for (int i = 0; i < m->nv; ++i) speed = std::max(speed, std::abs(d->qvel[i]));
  EXPECT_LT(speed, 1e-3);
}

TEST(ServoTest, WatchdogTripsOnceAndStaysTripped) {
  Watchdog w;
  w.timeout = 0.01;
  Heartbeat(&w, 0.0);
  EXPECT_FALSE(WatchdogExpired(&w, 0.005));
  EXPECT_TRUE(WatchdogExpired(&w, 0.0101));
  EXPECT_TRUE(w.tripped);
  Heartbeat(&w, 0.02);  // a late beat does not re-enable the power
  EXPECT_FALSE(WatchdogExpired(&w, 0.021));
  EXPECT_TRUE(w.tripped);
  EXPECT_DOUBLE_EQ(w.tripped_at, 0.0101);
}

}  // namespace
}  // namespace rtw::twin
