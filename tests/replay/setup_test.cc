// The settings shared by `rtwin replay`, `rtwin ports` and the Python package
// (replay/setup.h): the limit rules, each bad setting naming its field, the
// limit words, and ReplayTrials against the replay of each stream on its own.
#include "rtwin/replay/setup.h"

#include <atomic>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rtwin/replay/synthetic_trial.h"
#include "rtwin/src/base/errors.h"
#include "tests/replay/test_util.h"
#include "tests/test_support.h"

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
  ReplaySetup s = MakeReplaySetup(std::nullopt, DefaultPlacement(), "(default)", settings);
  ExpectSameLimits(s.geometry, as_built);
  EXPECT_EQ(s.placement.limits, LimitSet::kAsBuilt);
  // A given geometry keeps its own limits.
  s = MakeReplaySetup(next, DefaultPlacement(), "(default)", settings);
  ExpectSameLimits(s.geometry, next);
  EXPECT_FALSE(s.placement.limits.has_value());
  // The placement's set applies; an explicit word overrides it.
  Placement p = DefaultPlacement();
  p.limits = LimitSet::kNextGeneration;
  s = MakeReplaySetup(std::nullopt, p, "p.json", settings);
  ExpectSameLimits(s.geometry, next);
  EXPECT_EQ(s.placement_source, "p.json");
  settings.limits = LimitSet::kAsBuilt;
  s = MakeReplaySetup(next, p, "p.json", settings);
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
  settings.format = TrialFormat::kJigsaws;
  settings.rate = 30;
  settings.jobs = 3;
  const ReplaySetup s = MakeReplaySetup(std::nullopt, DefaultPlacement(), "(default)", settings);
  EXPECT_EQ(s.options.legs, LegModel::kExact);
  EXPECT_DOUBLE_EQ(s.options.singular_threshold, 30 * kPi / 180);
  EXPECT_EQ(s.options.idle.speed, 0.004);
  EXPECT_EQ(s.options.idle.angular, 0.5);
  EXPECT_EQ(s.options.idle.min_time, 2);
  EXPECT_EQ(s.format, TrialFormat::kJigsaws);
  EXPECT_EQ(s.rate, 30);
  EXPECT_EQ(s.jobs, 3);
  settings.jobs = 0;
  EXPECT_GE(MakeReplaySetup(std::nullopt, DefaultPlacement(), "", settings).jobs, 1);
}

TEST(ReplaySetupTest, JigsawsTrialsGetTheJigsawsPlacement) {
  const auto source = [](const std::string& format, const std::vector<std::string>& paths) {
    return DefaultPlacementFor(TrialFormatFromWord(format), paths).source;
  };
  EXPECT_EQ(source("jigsaws", {"a.csv"}), kJigsawsPlacementSource);
  EXPECT_EQ(source("auto", {"x/Suturing_B001.txt", "Knot_Tying_C002.txt"}),
            kJigsawsPlacementSource);
  EXPECT_EQ(source("auto", {"x/Suturing_B001.txt", "trial.csv"}), "(default)");
  EXPECT_EQ(source("auto", {}), "(default)");
  EXPECT_EQ(source("rtwin", {"Suturing_B001.txt"}), "(default)");
  EXPECT_EQ(source("dlfd", {"Arm1_t.csv"}), "(default)");
  const Placement p = DefaultPlacementFor(TrialFormat::kJigsaws, {}).placement;
  EXPECT_LT((p.X_SX.R - JigsawsPlacement().X_SX.R).norm(), 1e-15);
}

TEST(ReplaySetupTest, LimitWordsNameTheOption) {
  EXPECT_EQ(ParseLimitSetWord("", "--limits"), std::nullopt);
  EXPECT_EQ(ParseLimitSetWord("as_built", "--limits"), LimitSet::kAsBuilt);
  EXPECT_EQ(ParseLimitSetWord("next_generation", "limits"), LimitSet::kNextGeneration);
  RTW_EXPECT_THROWS_MESSAGE(ParseLimitSetWord("newest", "--limits"), std::invalid_argument,
                            "^--limits 'newest': expected as_built or next_generation$");
  RTW_EXPECT_THROWS_MESSAGE(ParseLimitSetWord("newest", "limits"), std::invalid_argument,
                            "^limits 'newest': expected as_built or next_generation$");
}

// Each bad setting throws OptionError naming its field first (the CLI shows
// the flag, Python the keyword).
TEST(ReplaySetupTest, EachBadSettingNamesItsField) {
  struct Case {
    void (*set)(ReplaySettings*);
    const char* message;
  };
  const Case cases[] = {
      {[](ReplaySettings* s) { s->singular_deg = 95; },
       R"(^singular_deg: must be in \[0, 90\] \(got 95\)$)"},
      {[](ReplaySettings* s) { s->singular_deg = NAN; },
       R"(^singular_deg: must be in \[0, 90\] \(got nan\)$)"},
      {[](ReplaySettings* s) { s->idle_speed = -1; },
       R"(^idle_speed: must be in \[0, 10\] \(got -1\)$)"},
      {[](ReplaySettings* s) { s->idle_angular = 101; },
       R"(^idle_angular: must be in \[0, 100\] \(got 101\)$)"},
      {[](ReplaySettings* s) { s->idle_min_time = -0.5; },
       R"(^idle_min_time: must be in \[0, 1000000\] \(got -0.5\)$)"},
      {[](ReplaySettings* s) { s->rate = -3; },
       R"(^rate: must be >= 0 Hz, 0: the format's \(got -3\)$)"},
      {[](ReplaySettings* s) { s->jobs = -1; }, R"(^jobs: must be in \[0, 1024\] \(0: all cores; got -1\)$)"},
  };
  for (const Case& c : cases) {
    ReplaySettings settings;
    c.set(&settings);
    RTW_EXPECT_THROWS_MESSAGE(
        MakeReplaySetup(std::nullopt, DefaultPlacement(), "(default)", settings), OptionError,
        c.message);
  }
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
  const ReplaySetup one = MakeReplaySetup(std::nullopt, DefaultPlacement(), "(default)", settings);
  std::atomic<std::int64_t> done{0};
  const std::vector<TrialResult> a = ReplayTrials(one, trials, &done);
  EXPECT_EQ(done.load(), ReplaySampleCount(one, trials));
  EXPECT_EQ(done.load(), 3 * 2 * static_cast<std::int64_t>(trials[0].streams[0].t.size()));
  settings.jobs = 4;  // more threads than the six arm tasks: inside a trial
  const ReplaySetup many = MakeReplaySetup(std::nullopt, DefaultPlacement(), "(default)", settings);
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
