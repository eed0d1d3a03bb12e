// The palpation experiment's commands as library calls (experiments/palpation_run.h):
// option checks with the CLI's messages, the operator's timeline scaled to the
// duration, the gains files, and a short run and comparison whose reports
// agree with the trials they hold.
#include "rtwin/experiments/palpation_run.h"

#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <fstream>
#include <set>
#include <vector>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "tests/test_support.h"

#include "rtwin/src/base/errors.h"
#include "rtwin/teleop/teleoperator.h"

namespace rtw::experiments {
namespace {

std::string Mjcf() { return std::string(RTW_SOURCE_DIR) + "/mjcf/rtw"; }

std::string Message(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

// The library names the field (the CLI turns it into its flag,
// tests/cli/teleop_commands_test.cc).
TEST(PalpationRunTest, OptionChecksNameTheOption) {
  PalpationCommonOptions c;
  EXPECT_EQ(Message([&] { CheckPalpationCommon(c); }), "");
  c.delay_ms = -1;
  EXPECT_EQ(Message([&] { CheckPalpationCommon(c); }), "delay_ms: must be a number >= 0 (got -1)");
  try {
    CheckPalpationCommon(c);
  } catch (const OptionError& e) {
    EXPECT_EQ(e.field(), "delay_ms");
    EXPECT_EQ(e.detail(), "must be a number >= 0 (got -1)");
  }
  c = {};
  c.duration = 0.5;
  EXPECT_EQ(Message([&] { CheckPalpationCommon(c); }), "duration: must be in [1, 60] s (got 0.5)");
  c = {};
  c.loss = 1.0;
  EXPECT_EQ(Message([&] { CheckPalpationCommon(c); }).rfind("loss:", 0), 0u);
  EXPECT_EQ(Message([] { ParseControllerOption("foo", "--controller"); }),
            "--controller: unknown controller 'foo' (perr, kff, pff, probe)");
  EXPECT_EQ(ParseSampleDepth("14", "--sample"), 14);
  EXPECT_EQ(Message([] { ParseSampleDepth("9", "--sample"); }).rfind("--sample: unknown sample '9'", 0), 0u);
  // The front ends' lists: each item once, not empty.
  EXPECT_EQ(Message([] { ParseControllerList(SplitWordList("perr,perr"), "--controllers"); }),
            "--controllers: 'perr' given twice");
  EXPECT_EQ(Message([] { ParseSampleList(SplitWordList(""), "--samples"); }), "--samples: empty");
  EXPECT_EQ(SplitWordList(" 14, 8 "), (std::vector<std::string>{"14", "8"}));
  EXPECT_EQ(ParseSampleList({"14", "8"}, "--samples"), (std::vector<int>{14, 8}));
  TeleopCompareOptions o;
  o.mjcf_dir = Mjcf();
  // The typed options are checked again, naming the field.
  o.controllers = {teleop::ControllerKind::kPerr, teleop::ControllerKind::kPerr};
  EXPECT_EQ(Message([&] { PrepareTeleopCompare(o); }), "controllers: perr given twice");
  o.controllers = {teleop::ControllerKind::kPerr};
  o.sample_depths_mm = {};
  EXPECT_EQ(Message([&] { PrepareTeleopCompare(o); }), "sample_depths_mm: empty");
  o.sample_depths_mm = {8};
  o.trials = 0;
  EXPECT_EQ(Message([&] { PrepareTeleopCompare(o); }), "trials: must be in [1, 1000]");
}

TEST(PalpationRunTest, TimelineScalesWithTheDuration) {
  PalpationCommonOptions c;
  const TrialOptions ten = MakePalpationTrialOptions(c, teleop::ControllerKind::kPerr, {}, 1);
  c.duration = 5.0;
  c.delay_ms = 20;
  const TrialOptions five = MakePalpationTrialOptions(c, teleop::ControllerKind::kPerr, {}, 1);
  EXPECT_DOUBLE_EQ(five.op.duration, 5.0);
  EXPECT_DOUBLE_EQ(five.op.t_scan, 0.5 * ten.op.t_scan);
  EXPECT_DOUBLE_EQ(five.op.t_free, 0.5 * ten.op.t_free);
  EXPECT_DOUBLE_EQ(five.bilateral.channel.delay, 0.020);  // ms -> s
  // k_hop is given in N/mm (the thesis's operator set [0.2, 2]), SI inside.
  EXPECT_DOUBLE_EQ(c.k_hop, 1.51);
  EXPECT_DOUBLE_EQ(five.op.k_hop, 1510.0);
  EXPECT_DOUBLE_EQ(five.bilateral.k_hop, 1510.0);
}

TEST(PalpationRunTest, GainsFileOfTheWrongArchitectureIsAnInputError) {
  const std::string path = ::testing::TempDir() + "palpation_run_gains_" + std::to_string(::getpid()) + ".json";
  std::ofstream(path) << R"({"designs": {"kff": {"arch": "kff", "alpha": 1, "gains": {"kp": 1, "kd": 0.01, "kf": 1}}}})";
  RTW_EXPECT_THROWS_MESSAGE(LoadPalpationGains(path, teleop::ControllerKind::kPerr), InputError,
      ".*palpation_run_gains_[0-9]+\\.json: field 'designs': no 'perr' design \\(the file holds: kff\\): gains of the wrong architecture for the controller perr");
  // A file without "units" is an earlier design.json: N/mm, N s/mm.
  const teleop::Gains g = LoadPalpationGains(path, teleop::ControllerKind::kKff);
  EXPECT_DOUBLE_EQ(g.kp, 1000.0);
  EXPECT_DOUBLE_EQ(g.kd, 10.0);
  EXPECT_DOUBLE_EQ(g.kf, 1.0);
  EXPECT_DOUBLE_EQ(g.alpha, 1.0);
  std::remove(path.c_str());
}

// A gain beyond the bound of `teleop evaluate --kp` (1e9, SI) is an input
// error naming the field; 1e308 ran and diverged at once with exit 0 (the
// adversarial sweep's "teleop run: --gains huge").
TEST(PalpationRunTest, HugeGainsAreAnInputError) {
  const std::string path = ::testing::TempDir() + "palpation_run_huge_" + std::to_string(::getpid()) + ".json";
  std::ofstream(path) << R"({"arch": "perr", "units": "SI", "gains": {"kp": 1e308, "kd": 1, "kf": 1}})";
  RTW_EXPECT_THROWS_MESSAGE(LoadPalpationGains(path, teleop::ControllerKind::kPerr), InputError,
      ".*palpation_run_huge_[0-9]+\\.json: field 'gains.kp': .* is beyond 1e\\+09");
  // In the thesis's units the bound applies after the conversion to SI.
  std::ofstream(path) << R"({"arch": "perr", "units": "N, mm, s", "gains": {"kp": 1, "kd": 2e6, "kf": 1}})";
  RTW_EXPECT_THROWS_MESSAGE(LoadPalpationGains(path, teleop::ControllerKind::kPerr), InputError,
      ".*field 'gains.kd': .* is beyond 1e\\+09");
  std::ofstream(path) << R"({"arch": "perr", "units": "SI", "gains": {"kp": 1e9, "kd": 1, "kf": 1}})";
  EXPECT_DOUBLE_EQ(LoadPalpationGains(path, teleop::ControllerKind::kPerr).kp, 1e9);
  std::remove(path.c_str());
}

TEST(PalpationRunTest, GainsFilesSayTheirUnits) {
  const std::string path = ::testing::TempDir() + "palpation_run_units_" + std::to_string(::getpid()) + ".json";
  // SI on the file (design.json) or on the design object.
  std::ofstream(path) << R"({"units": "SI", "designs": {"perr": {"arch": "perr", "gains": {"kp": 201.3, "kd": 3.5, "kf": 0.7}}}})";
  EXPECT_DOUBLE_EQ(LoadPalpationGains(path, teleop::ControllerKind::kPerr).kp, 201.3);
  std::ofstream(path) << R"({"arch": "perr", "units": "SI", "gains": {"kp": 201.3, "kd": 3.5, "kf": 0.7}})";
  EXPECT_DOUBLE_EQ(LoadPalpationGains(path, teleop::ControllerKind::kPerr).kd, 3.5);
  std::ofstream(path) << R"({"arch": "perr", "units": "N, mm, s", "gains": {"kp": 0.2013, "kd": 0.0035, "kf": 0.7}})";
  EXPECT_DOUBLE_EQ(LoadPalpationGains(path, teleop::ControllerKind::kPerr).kp, 201.3);
  std::ofstream(path) << R"({"arch": "perr", "units": "mm", "gains": {"kp": 0.2, "kd": 0.0035, "kf": 0.7}})";
  RTW_EXPECT_THROWS_MESSAGE(LoadPalpationGains(path, teleop::ControllerKind::kPerr), InputError,
      ".*palpation_run_units_[0-9]+\\.json: field 'units': must be \"SI\" or \"N, mm, s\" \\(got \"mm\"\\)");
  std::remove(path.c_str());
}

TEST(PalpationRunTest, ShortRunReportAndComparisonAgreeWithTheirTrials) {
  TeleopRunOptions o;
  o.controller = teleop::ControllerKind::kProbe;
  o.sample_depth_mm = 8;
  o.common.duration = 1.0;
  o.mjcf_dir = Mjcf();
  const TeleopRun run = PrepareTeleopRun(o);
  EXPECT_EQ(run.depth, 8);
  const PalpationTrialResult r = RunPalpationTrial(*run.scene, teleop::PhantomModel(), run.trial, true);
  const nlohmann::json j = TeleopRunReport(o, run, r);
  EXPECT_EQ(j["controller"], "probe");
  EXPECT_TRUE(j["gains"].is_null());
  EXPECT_EQ(j["scene"], run.scene_path);
  EXPECT_NEAR(j["simulated_s"].get<double>(), 1.0, 0.01);
  EXPECT_FALSE(r.samples.empty());

  TeleopCompareOptions c;
  c.controllers = {teleop::ControllerKind::kProbe};
  c.sample_depths_mm = {8, 14};
  c.trials = 2;
  c.jobs = 2;
  c.common.duration = 1.0;
  c.mjcf_dir = Mjcf();
  const TeleopCompare prepared = PrepareTeleopCompare(c);
  EXPECT_EQ(prepared.trial_count(), 4u);
  std::atomic<std::int64_t> done{0};
  const nlohmann::json report = RunTeleopCompare(prepared, &done);
  EXPECT_EQ(done.load(), 4);
  const auto& runs = report["controllers"]["probe"]["runs"];
  ASSERT_EQ(runs.size(), 4u);
  std::set<std::uint64_t> seeds;
  int correct8 = 0;
  for (const auto& run_json : runs) {
    seeds.insert(run_json["seed"].get<std::uint64_t>());
    if (run_json["sample_depth_mm"] == 8) correct8 += run_json["correct"].get<bool>();
  }
  EXPECT_EQ(seeds.size(), 4u);
  EXPECT_EQ(report["controllers"]["probe"]["samples"]["8"]["correct"], correct8);
  EXPECT_EQ(CompareTrialSeed(1, 3, 8, 0), CompareTrialSeed(1, 3, 8, 0));
  EXPECT_NE(CompareTrialSeed(1, 3, 8, 0), CompareTrialSeed(2, 3, 8, 0));
  EXPECT_NE(CompareTrialSeed(1, 0, 8, 0), CompareTrialSeed(1, 1, 8, 0));  // subjects draw their own runs
  for (const auto& run_json : runs) {
    EXPECT_EQ(run_json["subject"], "s1");
    for (const char* o : {"half_mean", "local_peak", "compliance", "ideal"}) {
      const double e = run_json["observers"][o]["expected_percent_correct"].get<double>();
      EXPECT_GE(e, 0.0);
      EXPECT_LE(e, 100.0);
    }
  }
}

// The paired design: two controllers in run (subject, sample, trial) meet
// the same operator. With the visual correction off the operator's intent in
// the free phase is open loop (plan, tremor), so it is the same to the bit;
// its force noise, the scan direction and the rod are the same draws too.
TEST(PalpationRunTest, ControllersShareTheOperatorOfARun) {
  TeleopCompareOptions c;
  c.controllers = {teleop::ControllerKind::kPerr, teleop::ControllerKind::kKff};
  c.sample_depths_mm = {10};
  c.common.duration = 1.0;
  c.mjcf_dir = Mjcf();
  const TeleopCompare prepared = PrepareTeleopCompare(c);
  const std::uint64_t seed = CompareTrialSeed(c.common.seed, 1, 10, 3);
  std::vector<Eigen::Vector3d> intent[2];
  int direction[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    TrialOptions o = MakeSubjectTrialOptions(c.common, prepared.kinds[k], prepared.gains[k], seed, 1,
                                             PalpationTask::kScan);
    o.op.visual_gain = 0.0;
    direction[k] = PalpationTrialController::ScanDirection(o);
    const TrialObserver watch = [&](const mjData*, const PalpationTrialController& ctrl) {
      if (ctrl.last_sample().phase != teleop::OperatorPhase::kFree) return;
      const auto* t = dynamic_cast<const teleop::Teleoperator*>(&ctrl.master());
      ASSERT_NE(t, nullptr);
      intent[k].push_back(t->op().intent_position());
    };
    const PalpationTrialResult r =
        RunPalpationTrial(*prepared.scenes.at(10), teleop::PhantomModel(), o, true, watch);
    ASSERT_TRUE(r.metrics.stable());
  }
  EXPECT_EQ(direction[0], direction[1]);
  ASSERT_GT(intent[0].size(), 100u);
  ASSERT_EQ(intent[0].size(), intent[1].size());
  for (std::size_t i = 0; i < intent[0].size(); ++i) ASSERT_EQ(intent[0][i], intent[1][i]) << "period " << i;
  // Another run of the same subject is another operator (its own tremor).
  TrialOptions other = MakeSubjectTrialOptions(c.common, prepared.kinds[0], prepared.gains[0],
                                               CompareTrialSeed(c.common.seed, 1, 10, 4), 1, PalpationTask::kScan);
  other.op.visual_gain = 0.0;
  std::vector<Eigen::Vector3d> other_intent;
  const TrialObserver watch = [&](const mjData*, const PalpationTrialController& ctrl) {
    if (ctrl.last_sample().phase != teleop::OperatorPhase::kFree) return;
    other_intent.push_back(dynamic_cast<const teleop::Teleoperator&>(ctrl.master()).op().intent_position());
  };
  RunPalpationTrial(*prepared.scenes.at(10), teleop::PhantomModel(), other, false, watch);
  ASSERT_EQ(other_intent.size(), intent[0].size());
  double diff = 0.0;
  for (std::size_t i = 0; i < other_intent.size(); ++i) diff = std::max(diff, (other_intent[i] - intent[0][i]).norm());
  EXPECT_GT(diff, 1e-7);
}

// Timing fields out: what a study run in parts must equal.
nlohmann::json WithoutTimings(nlohmann::json r) {
  r.erase("wall_s");
  r.erase("cpu_s");
  for (auto& [name, c] : r["controllers"].items()) {
    for (auto& run : c["runs"]) {
      run.erase("wall_s");
      run.erase("cpu_s");
    }
  }
  return r;
}

// The study in parts (one per trial, stored as JSON text and merged in
// another order) is the one call's report; a part missing, given twice or of
// another seed is an error naming the run.
TEST(PalpationRunTest, StudyInPartsMergesToTheOneCallReport) {
  TeleopCompareOptions o;
  o.controllers = {teleop::ControllerKind::kPerr, teleop::ControllerKind::kProbe};
  o.sample_depths_mm = {12};
  o.trials = 2;
  o.jobs = 2;
  o.common.duration = 1.0;
  o.mjcf_dir = Mjcf();
  const TeleopCompare c = PrepareTeleopCompare(o);
  const nlohmann::json whole = RunTeleopCompare(c);
  std::vector<nlohmann::json> parts;
  std::atomic<std::int64_t> done{0};
  for (int t : {1, 0}) {
    TeleopCompareSubset s;
    s.trials = {t};
    const nlohmann::json part = RunTeleopCompareSubset(c, s, &done);
    EXPECT_EQ(part["runs"].size(), 2u);
    parts.push_back(nlohmann::json::parse(part.dump()));  // as stored on disk
  }
  EXPECT_EQ(done.load(), 4);
  const nlohmann::json merged = MergeTeleopCompare(c, parts, 1.5, 2.5);
  EXPECT_EQ(merged["wall_s"], 1.5);
  EXPECT_EQ(merged["cpu_s"], 2.5);
  EXPECT_EQ(WithoutTimings(merged), WithoutTimings(whole));
  // A split by controller merges the same.
  TeleopCompareSubset by_perr, by_probe;
  by_perr.controllers = {teleop::ControllerKind::kPerr};
  by_probe.controllers = {teleop::ControllerKind::kProbe};
  const nlohmann::json perr = RunTeleopCompareSubset(c, by_perr), probe = RunTeleopCompareSubset(c, by_probe);
  EXPECT_EQ(WithoutTimings(MergeTeleopCompare(c, {probe, perr}, 0, 0)), WithoutTimings(whole));

  auto merge_message = [&](const std::vector<nlohmann::json>& ps) {
    return Message([&] { MergeTeleopCompare(c, ps, 0, 0); });
  };
  EXPECT_EQ(merge_message({parts[0]}), "teleop compare merge: run (perr, s1, 12 mm, trial 0) is in no part");
  EXPECT_EQ(merge_message({parts[0], parts[1], parts[0]}),
            "teleop compare merge: part 2: run (perr, s1, 12 mm, trial 1) given twice");
  nlohmann::json reseeded = parts[1];
  reseeded["runs"][0]["seed"] = reseeded["runs"][0]["seed"].get<std::uint64_t>() + 1;
  EXPECT_EQ(merge_message({parts[0], reseeded}),
            "teleop compare merge: part 1: run (perr, s1, 12 mm, trial 0) has another seed than the study's "
            "(another --seed?)");
  EXPECT_EQ(merge_message({nlohmann::json::object()}),
            "teleop compare merge: part 0: not a part of teleop compare (kind \"teleop-compare-part\" with \"runs\")");
  TeleopCompareSubset outside;
  outside.trials = {2};
  EXPECT_EQ(Message([&] { RunTeleopCompareSubset(c, outside); }), "subset.trials: 2 is not in the study");
  outside = {};
  outside.sample_depths_mm = {12, 12};
  EXPECT_EQ(Message([&] { RunTeleopCompareSubset(c, outside); }), "subset.sample_depths_mm: 12 given twice");
  outside = {};
  outside.controllers = {teleop::ControllerKind::kKff};
  EXPECT_EQ(Message([&] { RunTeleopCompareSubset(c, outside); }), "subset.controllers: kff is not in the study");
  outside = {};
  outside.subjects = {1};
  EXPECT_EQ(Message([&] { RunTeleopCompareSubset(c, outside); }), "subset.subjects: s2 is not in the study");
}

}  // namespace
}  // namespace rtw::experiments
