// Reports, shards and their merge: a batch split into shards and merged
// gives exactly the numbers of one run.
#include "rtwin/replay/report.h"

#include <filesystem>

#include <gtest/gtest.h>

#include "rtwin/replay/synthetic_trial.h"
#include "rtwin/src/base/errors.h"
#include "tests/replay/test_util.h"
#include "tests/test_support.h"

namespace rtw::replay {
namespace {

using testing::Exactly;
namespace fs = std::filesystem;
using nlohmann::json;
using testing::ReadFile;
using testing::TempDir;

std::vector<TrialResult> Results(const std::vector<Trial>& trials, const SlaveGeometry& g) {
  std::vector<TrialResult> out;
  for (const Trial& t : trials) {
    TrialResult r;
    r.name = t.name;
    r.path = t.path;
    r.format = t.format;
    const auto arms = ResolvePlacement(DefaultPlacement(), t, g);
    for (int a = 0; a < 2; ++a) {
      r.arms[a].placement = arms[a];
      r.arms[a].replay = ReplayStream(g, arms[a], *t.Find(arms[a].stream), ReplayOptions{});
    }
    out.push_back(r);
  }
  return out;
}

std::vector<json> Json(const std::vector<TrialResult>& results) {
  std::vector<json> out;
  for (const TrialResult& r : results) out.push_back(TrialToJson(r));
  return out;
}

class ShardTest : public ::testing::Test {
 protected:
  void SetUp() override {
    for (int target = 1; target <= 5; ++target) {
      SynthOptions o;
      o.seed = 10 + target;
      o.target = target;
      o.duration = 0;
      o.rate = 50;
      trials_.push_back(SynthesizeTrial(o).trial);
    }
    settings_.geometry = ReferenceGeometry();
    settings_.limits = LimitSet::kAsBuilt;
    settings_.trials_total = 5;
    results_ = Results(trials_, settings_.geometry);
  }

  // Writes shard i of n into its own folder.
  std::string WriteShard(int i, int n, const std::string& dir) {
    ReportSettings s = settings_;
    s.shard.index = i;
    s.shard.count = n;
    const auto [begin, end] = s.shard.Slice(5);
    const std::vector<TrialResult> part(results_.begin() + begin, results_.begin() + end);
    WriteReplayOutputs(BuildReport(s, Json(part)), part, dir, nullptr, nullptr);
    return dir;
  }

