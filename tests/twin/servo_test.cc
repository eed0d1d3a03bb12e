#include "rtwin/twin/servo.h"

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "rtwin/src/workspace_sampling.h"
#include "rtwin/twin/model.h"
#include "rtwin/twin/simulation.h"
#include "tests/test_support.h"

namespace rtw::twin {
namespace {

using testing::kMjcf;

ActuatedJoints FromIk(const SlaveJoints<double>& q, double grip) { return ActuatedFromIk(q, grip); }

// True when the arm at the IK solution for `c` touches itself (the links
// collide; the servo cannot reach such a pose).
bool SelfCollides(const mjModel* m, mjData* scratch, const ArmBinding& arm,
                  const SlaveGeometry& g, const Configuration& c) {
  std::vector<double> q(m->qpos0, m->qpos0 + m->nq);
  if (FullQpos(m, scratch, arm, g, FromIk(SolveIk(g, c.fk.X_FE).q, 0.004), q.data()) !=
      Status::kOk) {
    return true;
  }
  mju_copy(scratch->qpos, q.data(), m->nq);
  mj_forward(m, scratch);
  for (int i = 0; i < scratch->ncon; ++i) {
    if (scratch->contact[i].dist < 0) return true;
  }
  return false;
}

// Servo from home to 20 random poses (free of self-collision) under gravity:
// the settled wrist centre matches the analytic FK of the command, and the
// loops stay closed.
TEST(ServoTest, SettlesOnTheAnalyticForwardKinematics) {
  ModelPtr m = LoadModel(kMjcf + "rtw_arm.xml");
  const ArmBinding arm = BindArm(m.get(), "");
  const SlaveGeometry g = GeometryFromModel(m.get(), arm);
  const Pose<double> X_WB = BaseInWorld(m.get(), arm);
  DataPtr d = MakeData(m.get());
  DataPtr scratch = MakeData(m.get());
  std::mt19937_64 rng(43);
  double worst_p = 0, worst_r = 0, worst_eq = 0;
  int colliding = 0;
  for (int n = 0; n < 20; ++n) {
    Configuration c = SampleConfiguration(g, rng);
    while (SelfCollides(m.get(), scratch.get(), arm, g, c)) {
      ++colliding;
      c = SampleConfiguration(g, rng);
    }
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
  std::printf("settled: worst position %.3g m, angle %.3g rad, equality %.3g (%d sampled poses "
              "self-colliding, skipped)\n",
              worst_p, worst_r, worst_eq, colliding);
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
  w.period = 0.001;
  Heartbeat(&w, 0.0);
  EXPECT_FALSE(WatchdogExpired(&w, 0.005));
  EXPECT_FALSE(WatchdogExpired(&w, 0.010));  // ten silent periods are tolerated
  EXPECT_TRUE(WatchdogExpired(&w, 0.011));   // the eleventh trips
  EXPECT_TRUE(w.tripped);
  Heartbeat(&w, 0.02);  // a late beat does not re-enable the power
  EXPECT_FALSE(WatchdogExpired(&w, 0.021));
  EXPECT_TRUE(w.tripped);
  EXPECT_DOUBLE_EQ(w.tripped_at, 0.011);
}

// The timeout counts whole periods whatever the rounding of accumulated
// times: a beat at 0.1 + 3e-17 s and checks at sums of 0.001 trip on the same
// period as exact times would.
TEST(ServoTest, WatchdogCountsWholePeriods) {
  for (double timeout : {0.001, 0.003, 0.0025, 0.010}) {
    Watchdog w;
    w.timeout = timeout;
    w.period = 0.001;
    const int n = TimeoutPeriods(w);
    EXPECT_EQ(n, static_cast<int>(std::ceil(timeout / 0.001 - 1e-9)));
    double t = 0;
    for (int k = 0; k < 100; ++k) t += 0.001;  // 0.1 with rounding error
    Heartbeat(&w, t);
    int tripped_after = -1;
    for (int k = 1; k <= n + 2 && tripped_after < 0; ++k) {
      t += 0.001;
      if (WatchdogExpired(&w, t)) tripped_after = k;
    }
    EXPECT_EQ(tripped_after, n + 1) << "timeout " << timeout;
  }
}

// Full actuator effort into each limit, no servo: the limit holds within
// 2 deg (rotations) or 1 mm (slides) of the MJCF range.
TEST(ServoTest, JointLimitsHoldAgainstFullActuatorEffort) {
  ModelPtr m = LoadModel(kMjcf + "rtw_arm.xml");
  DataPtr d = MakeData(m.get());
  const int key = mj_name2id(m.get(), mjOBJ_KEY, "home");
  struct Push {
    const char* joint;
    std::vector<std::pair<const char*, double>> ctrl;
    bool upper;
  };
  const std::vector<Push> pushes = {
      {"wrist_yaw", {{"wrist_motor1", 0.25}, {"wrist_motor2", 0.25}}, true},
      {"wrist_roll", {{"wrist_motor1", -0.25}, {"wrist_motor2", 0.25}}, true},
      {"wrist_roll", {{"wrist_motor1", 0.25}, {"wrist_motor2", -0.25}}, false},
      {"jaw_left", {{"wrist_motor3", 0.1}}, true},
      {"gross_rotation", {{"gross_rotation", 0.5}}, true},
      {"leg1", {{"leg1", 200}}, true},
      {"leg1", {{"leg1", -200}}, false}};
  for (const Push& p : pushes) {
    mj_resetDataKeyframe(m.get(), d.get(), key);
    for (int k = 0; k < 2000; ++k) {
      for (const auto& [name, u] : p.ctrl) d->ctrl[RequireId(m.get(), mjOBJ_ACTUATOR, name)] = u;
      StepChecked(m.get(), d.get());
    }
    const int j = RequireId(m.get(), mjOBJ_JOINT, p.joint);
    const double q = d->qpos[m->jnt_qposadr[j]];
    const double beyond = p.upper ? q - m->jnt_range[2 * j + 1] : m->jnt_range[2 * j] - q;
    const double tolerance = m->jnt_type[j] == mjJNT_HINGE ? 2 * kPi / 180 : 1e-3;
    EXPECT_LT(beyond, tolerance) << p.joint << (p.upper ? " upper" : " lower");
    std::printf("%s %s: %.3g %s beyond the limit\n", p.joint, p.upper ? "upper" : "lower",
                m->jnt_type[j] == mjJNT_HINGE ? beyond * 180 / kPi : beyond * 1e3,
                m->jnt_type[j] == mjJNT_HINGE ? "deg" : "mm");
  }
}

// Commands beyond the ranges (yaw 132 deg, roll 200 deg, grip 20 mm) are
// clamped: the servo settles at the limits, within 2 deg / 1 mm.
TEST(ServoTest, CommandsBeyondTheRangesAreClampedToThem) {
  ModelPtr m = LoadModel(kMjcf + "rtw_arm.xml");
  const ArmBinding arm = BindArm(m.get(), "");
  const SlaveGeometry g = GeometryFromModel(m.get(), arm);
  DataPtr d = MakeData(m.get());
  mj_resetDataKeyframe(m.get(), d.get(), mj_name2id(m.get(), mjOBJ_KEY, "home"));
  const ActuatedJoints home = ActuatedFromQpos(arm, d->qpos);
  ActuatedJoints beyond = home;
  beyond.m5 = 132 * kPi / 180;
  beyond.m6 = 200 * kPi / 180;
  beyond.grip = 0.020;
  ActuatedJoints clamped = beyond;
  EXPECT_EQ(ClampToRanges(m.get(), arm, &clamped), (1 << 4) | (1 << 5) | (1 << 6));
  EXPECT_NEAR(clamped.m5, kPi / 2, 1e-9);
  EXPECT_NEAR(clamped.m6, 135 * kPi / 180, 1e-9);
  EXPECT_NEAR(clamped.grip, 0.012, 1e-12);
  ActuatedJoints inside = home;
  EXPECT_EQ(ClampToRanges(m.get(), arm, &inside), 0);
  ArmTrajectory traj;
  traj.samples.push_back({0.0, home});
  traj.samples.push_back({0.5, beyond});
  SimulationOptions options;
  options.duration = 1.5;
  Simulate(m.get(), d.get(), {arm}, {g}, {traj}, options, [](const ArmStepRecord&) {});
  const ActuatedJoints q = ActuatedFromQpos(arm, d->qpos);
  EXPECT_NEAR(q.m5, kPi / 2, 2 * kPi / 180);
  EXPECT_NEAR(q.m6, 135 * kPi / 180, 2 * kPi / 180);
  EXPECT_NEAR(q.grip, 0.012, 1e-3);
  std::printf("settled: yaw %.2f deg, roll %.2f deg, grip %.2f mm\n", q.m5 * 180 / kPi,
              q.m6 * 180 / kPi, q.grip * 1e3);
}

// Power cut while holding a pose: the self-locking lead screws keep every leg
// within 1 mm for 1 s.
TEST(ServoTest, LegsHoldAfterAPowerCut) {
  ModelPtr m = LoadModel(kMjcf + "rtw_arm.xml");
  const ArmBinding arm = BindArm(m.get(), "");
  const SlaveGeometry g = GeometryFromModel(m.get(), arm);
  DataPtr d = MakeData(m.get());
  std::mt19937_64 rng(59);
  for (int n = 0; n < 3; ++n) {
    const Configuration c = SampleConfiguration(g, rng);
    mj_resetData(m.get(), d.get());
    ArmTrajectory traj;
    traj.samples.push_back({0.0, ActuatedFromQpos(arm, d->qpos)});
    traj.samples.push_back({1.0, FromIk(SolveIk(g, c.fk.X_FE).q, 0.004)});
    SimulationOptions options;
    options.duration = 2.5;
    options.loop.heartbeat_stop_at = 1.3;  // holding the pose
    options.loop.watchdog_timeout = 0.005;
    std::array<double, 3> at_cut{};
    double worst = 0;
    double cut = -1;
    Simulate(m.get(), d.get(), {arm}, {g}, {traj}, options, [&](const ArmStepRecord& r) {
      if (r.heartbeat_ok) return;
      if (cut < 0) {
        cut = r.t;
        for (int i = 0; i < 3; ++i) at_cut[i] = d->qpos[arm.q_leg[i]];
      }
      if (r.t <= cut + 1.0) {
        for (int i = 0; i < 3; ++i) worst = std::max(worst, std::abs(d->qpos[arm.q_leg[i]] - at_cut[i]));
      }
    });
    ASSERT_GT(cut, 0);
    EXPECT_LT(worst, 1e-3) << "configuration " << n;
    std::printf("power cut: legs moved at most %.3g mm in 1 s\n", worst * 1e3);
  }
}

// The gravity feed-forward alone holds the arm: with the lead-screw friction
// taken out and no feedback, the efforts GravityFeedForward gives keep the tip
// within 0.1 mm for 0.2 s. And the servo with it holds home within 0.2 mm
// from its first step.
TEST(ServoTest, GravityFeedForwardHoldsTheArm) {
  ModelPtr m = LoadModel(kMjcf + "rtw_arm.xml");
  const ArmBinding arm = BindArm(m.get(), "");
  const SlaveGeometry g = GeometryFromModel(m.get(), arm);
  for (int v = 0; v < m->nv; ++v) m->dof_frictionloss[v] = 0;
  DataPtr d = MakeData(m.get());
  mj_resetDataKeyframe(m.get(), d.get(), mj_name2id(m.get(), mjOBJ_KEY, "home"));
  mj_forward(m.get(), d.get());
  const Eigen::Vector3d tip0(d->site_xpos + 3 * arm.site_tip);
  const std::array<double, 7> u = GravityFeedForward(m.get(), d.get(), arm);
  EXPECT_GT(std::abs(u[0]) + std::abs(u[1]) + std::abs(u[2]), 1.0);  // legs carry the stage
  const int act[7] = {arm.act_leg[0], arm.act_leg[1], arm.act_leg[2], arm.act_t6,
                      arm.act_motor[0], arm.act_motor[1], arm.act_motor[2]};
  double drift = 0;
  for (int k = 0; k < 200; ++k) {
    for (int i = 0; i < 7; ++i) d->ctrl[act[i]] = u[i];
    StepChecked(m.get(), d.get());
    drift = std::max(drift, (Eigen::Vector3d(d->site_xpos + 3 * arm.site_tip) - tip0).norm());
  }
  std::printf("feed-forward alone: legs %.2f %.2f %.2f N; tip drift %.3g mm in 0.2 s\n", u[0],
              u[1], u[2], drift * 1e3);
  EXPECT_LT(drift, 1e-4);
  // The servo from home, friction restored: no start-up sag.
  ModelPtr m2 = LoadModel(kMjcf + "rtw_arm.xml");
  DataPtr d2 = MakeData(m2.get());
  mj_resetDataKeyframe(m2.get(), d2.get(), mj_name2id(m2.get(), mjOBJ_KEY, "home"));
  ArmTrajectory hold;
  hold.samples.push_back({0.0, ActuatedFromQpos(arm, d2->qpos)});
  SimulationOptions options;
  options.duration = 0.2;
  double sag = 0;
  Simulate(m2.get(), d2.get(), {arm}, {g}, {hold}, options, [&](const ArmStepRecord&) {
    sag = std::max(sag, (Eigen::Vector3d(d2->site_xpos + 3 * arm.site_tip) - tip0).norm());
  });
  std::printf("servo start: tip moved %.3g mm in 0.2 s\n", sag * 1e3);
  EXPECT_LT(sag, 2e-4);
}

}  // namespace
}  // namespace rtw::twin
