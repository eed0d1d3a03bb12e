// RunReplay (replay/run.h), the one replay of the CLI and Python: its option
// checks name the field, a shard replays its block, and the run equals the
// steps it is made of (ReplayTrials, BuildReport).
#include "rtwin/replay/run.h"

#include <atomic>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rtwin/replay/synthetic_trial.h"
#include "rtwin/replay/trial.h"
#include "rtwin/src/base/errors.h"
#include "tests/replay/test_util.h"
#include "tests/test_support.h"

namespace rtw::replay {
namespace {

// Three short synthetic trials as rtwin CSV files.
std::vector<std::string> WriteTrials(const std::string& dir) {
  std::vector<std::string> paths;
  for (int k = 0; k < 3; ++k) {
    SynthOptions o;
    o.seed = 20 + k;
    o.target = 1 + k;
    o.duration = 30;
    o.rate = 10;
    paths.push_back(dir + "/trial" + std::to_string(k) + ".csv");
    std::ofstream out(paths.back());
    WriteRtwinTrial(SynthesizeTrial(o).trial, out);
  }
  return paths;
}

TEST(RunReplayTest, EqualsTheReplayOfItsSteps) {
  ReplayRunOptions o;
  o.trials = WriteTrials(testing::TempDir("run_equal"));
  o.settings.jobs = 2;
  std::atomic<std::int64_t> counter{0};
  std::int64_t announced = -1;
  bool finished = false;
  ReplayCallbacks callbacks;
  callbacks.replay_started = [&](std::int64_t samples) {
    announced = samples;
    return &counter;
  };
  callbacks.replay_finished = [&] { finished = true; };
  callbacks.trial_simulated = [](const TrialResult&, const SimResult&) {
    ADD_FAILURE() << "no simulation without sim";
  };
  const ReplayRunResult r = RunReplay(o, callbacks);
  EXPECT_TRUE(finished);
  EXPECT_EQ(counter.load(), announced);
  ASSERT_EQ(r.trials.size(), 3u);
  EXPECT_EQ(r.trials_total, 3);
  EXPECT_EQ(r.first_trial, 0);
  EXPECT_TRUE(r.sims.empty());
  EXPECT_FALSE(r.fault);
  EXPECT_FALSE(r.report.contains("complete"));  // only a simulated run says

  const ReplaySetup s = MakeReplaySetup(std::nullopt, DefaultPlacement(), "(default)", o.settings);
  const std::vector<TrialResult> direct = ReplayTrials(s, ReadTrials(o.trials, s.format, 0));
  std::vector<nlohmann::json> trial_json;
  for (const TrialResult& t : direct) trial_json.push_back(TrialToJson(t));
  EXPECT_EQ(r.report, BuildReport(MakeReportSettings(s, Shard{}, 3), trial_json));
}

TEST(RunReplayTest, AShardReplaysItsBlock) {
  ReplayRunOptions o;
  o.trials = WriteTrials(testing::TempDir("run_shard"));
  o.shard = Shard{1, 2};
  const ReplayRunResult r = RunReplay(o);
  ASSERT_EQ(r.trials.size(), 2u);  // trials 1..2 of 3
  EXPECT_EQ(r.first_trial, 1);
  EXPECT_EQ(r.trials_total, 3);
  EXPECT_EQ(r.trials[0].name, "trial1");
  EXPECT_EQ(r.report["shard"]["index"], 1);
  EXPECT_EQ(r.report["shard"]["count"], 2);
}

TEST(RunReplayTest, BadOptionsNameTheirFieldBeforeAnyTrialIsRead) {
  ReplayRunOptions o;
  o.trials = {"/nonexistent/trial.csv"};
  o.shard = Shard{2, 2};
  RTW_EXPECT_THROWS_MESSAGE(RunReplay(o), OptionError,
                            "^shard: 2/2: expected I/N with 0 <= I < N$");
  o.shard = Shard{};
  o.sim = true;
  RTW_EXPECT_THROWS_MESSAGE(RunReplay(o), OptionError, "^sim_scene: give the scene");
  o.sim = false;
  o.settings.idle_speed = 11;
  RTW_EXPECT_THROWS_MESSAGE(RunReplay(o), OptionError, "^idle_speed: must be in");
  o.settings.idle_speed = 0;
  RTW_EXPECT_THROWS_MESSAGE(RunReplay(o), InputError, "^/nonexistent/trial.csv: ");
}

}  // namespace
}  // namespace rtw::replay