  std::vector<Trial> trials_;
  ReportSettings settings_;
  std::vector<TrialResult> results_;
};

TEST_F(ShardTest, MergedShardsEqualOneRun) {
  const json full = BuildReport(settings_, Json(results_));
  const std::string dir = TempDir("shards");
  WriteShard(0, 3, dir + "/s0");
  WriteShard(1, 3, dir + "/s1");
  WriteShard(2, 3, dir + "/s2");
  const json merged = MergeShards({dir + "/s2", dir + "/s0", dir + "/s1"}, dir + "/all", nullptr, nullptr);
  EXPECT_EQ(merged["arms"], full["arms"]);
  EXPECT_EQ(merged["trials"], full["trials"]);
  // The per-trial rows come through the merge identically, in trial order.
  EXPECT_EQ(merged["per_trial"], full["per_trial"]);
  EXPECT_EQ(PerTrialTable(merged), PerTrialTable(full));
  EXPECT_EQ(merged["shard"]["merged_from"], 3);
  EXPECT_EQ(json::parse(ReadFile(dir + "/all/report.json")), merged);
  // The joints files are the concatenation in shard order.
  std::ostringstream expected;
  WriteJointsCsv(results_, Arm::kRight, expected);
  EXPECT_EQ(ReadFile(dir + "/all/joints_right.csv"), expected.str());
  // The aggregate is the per-trial sum.
  std::int64_t samples = 0;
  for (const TrialResult& r : results_) samples += r.arms[1].replay.stats.samples;
  EXPECT_EQ(full["arms"]["right"]["samples"].get<std::int64_t>(), samples);
  EXPECT_EQ(full["arms"]["right"]["trials"].get<int>(), 5);
  // Segments carry the trial they come from.
  bool named = true;
  for (const json& s : full["arms"]["right"]["violations"]) named &= !s["trial"].get<std::string>().empty();
  EXPECT_TRUE(named);
}

TEST_F(ShardTest, MergeRefusesIncompleteOrForeignShards) {
  const std::string dir = TempDir("bad_shards");
  WriteShard(0, 3, dir + "/s0");
  WriteShard(2, 3, dir + "/s2");
  RTW_EXPECT_THROWS_MESSAGE(MergeShards({dir + "/s0", dir + "/s2"}, dir + "/out", nullptr, nullptr), std::exception,
                            Exactly("replay-merge: shard 1/3 is missing"));
  EXPECT_FALSE(fs::exists(dir + "/out"));  // nothing written
  RTW_EXPECT_THROWS_MESSAGE(
      MergeShards({dir + "/s0", dir + "/s0"}, dir + "/out", nullptr, nullptr), std::exception,
      Exactly(fmt::format("replay-merge: shard 0/3 given twice ({0}/s0 and {0}/s0)", dir)));
  WriteShard(1, 2, dir + "/t1");
  RTW_EXPECT_THROWS_MESSAGE(
      MergeShards({dir + "/s0", dir + "/t1"}, dir + "/out", nullptr, nullptr), std::exception,
      Exactly(fmt::format("replay-merge: {0}/t1 is shard 1/2, but {0}/s0 is of 3", dir)));
  settings_.options.singular_threshold = 0.1;
  WriteShard(1, 3, dir + "/u1");
  RTW_EXPECT_THROWS_MESSAGE(
      MergeShards({dir + "/s0", dir + "/u1", dir + "/s2"}, dir + "/out", nullptr, nullptr), std::exception,
      Exactly(fmt::format("replay-merge: {0}/u1 has a different 'options' from {0}/s0: not shards "
                          "of one batch",
                          dir)));
  RTW_EXPECT_THROWS_MESSAGE(
      MergeShards({dir + "/none"}, dir + "/out", nullptr, nullptr), std::exception,
      Exactly(dir + "/none/report.json: cannot open (is it a replay output folder?)"));
}

// Regression: an edited shard index (-1e6, 5 of 2) read out of bounds, a count
// of 2e9 allocated 8 GB, a missing field was undefined behaviour, wrong types
// ended with a library message and exit 1.
TEST_F(ShardTest, MergeChecksEveryShardField) {
  const std::string dir = TempDir("edited_shards");
  WriteShard(0, 2, dir + "/s0");
  WriteShard(1, 2, dir + "/s1");
  const std::string report = dir + "/s1/report.json";
  const json original = json::parse(ReadFile(report));
  struct Case {
    std::string pointer;
    json value;  // null with erase: remove the field
    bool erase;
    std::string message;
  };
  const Case cases[] = {
      {"/shard/index", -1e6, false, "field 'shard.index': -1e+06 is out of range [0, 1]"},
      {"/shard/index", 5, false, "field 'shard.index': 5 is out of range [0, 1]"},
      {"/shard/count", 2e9, false, "field 'shard.count': 2e+09 is out of range [1, 1000000]"},
      {"/shard/count", "2", false, "field 'shard.count': expected a number, got \"2\""},
      {"/shard/index", nullptr, true, "field 'shard.index': missing"},
      {"/shard", nullptr, true, "field 'shard': missing"},
      {"/trials_total", 1.5, false, "field 'trials_total': expected an integer, got 1.5"},
      {"/trials", json::object(), false, "field 'trials': expected an array"},
      {"/trials/0/name", 7, false, "field 'trials[0].name': expected a string, got 7"},
      {"/trials/0/arms/left/active", "yes", false,
       "field 'trials[0].arms.left.active': expected true or false, got \"yes\""},
      {"/trials/0/arms/left/violations", 3, false,
       "field 'trials[0].arms.left.violations': expected an array"},
  };
  for (const Case& c : cases) {
    json edited = original;
    const json::json_pointer p(c.pointer);
    if (c.erase) {
      edited[p.parent_pointer()].erase(p.back());
    } else {
      edited[p] = c.value;
    }
    testing::WriteFile(report, edited.dump(1));
    SCOPED_TRACE(c.pointer);
    RTW_EXPECT_THROWS_MESSAGE(MergeShards({dir + "/s0", dir + "/s1"}, dir + "/out", nullptr, nullptr), InputError,
                              Exactly(report + ": " + c.message));
    EXPECT_FALSE(fs::exists(dir + "/out"));
  }
  // Histogram fields: a huge first_bin would make the merge allocate without
  // bound.
  json edited = original;
  edited["trials"][0]["arms"]["left"]["histograms"]["l1"]["first_bin"] = 4000000000000LL;
  testing::WriteFile(report, edited.dump(1));
  RTW_EXPECT_THROWS_MESSAGE(MergeShards({dir + "/s0", dir + "/s1"}, dir + "/out", nullptr, nullptr), std::exception,
                            "first_bin");
  testing::WriteFile(report, original.dump(1));
  EXPECT_NO_THROW(MergeShards({dir + "/s0", dir + "/s1"}, dir + "/out", nullptr, nullptr));
}

// Regression: a report used to hold the old joints_*.csv of an earlier run
// beside the new report.json (a mixed set that looks complete).
TEST_F(ShardTest, OutputsReplaceTheWholeEarlierSet) {
  const std::string dir = TempDir("replace_set");
  WriteShard(0, 1, dir + "/out");
  ASSERT_TRUE(fs::exists(dir + "/out/joints_left.csv"));
  for (TrialResult& r : results_) r.arms[0].placement.active = false;
  WriteShard(0, 1, dir + "/out");
  EXPECT_FALSE(fs::exists(dir + "/out/joints_left.csv"));
  EXPECT_TRUE(fs::exists(dir + "/out/joints_right.csv"));
  EXPECT_TRUE(fs::exists(dir + "/out/.rtwin-output"));
  for (const auto& e : fs::directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename(), "out");  // no temporary folder left
  }
}

// Regression: a trial file name with byte 0xFF ended in a JSON library error
// (exit 1) after the run, leaving an empty output folder.
TEST_F(ShardTest, InvalidUtf8NamesAreWrittenReplaced) {
  const std::string dir = TempDir("utf8_name");
  results_[0].name = "trial_\xFF";
  results_[0].path = "/data/trial_\xFF.csv";
  WriteShard(0, 1, dir + "/out");
  const json r = json::parse(ReadFile(dir + "/out/report.json"));
  EXPECT_EQ(r["trials"][0]["name"], "trial_\xEF\xBF\xBD");  // U+FFFD
}

// The joints-CSV reader next to its writer: what WriteJointsCsv writes reads
// back, NaN (no IK solution) included.
TEST_F(ShardTest, JointsCsvRoundTrips) {
  const std::string dir = TempDir("joints_round_trip");
  const std::vector<TrialResult> one(results_.begin(), results_.begin() + 1);
  WriteReplayOutputs(BuildReport(settings_, Json(one)), one, dir + "/out", nullptr, nullptr);
  const std::vector<ReplayJointsSample> left = ReadReplayJoints(dir + "/out/joints_left.csv");
  const ArmReplay& a = results_[0].arms[0].replay;
  ASSERT_EQ(left.size(), a.t.size());
  for (std::size_t i = 0; i < a.t.size(); i += 97) {
    EXPECT_NEAR(left[i].t, a.t[i], 1e-8);
    EXPECT_EQ(left[i].status, StatusWord(a.status[i]));
    if (std::isfinite(a.q[i].m6)) {
      EXPECT_NEAR(left[i].q.m6, a.q[i].m6, 1e-8 * (1 + std::abs(a.q[i].m6)));
    }
    if (std::isfinite(a.q[i].l[1])) {
      EXPECT_NEAR(left[i].q.l[1], a.q[i].l[1], 1e-9);
    }
  }
}

TEST(ShardParseTest, SlicesAndSyntax) {
  const Shard s = ParseShard("1/4", "--shard");
  EXPECT_EQ(s.index, 1);
  EXPECT_EQ(s.count, 4);
  EXPECT_EQ(s.Slice(10), std::make_pair(2, 5));
  EXPECT_EQ(ParseShard("3/4", "--shard").Slice(10), std::make_pair(7, 10));
  EXPECT_EQ(ParseShard("0/4", "--shard").Slice(2),
            std::make_pair(0, 0));  // more shards than trials
  int covered = 0;
  for (int i = 0; i < 7; ++i) {
    const auto [b, e] = Shard{i, 7}.Slice(23);
    EXPECT_EQ(b, covered);
    covered = e;
  }
  EXPECT_EQ(covered, 23);
  RTW_EXPECT_THROWS_MESSAGE(
      ParseShard("4/4", "--shard"), std::exception,
      Exactly("--shard '4/4': expected I/N with 0 <= I < N (shards count from 0)"));
  RTW_EXPECT_THROWS_MESSAGE(ParseShard("1", "--shard"), std::exception,
                            Exactly("--shard '1': expected I/N with integers 0 <= I < N"));
  RTW_EXPECT_THROWS_MESSAGE(ParseShard("a/2", "--shard"), std::exception,
                            Exactly("--shard 'a/2': expected I/N with integers 0 <= I < N"));
  RTW_EXPECT_THROWS_MESSAGE(ParseShard("1/2x", "--shard"), std::exception,
                            Exactly("--shard '1/2x': expected I/N with integers 0 <= I < N"));
}

TEST_F(ShardTest, SummaryTableShowsTheRanges) {
  const json full = BuildReport(settings_, Json(results_));
  const std::string table = SummaryTable(full);
  const double m5_max = full["arms"]["right"]["ranges"]["m5"]["max"].get<double>() * 180 / kPi;
  const double l1_min = full["arms"]["left"]["ranges"]["l1"]["min"].get<double>() * 1e3;
  std::istringstream lines(table);
  std::string line;
  bool m5 = false, l1 = false;
  while (std::getline(lines, line)) {
    if (line.rfind("m5 ", 0) == 0) {
      m5 = true;
      EXPECT_NE(line.find(fmt::format(" {:.0f} ", m5_max)), std::string::npos) << line;
      EXPECT_NE(line.find("[0, 90]"), std::string::npos) << line;
    }
    if (line.rfind("l1 ", 0) == 0) {
      l1 = true;
      EXPECT_NE(line.find(fmt::format(" {:.0f} ", l1_min)), std::string::npos) << line;
    }
  }
  EXPECT_TRUE(m5 && l1) << table;
  EXPECT_NE(table.find("5 trial(s), as_built limits"), std::string::npos) << table;
}

// One row per trial and replayed arm, with the numbers of that trial's
// statistics and segments, units named; the table prints them.
TEST_F(ShardTest, PerTrialRowsHoldEachTrialsNumbers) {
  const json full = BuildReport(settings_, Json(results_));
  const json& rows = full["per_trial"];
  ASSERT_EQ(rows.size(), 2 * results_.size());
  for (std::size_t k = 0; k < results_.size(); ++k) {
    for (int a = 0; a < 2; ++a) {
      const json& row = rows[2 * k + a];
      const ArmReplay& r = results_[k].arms[a].replay;
      const ArmStats& st = r.stats;
      SCOPED_TRACE(row.dump());
      EXPECT_EQ(row["trial"], results_[k].name);
      EXPECT_EQ(row["arm"], a == 0 ? "left" : "right");
      EXPECT_EQ(row["samples"].get<std::int64_t>(), st.samples);
      EXPECT_EQ(row["unreachable_samples"].get<std::int64_t>(), st.samples - st.solved);
      EXPECT_EQ(row["outside_limits_samples"].get<std::int64_t>(), st.solved - st.within_limits);
      EXPECT_DOUBLE_EQ(row["reachable_fraction"].get<double>(), st.reachable_fraction());
      EXPECT_EQ(row["limit_segments"].get<std::size_t>(), r.violations.size());
      std::int64_t m6_hits = 0;
      for (const Segment& v : r.violations) m6_hits += v.joint == "m6";
      EXPECT_EQ(row["limit_segments_by_joint"]["m6"].get<std::int64_t>(), m6_hits);
      EXPECT_DOUBLE_EQ(row["min_yaw"].get<double>(), st.joints[static_cast<int>(Joint::kM5)].min);
      EXPECT_EQ(row["singular_samples"].get<std::int64_t>(), st.singular);
      for (int j = 0; j < kJointCount; ++j) {
        EXPECT_DOUBLE_EQ(row["ranges"][JointName(j)].get<double>(), st.joints[j].range());
        EXPECT_EQ(row["units"]["ranges." + std::string(JointName(j))], IsLengthJoint(j) ? "m" : "rad");
      }
      EXPECT_DOUBLE_EQ(row["needed_ranges"]["m6"].get<double>(), st.needed_m6.range());
      EXPECT_LE(st.needed_m6.range(), st.joints[static_cast<int>(Joint::kM6)].range() + 1e-12);
      EXPECT_EQ(row["winding_turns"].get<std::int64_t>(), st.winding.turns);
      EXPECT_EQ(row["units"]["min_yaw"], "rad");
    }
  }
  // The table: a header with the units, then a row per trial and arm.
  const std::string table = PerTrialTable(full);
  std::istringstream lines(table);
  std::string line;
  std::getline(lines, line);
  EXPECT_NE(line.find("angles in deg, lengths in mm"), std::string::npos) << line;
  std::getline(lines, line);
  EXPECT_NE(line.find("m6 need"), std::string::npos) << line;
  int data_rows = 0;
  while (std::getline(lines, line)) {
    const json& row = rows[data_rows];
    EXPECT_EQ(line.rfind(row["trial"].get<std::string>(), 0), 0u) << line;
    EXPECT_NE(line.find(fmt::format(" {:.0f} ", row["ranges"]["m6"].get<double>() * 180 / kPi)),
              std::string::npos)
        << line;
    ++data_rows;
  }
  EXPECT_EQ(data_rows, static_cast<int>(rows.size()));
  // The pooled summary names the needed roll and gross rotation and the turns shed.
  EXPECT_NE(SummaryTable(full).find("m6*"), std::string::npos);
  EXPECT_NE(SummaryTable(full).find("whole turns of t6 and m6"), std::string::npos);
}

}  // namespace
}  // namespace rtw::replay
