// The replay core on trajectories built from the forward kinematics, whose
// joint ranges, limit crossings, singular stretch and unreachable stretch are
// known in closed form.
#include "rtwin/replay/replay.h"

#include <cmath>
#include <functional>
#include <limits>

#include <gtest/gtest.h>

#include "rtwin/src/training_box.h"

namespace rtw::replay {
namespace {

constexpr double kRate = 100.0;

struct Design {
  std::vector<double> t;
  std::vector<std::array<double, 3>> l;
  std::vector<double> t6, m5, m6;
  std::vector<Pose<double>> X_FE;
};

// Samples joint functions at kRate over [0, duration] and maps them through
// the Newton FK (legs from small gross-stage angles).
Design Build(const SlaveGeometry& g, double duration,
             const std::function<double(double)>& t6, const std::function<double(double)>& m5,
             const std::function<double(double)>& m6) {
  Design d;
  const int n = static_cast<int>(std::lround(duration * kRate)) + 1;
  for (int i = 0; i < n; ++i) {
    const double t = i / kRate;
    const std::array<double, 3> t123{0.10 * std::sin(0.5 * t), 0.08 * std::cos(0.3 * t) - 0.05,
                                     0.12 * std::sin(0.2 * t + 1)};
    const auto legs = SolveLegs(g, t123, LegModel::kApproximate);
    const std::array<double, 3> l{legs[0].length, legs[1].length, legs[2].length};
    FkOptions fo;
    fo.check_limits = false;  // the designs cross limits on purpose
    const FkSolution<double> fk = SolveFk(g, l, t6(t), m5(t), m6(t), fo);
    EXPECT_EQ(fk.status, Status::kOk) << "t = " << t;
    d.t.push_back(t);
    d.l.push_back(l);
    d.t6.push_back(t6(t));
    d.m5.push_back(m5(t));
    d.m6.push_back(m6(t));
    d.X_FE.push_back(fk.X_FE);
  }
  return d;
}

SlaveGeometry NextGeneration() {
  SlaveGeometry g = ReferenceGeometry();
  ApplyLimitSet(LimitSet::kNextGeneration, &g);
  return g;
}

int Index(double t) { return static_cast<int>(std::lround(t * kRate)); }

// Yaw passes through 0 at t = 2 (the singularity), climbs past the
// next-generation limit of 135 deg around t = 7; roll crosses +pi; the wrist
// is moved out of reach for 8.5 <= t <= 9.
TEST(ReplayTest, KnownRangesAndSegments) {
  const SlaveGeometry g = NextGeneration();
  const auto m5 = [](double t) {
    if (t < 4) return 0.3 * std::abs(t - 2);
    if (t < 7) return 0.6 + 0.6 * (t - 4);
    return 2.4 - 0.6 * (t - 7);
  };
  Design d = Build(
      g, 10.0, [](double t) { return 1.0 * std::sin(2 * kPi * t / 10); }, m5,
      [](double t) { return 2.9 + 0.06 * t; });
  const int out0 = Index(8.5), out1 = Index(9.0);
  for (int i = out0; i <= out1; ++i) {
    d.X_FE[i].p += Eigen::Vector3d(1.0, 0, 0);
    ASSERT_EQ(SolveIk(g, d.X_FE[i]).status, Status::kOutOfReach);
  }
  // At t = 2 the wrist is exactly singular: only t6 - m6 is defined there.
  ASSERT_TRUE(SolveIk(g, d.X_FE[Index(2.0)]).yaw_singular);
  const ArmReplay r = ReplayPoses(g, d.t, d.X_FE, ReplayOptions{});
  const int n = static_cast<int>(d.t.size());
  const ArmStats& s = r.stats;
  EXPECT_EQ(s.samples, n);
  EXPECT_EQ(s.solved, n - (out1 - out0 + 1));

  // Ranges: exactly the designed ones over the solved samples.
  double lo[7], hi[7];
  std::fill(lo, lo + 7, std::numeric_limits<double>::infinity());
  std::fill(hi, hi + 7, -std::numeric_limits<double>::infinity());
  for (int i = 0; i < n; ++i) {
    if (i >= out0 && i <= out1) continue;
    const double v[6] = {d.l[i][0], d.l[i][1], d.l[i][2], d.t6[i], d.m5[i],
                         d.m6[i] + 2 * kPi * r.m6_turns};
    for (int j = 0; j < 6; ++j) {
      lo[j] = std::min(lo[j], v[j]);
      hi[j] = std::max(hi[j], v[j]);
    }
  }
  EXPECT_EQ(r.t6_turns, 0);
  for (int j = 0; j < 6; ++j) {
    EXPECT_NEAR(s.joints[j].min, lo[j], 1e-7) << JointName(j);
    EXPECT_NEAR(s.joints[j].max, hi[j], 1e-7) << JointName(j);
  }
  // Roll crossed +pi without a 2 pi jump: its range is the designed 0.6 rad
  // (2.9 at t = 0 to 3.5 at t = 10), not 2 pi - 0.6.
  EXPECT_NEAR(s.joints[static_cast<int>(Joint::kM6)].range(), 0.6, 1e-7);
  EXPECT_NEAR(s.joints[static_cast<int>(Joint::kM5)].min, 0.0, 1e-7);

  // Per sample: the unwrapped joints are the designed ones (the split at the
  // exact singularity keeps t6 - m6).
  for (int i = 0; i < n; ++i) {
    if (i >= out0 && i <= out1) {
      EXPECT_EQ(r.status[i], Status::kOutOfReach);
      EXPECT_TRUE(std::isnan(r.q[i].m5));
      continue;
    }
    EXPECT_NEAR(r.q[i].m5, d.m5[i], 1e-7) << i;
    const double m6 = d.m6[i] + 2 * kPi * r.m6_turns;
    EXPECT_NEAR(r.q[i].t[5] - r.q[i].m6, d.t6[i] - m6, 1e-6) << i;
    if (d.m5[i] > 1e-3) {
      EXPECT_NEAR(r.q[i].t[5], d.t6[i], 1e-5) << i;
      EXPECT_NEAR(r.q[i].m6, m6, 1e-5) << i;
    }
  }

  // Yaw beyond 135 deg: 0.6 + 0.6 (t - 4) > 3 pi / 4 for t in (6.927, 7.073).
  ASSERT_EQ(r.violations.size(), 1u);
  const Segment& v = r.violations[0];
  EXPECT_EQ(v.joint, "m5");
  EXPECT_DOUBLE_EQ(v.t_start, 6.93);
  EXPECT_DOUBLE_EQ(v.t_end, 7.07);
  EXPECT_EQ(v.samples, 15);
  EXPECT_NEAR(v.margin, 0.75 * kPi - 2.4, 1e-7);
  EXPECT_NEAR(v.worst, 2.4, 1e-7);
  EXPECT_EQ(s.within_limits, s.solved - 15);
  EXPECT_NEAR(s.reachable_fraction(), static_cast<double>(s.solved - 15) / n, 1e-15);
  EXPECT_NEAR(s.joints[static_cast<int>(Joint::kM5)].min_margin, 0.75 * kPi - 2.4, 1e-7);

  // Near the singularity (yaw < 10 deg): 0.3 |t - 2| < 10 deg for
  // |t - 2| < 0.5818.
  ASSERT_EQ(r.singular_segments.size(), 1u);
  const Segment& sg = r.singular_segments[0];
  EXPECT_EQ(sg.joint, "m5");
  EXPECT_DOUBLE_EQ(sg.t_start, 1.42);
  EXPECT_DOUBLE_EQ(sg.t_end, 2.58);
  EXPECT_EQ(sg.samples, 117);
  EXPECT_EQ(s.singular, 117);
  EXPECT_NEAR(sg.worst, 0.0, 1e-7);
  EXPECT_NEAR(sg.margin, -10.0 * kPi / 180, 1e-7);

  // Out of reach for 8.5 <= t <= 9.
  ASSERT_EQ(r.unreachable_segments.size(), 1u);
  const Segment& u = r.unreachable_segments[0];
  EXPECT_EQ(u.joint, "ik");
  EXPECT_EQ(u.status, "out_of_reach");
  EXPECT_DOUBLE_EQ(u.t_start, 8.5);
  EXPECT_DOUBLE_EQ(u.t_end, 9.0);
  EXPECT_EQ(u.samples, 51);
  // Smooth motion at joint speeds below the goals: nothing discontinuous.
  EXPECT_TRUE(r.discontinuities.empty());
  // Through the singularity once, without circling it: no winding, and the
  // ranges needed apart from the winding are the ranges.
  EXPECT_EQ(s.winding.turns, 0);
  EXPECT_EQ(s.winding.net_turns, 0);
  EXPECT_DOUBLE_EQ(s.needed_m6.range(), s.joints[static_cast<int>(Joint::kM6)].range());
  EXPECT_DOUBLE_EQ(s.needed_t6.range(), s.joints[static_cast<int>(Joint::kT6)].range());
}

// A trial that circles the tool axis 3.1 times at 3 deg of yaw (4 <= t <= 10):
// t6 and m6 wind together by 3.1 turns while the grasper's own roll,
// t6 - m6, moves by 0.6 rad only. The raw ranges hold the winding; the needed
// ranges shed its three whole turns (K counts them, docs/replay.md), and the
// winding is reported apart.
TEST(ReplayTest, WindingAtTheSingularityIsToldApartFromTheNeededRange) {
  const SlaveGeometry g = NextGeneration();
  const double near = 3.0 * kPi / 180;
  const auto m5 = [&](double t) {
    if (t < 3) return 0.8;
    if (t < 4) return 0.8 + (near - 0.8) * (t - 3);
    if (t < 10) return near;
    if (t < 11) return near + (0.8 - near) * (t - 10);
    return 0.8;
  };
  const double wound = 3.1 * 2 * kPi;
  // The common motion sigma = (t6 + m6) / 2 and the grasper roll phi = t6 - m6.
  const auto sigma = [&](double t) {
    return 0.2 + (t < 4 ? 0.0 : t < 10 ? wound * (t - 4) / 6 : wound);
  };
  const auto phi = [](double t) { return 0.6 + 0.3 * std::sin(2 * kPi * t / 14); };
  const Design d = Build(
      g, 14.0, [&](double t) { return sigma(t) + 0.5 * phi(t); }, m5,
      [&](double t) { return sigma(t) - 0.5 * phi(t); });
  const ArmReplay r = ReplayPoses(g, d.t, d.X_FE, ReplayOptions{});
  const ArmStats& s = r.stats;
  ASSERT_EQ(s.solved, s.samples);
  ASSERT_EQ(r.singular_segments.size(), 1u);
  // The raw roll range holds the 3.1 turns.
  const JointStats& m6 = s.joints[static_cast<int>(Joint::kM6)];
  EXPECT_GT(m6.range(), wound);
  EXPECT_GT(m6.range() * 180 / kPi, 1100);
  // Closed form of the needed values: the whole turns the common motion has
  // run since it came near the singularity (monotonic here, so the turn of
  // hysteresis changes nothing) come off both joints.
  Extent t6_needed, m6_needed;
  for (std::size_t i = 0; i < d.t.size(); ++i) {
    const double k = std::floor((sigma(d.t[i]) - 0.2) / (2 * kPi));
    t6_needed.Add(d.t6[i] - 2 * kPi * k);
    m6_needed.Add(d.m6[i] - 2 * kPi * k);
  }
  // One sample step of sigma (0.032 rad) of slack where a turn completes.
  const double step = wound / 600;
  EXPECT_NEAR(s.needed_m6.range(), m6_needed.range(), step + 1e-9);
  EXPECT_NEAR(s.needed_t6.range(), t6_needed.range(), step + 1e-9);
  EXPECT_LT(s.needed_m6.range(), 2 * kPi + 0.6 + step);
  EXPECT_LT(s.needed_m6.range(), m6.range() - 2 * (2 * kPi));
  EXPECT_EQ(s.winding.turns, 3);
  EXPECT_EQ(s.winding.net_turns, 3);
  EXPECT_NEAR(s.winding.rotation, wound, 1e-6);
  // The same trial wound the other way sheds the same turns, negative.
  const Design back = Build(
      g, 14.0, [&](double t) { return -sigma(t) + 0.5 * phi(t); }, m5,
      [&](double t) { return -sigma(t) - 0.5 * phi(t); });
  const ArmReplay rb = ReplayPoses(g, back.t, back.X_FE, ReplayOptions{});
  EXPECT_EQ(rb.stats.winding.turns, 3);
  EXPECT_EQ(rb.stats.winding.net_turns, -3);
  Extent m6_back;
  for (std::size_t i = 0; i < back.t.size(); ++i) {
    const double k = -std::floor((sigma(back.t[i]) - 0.2) / (2 * kPi));  // toward zero
    m6_back.Add(back.m6[i] - 2 * kPi * k);
  }
  EXPECT_NEAR(rb.stats.needed_m6.range(), m6_back.range(), step + 1e-9);
  // The winding is no change of the grasper's roll: far from the
  // singularity the same 3.1 turns of t6 alone are needed, not wound.
  const Design far = Build(
      g, 14.0, [&](double t) { return sigma(t) + 0.5 * phi(t); }, [](double) { return 0.8; },
      [&](double t) { return sigma(t) - 0.5 * phi(t); });
  const ArmReplay rf = ReplayPoses(g, far.t, far.X_FE, ReplayOptions{});
  EXPECT_EQ(rf.stats.winding.turns, 0);
  EXPECT_DOUBLE_EQ(rf.stats.needed_m6.range(), rf.stats.joints[static_cast<int>(Joint::kM6)].range());
}

TEST(ReplayTest, TurnOfMultiTurnJointsIsChosenToFitTheLimits) {
  const SlaveGeometry g = ReferenceGeometry();  // roll +-135 deg
  // Roll 3.0 -> 4.0 rad: outside +-135 deg as unwrapped from the first
  // principal value; one turn down, [-3.28, -2.28] rad, the end is inside.
  const Design d = Build(
      g, 4.0, [](double) { return 0.2; }, [](double) { return 0.9; },
      [](double t) { return 3.0 + 0.25 * t; });
  ReplayOptions fixed;
  fixed.choose_turns = false;
  const ArmReplay a = ReplayPoses(g, d.t, d.X_FE, fixed);
  const ArmReplay b = ReplayPoses(g, d.t, d.X_FE, ReplayOptions{});
  EXPECT_EQ(a.m6_turns, 0);
  EXPECT_EQ(a.stats.within_limits, 0);
  EXPECT_EQ(b.m6_turns, -1);
  // Inside when 4.0 - 2 pi + ... >= -135 deg: 3 + 0.25 t - 2 pi >= -0.75 pi.
  const double t_in = (2 * kPi - 0.75 * kPi - 3.0) / 0.25;
  const int expected = static_cast<int>(d.t.size()) - static_cast<int>(std::ceil(t_in * kRate - 1e-9));
  EXPECT_EQ(b.stats.within_limits, expected);
  EXPECT_NEAR(b.stats.joints[static_cast<int>(Joint::kM6)].min, 3.0 - 2 * kPi, 1e-7);
  ASSERT_EQ(b.violations.size(), 1u);
  EXPECT_EQ(b.violations[0].joint, "m6");
  EXPECT_DOUBLE_EQ(b.violations[0].t_start, 0.0);
}

TEST(ReplayTest, JumpsFasterThanTheWristFlagADiscontinuity) {
  const SlaveGeometry g = NextGeneration();
  // Roll steps by 1 rad between t = 0.99 and t = 1.00 (100 rad/s).
  const Design d = Build(
      g, 2.0, [](double) { return -0.3; }, [](double) { return 0.8; },
      [](double t) { return t < 0.995 ? 0.1 : 1.1; });
  const ArmReplay r = ReplayPoses(g, d.t, d.X_FE, ReplayOptions{});
  ASSERT_EQ(r.discontinuities.size(), 1u);
  const Segment& s = r.discontinuities[0];
  EXPECT_EQ(s.joint, "m6");
  EXPECT_DOUBLE_EQ(s.t_start, 0.99);
  EXPECT_DOUBLE_EQ(s.t_end, 1.0);
  EXPECT_NEAR(s.worst, 100.0, 1e-4);
  EXPECT_NEAR(s.margin, 540.0 * kPi / 180 - 100.0, 1e-4);
}

TEST(ReplayTest, NearbySegmentsMergeAndDistantOnesDoNot) {
  const SlaveGeometry g = ReferenceGeometry();  // yaw limit 90 deg
  // Yaw above 90 deg on [1, 1.5], [1.6, 2.0] (0.1 s apart) and [3, 3.5].
  const auto high = [](double t) {
    return (t >= 1 && t <= 1.5) || (t >= 1.6 && t <= 2.0) || (t >= 3 && t <= 3.5);
  };
  const Design d = Build(
      g, 4.0, [](double) { return 0.0; }, [&](double t) { return high(t) ? 1.7 : 1.4; },
      [](double) { return 0.0; });
  ReplayOptions o;
  o.max_speed_m5 = 1e9;  // the steps are not what this test is about
  const ArmReplay merged = ReplayPoses(g, d.t, d.X_FE, o);
  ASSERT_EQ(merged.violations.size(), 2u);
  EXPECT_DOUBLE_EQ(merged.violations[0].t_start, 1.0);
  EXPECT_DOUBLE_EQ(merged.violations[0].t_end, 2.0);
  EXPECT_EQ(merged.violations[0].samples, 51 + 41);
  EXPECT_DOUBLE_EQ(merged.violations[1].t_start, 3.0);
  o.merge_gap = 0;
  EXPECT_EQ(ReplayPoses(g, d.t, d.X_FE, o).violations.size(), 3u);
}

TEST(ReplayTest, ThreadsGiveTheSameResult) {
  const SlaveGeometry g = ReferenceGeometry();
  const Design d = Build(
      g, 30.0, [](double t) { return 2.5 * std::sin(t); },
      [](double t) { return 0.9 + 0.8 * std::sin(0.7 * t); },
      [](double t) { return 3.0 * std::cos(0.4 * t); });
  const ArmReplay a = ReplayPoses(g, d.t, d.X_FE, ReplayOptions{}, 1);
  std::atomic<std::int64_t> progress{0};
  const ArmReplay b = ReplayPoses(g, d.t, d.X_FE, ReplayOptions{}, 3, &progress);
  EXPECT_EQ(progress.load(), static_cast<std::int64_t>(d.t.size()));
  ASSERT_EQ(a.q.size(), b.q.size());
  for (std::size_t i = 0; i < a.q.size(); ++i) {
    ASSERT_EQ(a.status[i], b.status[i]);
    ASSERT_EQ(a.q[i].m6, b.q[i].m6);
    ASSERT_EQ(a.q[i].t[5], b.q[i].t[5]);
  }
  EXPECT_EQ(a.violations.size(), b.violations.size());
  EXPECT_EQ(a.stats.within_limits, b.stats.within_limits);
}

TEST(ReplayTest, IdleStretchesAreRemoved) {
  // Moving at 5 cm/s except for a 3 s rest on [2, 5] and a short 0.5 s pause
  // on [7, 7.5] (shorter than min_time).
  Stream s;
  s.name = "right";
  double x = 0;
  for (int i = 0; i <= 1000; ++i) {
    const double t = i / kRate;
    const bool still = (t > 2 && t <= 5) || (t > 7 && t <= 7.5);
    if (i > 0 && !still) x += 0.05 / kRate;
    s.t.push_back(t);
    s.X.push_back(Pose<double>::Make(RotZ(0.1), Eigen::Vector3d(x, 0, 0)));
  }
  IdleOptions o;
  o.speed = 0.005;
  std::vector<Segment> segments;
  const std::vector<bool> idle = IdleMask(s, o, &segments);
  ASSERT_EQ(segments.size(), 1u);
  // The 0.2 s differentiation window sees the motion up to ~0.1 s into the
  // rest; the 5 mm/s threshold is crossed 0.02 s before that.
  EXPECT_NEAR(segments[0].t_start, 2.08, 0.015);
  EXPECT_NEAR(segments[0].t_end, 4.92, 0.015);
  EXPECT_EQ(segments[0].status, "idle");
  std::int64_t count = 0;
  for (bool b : idle) count += b;
  EXPECT_EQ(count, segments[0].samples);
  EXPECT_FALSE(idle[Index(7.25)]);

  // Through ReplayStream: the idle samples leave the analysis.
  ResolvedArm arm;
  arm.active = true;
  arm.X_SF = PortFrameInTarget(Arm::kRight);
  arm.X_SX = Pose<double>::Translation(Eigen::Vector3d(0.0, 0.0, 0.02));
  arm.X_tool_E = Pose<double>::Translation(Eigen::Vector3d(0, 0, 0.05));
  ReplayOptions ro;
  ro.idle = o;
  const ArmReplay r = ReplayStream(ReferenceGeometry(), arm, s, ro);
  EXPECT_EQ(r.stats.recorded, 1001);
  EXPECT_EQ(r.stats.idle, count);
  EXPECT_EQ(r.stats.samples, 1001 - count);
  EXPECT_EQ(static_cast<std::int64_t>(r.t.size()), 1001 - count);
  ASSERT_EQ(r.idle_segments.size(), 1u);
}

TEST(ReplayTest, WristPosesComposeThePlacement) {
  ResolvedArm arm;
  arm.X_SF = PortFrameInTarget(Arm::kLeft);
  arm.X_SX = Pose<double>::Make(RotX(0.3), Eigen::Vector3d(0.01, -0.02, 0.03));
  arm.X_tool_E = Pose<double>::Make(RotY(0.2), Eigen::Vector3d(0, 0, 0.05));
  Stream s;
  s.t = {0.0};
  s.X = {Pose<double>::Make(RotZ(0.7), Eigen::Vector3d(0.02, 0.01, 0.0))};
  const Pose<double> X_FE = WristPoses(arm, s)[0];
  const Pose<double> expected = arm.X_SF.inverse() * arm.X_SX * s.X[0] * arm.X_tool_E;
  EXPECT_LT((X_FE.matrix() - expected.matrix()).norm(), 1e-15);
}

}  // namespace
}  // namespace rtw::replay
