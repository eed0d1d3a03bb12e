// The settings shared by `rtwin replay`, `rtwin ports` and the Python package
// (replay/setup.h): the limit rules, each setting's message in both naming
// styles, and ReplayTrials against the replay of each stream on its own.
#include "replay/setup.h"

#include <atomic>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "replay/synthetic_trial.h"
#include "tests/replay/test_util.h"

namespace rtw::replay {
namespace {

SlaveGeometry WithLimits(LimitSet set) {
  SlaveGeometry g = ReferenceGeometry();
  ApplyLimitSet(set, &g);
  return g;
}

void ExpectSameLimits(const SlaveGeometry& a, const SlaveGeometry& b) {
  EXPECT_EQ(a.m5_limits.lo, b.m5_limits.lo);
  EXPECT_EQ(a.m5_limits.hi, b.m5_limits.hi);
  EXPECT_EQ(a.m6_limits.lo, b.m6_limits.lo);
  EXPECT_EQ(a.m6_limits.hi, b.m6_limits.hi);
  EXPECT_EQ(a.t6_limits.lo, b.t6_limits.lo);
  EXPECT_EQ(a.t6_limits.hi, b.t6_limits.hi);
}

TEST(ReplaySetupTest, LimitRules) {
  const SlaveGeometry as_built = WithLimits(LimitSet::kAsBuilt);
  const SlaveGeometry next = WithLimits(LimitSet::kNextGeneration);
  ASSERT_NE(as_built.m5_limits.hi, next.m5_limits.hi);
  ReplaySettings settings;
  // The reference geometry: the as-built set, recorded in the placement.
  ReplaySetup s = MakeReplaySetup(std::nullopt, DefaultPlacement(), "(default)", settings,
                                  SettingNames::kCli);
  ExpectSameLimits(s.geometry, as_built);
  EXPECT_EQ(s.placement.limits, LimitSet::kAsBuilt);
  // A given geometry keeps its own limits.
  s = MakeReplaySetup(next, DefaultPlacement(), "(default)", settings, SettingNames::kCli);
  ExpectSameLimits(s.geometry, next);
  EXPECT_FALSE(s.placement.limits.has_value());
  // The placement's set applies; an explicit word overrides it.
  Placement p = DefaultPlacement();
  p.limits = LimitSet::kNextGeneration;
  s = MakeReplaySetup(std::nullopt, p, "p.json", settings, SettingNames::kCli);
  ExpectSameLimits(s.geometry, next);
  EXPECT_EQ(s.placement_source, "p.json");
  settings.limits = "as_built";
  s = MakeReplaySetup(next, p, "p.json", settings, SettingNames::kCli);
  ExpectSameLimits(s.geometry, as_built);
  EXPECT_EQ(s.placement.limits, LimitSet::kAsBuilt);
}

TEST(ReplaySetupTest, OptionsAndJobs) {
  ReplaySettings settings;
  settings.exact_legs = true;
  settings.singular_deg = 30;
  settings.idle_speed = 0.004;
  settings.idle_angular = 0.5;
  settings.idle_min_time = 2;
  settings.format = "jigsaws";
  settings.rate = 30;
  settings.jobs = 3;
  const ReplaySetup s = MakeReplaySetup(std::nullopt, DefaultPlacement(), "(default)", settings,
                                        SettingNames::kPython);
  EXPECT_EQ(s.options.legs, LegModel::kExact);
  EXPECT_DOUBLE_EQ(s.options.singular_threshold, 30 * kPi / 180);
  EXPECT_EQ(s.options.idle.speed, 0.004);
  EXPECT_EQ(s.options.idle.angular, 0.5);
  EXPECT_EQ(s.options.idle.min_time, 2);
  EXPECT_EQ(s.format, TrialFormat::kJigsaws);
  EXPECT_EQ(s.rate, 30);
  EXPECT_EQ(s.jobs, 3);
  settings.jobs = 0;
  EXPECT_GE(MakeReplaySetup(std::nullopt, DefaultPlacement(), "", settings, SettingNames::kCli).jobs,
            1);
}

TEST(ReplaySetupTest, JigsawsTrialsGetTheJigsawsPlacement) {
  const auto source = [](const std::string& format, const std::vector<std::string>& paths) {
    return DefaultPlacementFor(format, paths).source;
  };
  EXPECT_EQ(source("jigsaws", {"a.csv"}), kJigsawsPlacementSource);
  EXPECT_EQ(source("auto", {"x/Suturing_B001.txt", "Knot_Tying_C002.txt"}),
            kJigsawsPlacementSource);
  EXPECT_EQ(source("auto", {"x/Suturing_B001.txt", "trial.csv"}), "(default)");
  EXPECT_EQ(source("auto", {}), "(default)");
  EXPECT_EQ(source("rtwin", {"Suturing_B001.txt"}), "(default)");
  EXPECT_EQ(source("dlfd", {"Arm1_t.csv"}), "(default)");
  const Placement p = DefaultPlacementFor("jigsaws", {}).placement;
  EXPECT_LT((p.X_SX.R - JigsawsPlacement().X_SX.R).norm(), 1e-15);
  EXPECT_EQ(RTW_THROW_MESSAGE(DefaultPlacementFor("csv", {})),
            "unknown trial format 'csv' (expected auto, rtwin, jigsaws or dlfd)");
}

std::string Message(const ReplaySettings& settings, SettingNames names) {
  return RTW_THROW_MESSAGE(
      MakeReplaySetup(std::nullopt, DefaultPlacement(), "(default)", settings, names));
}

TEST(ReplaySetupTest, EachSettingIsNamedInItsStyle) {
  struct Case {
    void (*set)(ReplaySettings*);
    const char* cli;
    const char* python;
  };
  const Case cases[] = {
      {[](ReplaySettings* s) { s->singular_deg = 95; }, "--singular-deg 95: not in [0, 90]",
       "singular_deg 95: not in [0, 90]"},
      {[](ReplaySettings* s) { s->singular_deg = NAN; }, "--singular-deg nan: not in [0, 90]",
       "singular_deg nan: not in [0, 90]"},
      {[](ReplaySettings* s) { s->idle_speed = -1; }, "--idle-speed -1: not in [0, 10]",
       "idle_speed -1: not in [0, 10]"},
      {[](ReplaySettings* s) { s->idle_angular = 101; }, "--idle-angular 101: not in [0, 100]",
       "idle_angular 101: not in [0, 100]"},
      {[](ReplaySettings* s) { s->idle_min_time = -0.5; },
       "--idle-min-time -0.5: not in [0, 1000000]", "idle_min_time -0.5: not in [0, 1000000]"},
      {[](ReplaySettings* s) { s->rate = -3; }, "--rate must be positive", "rate must be positive"},
      {[](ReplaySettings* s) { s->jobs = -1; }, "--jobs must be >= 0 (0: all cores)",
       "jobs must be >= 0 (0: all cores)"},
      {[](ReplaySettings* s) { s->limits = "newest"; },
       "--limits 'newest': expected as_built or next_generation",
       "limits 'newest': expected as_built or next_generation"},
  };
  for (const Case& c : cases) {
    ReplaySettings settings;
    c.set(&settings);
    EXPECT_EQ(Message(settings, SettingNames::kCli), c.cli);
    EXPECT_EQ(Message(settings, SettingNames::kPython), c.python);
  }
  ReplaySettings settings;
  settings.format = "csvx";
  EXPECT_NE(Message(settings, SettingNames::kCli).find("csvx"), std::string::npos);
}

TEST(ReplaySetupTest, ReplayTrialsEqualsEachStreamOnItsOwn) {
  std::vector<Trial> trials;
  for (int k = 0; k < 3; ++k) {
    SynthOptions o;
    o.seed = 10 + k;
    o.target = 1 + 2 * k;
    o.duration = 30;
    o.rate = 20;
    trials.push_back(SynthesizeTrial(o).trial);
    trials.back().name = "t" + std::to_string(k);
  }
  ReplaySettings settings;
  settings.jobs = 1;
  const ReplaySetup one = MakeReplaySetup(std::nullopt, DefaultPlacement(), "(default)", settings,
                                          SettingNames::kCli);
  std::atomic<std::int64_t> done{0};
  const std::vector<TrialResult> a = ReplayTrials(one, trials, &done);
  EXPECT_EQ(done.load(), ReplaySampleCount(one, trials));
  EXPECT_EQ(done.load(), 3 * 2 * static_cast<std::int64_t>(trials[0].streams[0].t.size()));
  settings.jobs = 4;  // more threads than the six arm tasks: inside a trial
  const ReplaySetup many = MakeReplaySetup(std::nullopt, DefaultPlacement(), "(default)",
                                           settings, SettingNames::kCli);
  const std::vector<TrialResult> b = ReplayTrials(many, trials);
  ASSERT_EQ(a.size(), 3u);
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].name, trials[k].name);
    for (int arm = 0; arm < 2; ++arm) {
      const TrialArmResult& r = a[k].arms[arm];
      ASSERT_TRUE(r.placement.active);
      const ArmReplay direct = ReplayStream(one.geometry, r.placement,
                                            *trials[k].Find(r.placement.stream), one.options);
      ASSERT_EQ(r.replay.status, direct.status);
      ASSERT_EQ(b[k].arms[arm].replay.status, direct.status);
      for (std::size_t i = 0; i < direct.q.size(); ++i) {
        for (int c = 0; c < 3; ++c) {
          ASSERT_TRUE(r.replay.q[i].l[c] == direct.q[i].l[c] ||
                      (std::isnan(r.replay.q[i].l[c]) && std::isnan(direct.q[i].l[c])));
          ASSERT_TRUE(b[k].arms[arm].replay.q[i].l[c] == direct.q[i].l[c] ||
                      std::isnan(direct.q[i].l[c]));
        }
        ASSERT_TRUE(r.replay.q[i].m5 == direct.q[i].m5 || std::isnan(direct.q[i].m5));
      }
    }
  }
  const ReportSettings rs = MakeReportSettings(one, Shard{1, 3}, 9);
  EXPECT_EQ(rs.shard.index, 1);
  EXPECT_EQ(rs.shard.count, 3);
  EXPECT_EQ(rs.trials_total, 9);
  EXPECT_EQ(rs.limits, LimitSet::kAsBuilt);
  EXPECT_EQ(rs.placement_source, "(default)");
}

}  // namespace
}  // namespace rtw::replay
