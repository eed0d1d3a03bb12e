// Joint statistics: fixed histogram grid, exact merging, JSON round trip.
#include "rtwin/replay/statistics.h"

#include <cmath>
#include <map>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "tests/replay/test_util.h"
#include "tests/test_support.h"

namespace rtw::replay {
namespace {

using testing::Exactly;

TEST(StatisticsTest, HistogramBinsSitOnAFixedGrid) {
  JointStats s;
  s.bin_width = HistogramBinWidth(static_cast<int>(Joint::kL1));
  EXPECT_DOUBLE_EQ(s.bin_width, 1e-3);
  EXPECT_DOUBLE_EQ(HistogramBinWidth(static_cast<int>(Joint::kM6)), 5.0 * kPi / 180.0);
  s.Add(0.4005);   // bin 400
  s.Add(0.4019);   // bin 401
  s.Add(0.3981);   // bin 398
  s.Add(-0.0005);  // bin -1
  EXPECT_EQ(s.first_bin, -1);
  ASSERT_EQ(s.counts.size(), 403u);
  EXPECT_EQ(s.counts[0], 1);
  EXPECT_EQ(s.counts[399], 1);
  EXPECT_EQ(s.counts[400], 0);
  EXPECT_EQ(s.counts[401], 1);
  EXPECT_EQ(s.counts[402], 1);
  EXPECT_EQ(s.count, 4);
  EXPECT_DOUBLE_EQ(s.min, -0.0005);
  EXPECT_DOUBLE_EQ(s.max, 0.4019);
  EXPECT_DOUBLE_EQ(s.range(), 0.4024);
}

// Add's inline fast path and its growing slow path give the histogram of
// the definition: bin floor(x / w), min, max, count, for values on both
// sides of zero and on bin edges.
TEST(StatisticsTest, AddCountsEverySampleInItsBin) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  JointStats s;
  s.bin_width = HistogramBinWidth(static_cast<int>(Joint::kT6));
  std::map<std::int64_t, std::int64_t> want;
  double lo = 1e9, hi = -1e9;
  for (int k = 0; k < 20000; ++k) {
    const double x = k % 10 == 0 ? s.bin_width * std::round(u(rng) / s.bin_width) : u(rng);
    s.Add(x);
    ++want[static_cast<std::int64_t>(std::floor(x / s.bin_width))];
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  EXPECT_EQ(s.count, 20000);
  EXPECT_EQ(s.min, lo);
  EXPECT_EQ(s.max, hi);
  ASSERT_EQ(s.first_bin, want.begin()->first);
  ASSERT_EQ(static_cast<std::int64_t>(s.counts.size()), want.rbegin()->first - s.first_bin + 1);
  for (std::size_t i = 0; i < s.counts.size(); ++i) {
    const auto it = want.find(s.first_bin + static_cast<std::int64_t>(i));
    EXPECT_EQ(s.counts[i], it == want.end() ? 0 : it->second) << "bin " << s.first_bin + i;
  }
}

// AddMany is Add in a loop, field for field and bit for bit, also where
// the histogram grows mid-block (on either side) and at signed zeros.
TEST(StatisticsTest, AddManyEqualsAddOneByOne) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n(0.0, 1.5);
  std::vector<double> x;
  for (int k = 0; k < 5000; ++k) {
    const int kind = static_cast<int>(rng() % 50);
    x.push_back(kind == 0   ? -0.0
                : kind == 1 ? 0.0
                : kind == 2 ? 40.0 * n(rng)  // a bin far out: the histogram grows
                            : n(rng));
  }
  for (const std::size_t block : {std::size_t{1}, std::size_t{7}, std::size_t{512}, x.size()}) {
    JointStats one, many;
    one.bin_width = many.bin_width = HistogramBinWidth(static_cast<int>(Joint::kT6));
    for (const double v : x) one.Add(v);
    for (std::size_t i = 0; i < x.size(); i += block) {
      many.AddMany(x.data() + i, std::min(block, x.size() - i));
    }
    EXPECT_EQ(many.count, one.count) << block;
    EXPECT_EQ(std::signbit(many.min), std::signbit(one.min)) << block;
    EXPECT_EQ(many.min, one.min) << block;
    EXPECT_EQ(many.max, one.max) << block;
    EXPECT_EQ(many.first_bin, one.first_bin) << block;
    EXPECT_EQ(many.counts, one.counts) << block;
  }
  JointStats empty;
  empty.bin_width = 1.0;
  empty.AddMany(x.data(), 0);
  EXPECT_EQ(empty.count, 0);
}

TEST(StatisticsTest, MergeEqualsOneRun) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 2.0);
  ArmStats all, a, b;
  for (int i = 0; i < 2000; ++i) {
    ArmStats& part = i % 3 == 0 ? a : b;
    double v[kJointCount];
    for (int j = 0; j < kJointCount; ++j) v[j] = n(rng) * (j + 1);
    for (ArmStats* s : {&all, &part}) {
      ++s->samples;
      ++s->recorded;
      for (int j = 0; j < kJointCount; ++j) s->joints[j].Add(v[j]);
    }
  }
  a.min_normalized_margin = -0.2;
  b.min_normalized_margin = 0.1;
  a.joints[4].min_margin = 0.3;
  ArmStats merged = a;
  merged.Merge(b);
  EXPECT_EQ(merged.samples, all.samples);
  EXPECT_DOUBLE_EQ(merged.min_normalized_margin, -0.2);
  EXPECT_DOUBLE_EQ(merged.joints[4].min_margin, 0.3);
  for (int j = 0; j < kJointCount; ++j) {
    EXPECT_EQ(merged.joints[j].count, all.joints[j].count);
    EXPECT_DOUBLE_EQ(merged.joints[j].min, all.joints[j].min);
    EXPECT_DOUBLE_EQ(merged.joints[j].max, all.joints[j].max);
    EXPECT_EQ(merged.joints[j].first_bin, all.joints[j].first_bin);
    EXPECT_EQ(merged.joints[j].counts, all.joints[j].counts);
  }
  // Merging an empty one changes nothing.
  ArmStats empty;
  ArmStats m2 = merged;
  m2.Merge(empty);
  EXPECT_EQ(m2.joints[2].counts, merged.joints[2].counts);
  empty.Merge(merged);
  EXPECT_EQ(empty.joints[2].counts, merged.joints[2].counts);
}

TEST(StatisticsTest, JsonRoundTrip) {
  ArmStats s;
  s.recorded = 12;
  s.idle = 2;
  s.samples = 10;
  s.solved = 9;
  s.within_limits = 7;
  s.singular = 1;
  s.min_normalized_margin = -0.05;
  for (int j = 0; j < kJointCount; ++j) {
    for (int k = 0; k < 9; ++k) s.joints[j].Add(0.01 * k * (j + 1) - 0.02);
  }
  s.joints[0].min_margin = 0.012;
  s.needed_m6.Add(-0.25);
  s.needed_m6.Add(0.5);
  s.winding.turns = 3;
  s.winding.net_turns = -1;
  s.winding.rotation = 21.5;
  const nlohmann::json j = ToJson(s);
  EXPECT_DOUBLE_EQ(j["reachable_fraction"].get<double>(), 0.7);
  EXPECT_DOUBLE_EQ(j["ranges"]["m5"]["range"].get<double>(), 0.08 * 5);
  EXPECT_TRUE(j["min_margin"]["m4"].is_null());  // no limit
  const ArmStats back = ArmStatsFromJson(nlohmann::json::parse(j.dump()), "test");
  EXPECT_EQ(back.within_limits, 7);
  EXPECT_DOUBLE_EQ(back.min_normalized_margin, -0.05);
  for (int k = 0; k < kJointCount; ++k) {
    EXPECT_EQ(back.joints[k].counts, s.joints[k].counts);
    EXPECT_EQ(back.joints[k].first_bin, s.joints[k].first_bin);
    EXPECT_DOUBLE_EQ(back.joints[k].min, s.joints[k].min);
    EXPECT_DOUBLE_EQ(back.joints[k].min_margin, s.joints[k].min_margin);
  }
  // The needed ranges and the winding (t6 has no sample: nulls).
  EXPECT_DOUBLE_EQ(j["needed_ranges"]["m6"]["range"].get<double>(), 0.75);
  EXPECT_TRUE(j["needed_ranges"]["t6"]["range"].is_null());
  EXPECT_EQ(back.needed_m6.count, 2);
  EXPECT_DOUBLE_EQ(back.needed_m6.min, -0.25);
  EXPECT_DOUBLE_EQ(back.needed_m6.max, 0.5);
  EXPECT_EQ(back.needed_t6.count, 0);
  EXPECT_EQ(back.winding.turns, 3);
  EXPECT_EQ(back.winding.net_turns, -1);
  EXPECT_DOUBLE_EQ(back.winding.rotation, 21.5);
  ArmStats twice = back;
  twice.Merge(back);
  EXPECT_EQ(twice.winding.turns, 6);
  EXPECT_DOUBLE_EQ(twice.needed_m6.range(), 0.75);
  nlohmann::json no_winding = j;
  no_winding["winding"].erase("turns");
  RTW_EXPECT_THROWS_MESSAGE(ArmStatsFromJson(no_winding, "x.json"), std::exception,
                            "^x\\.json: field 'winding\\.turns': missing$");
  nlohmann::json bad = j;
  bad["ranges"].erase("t6");
  RTW_EXPECT_THROWS_MESSAGE(ArmStatsFromJson(bad, "x.json"), std::exception,
                            "^x\\.json: field 'ranges\\.t6': missing$");
  nlohmann::json negative = j;
  negative["histograms"]["m5"]["counts"][0] = -1;
  RTW_EXPECT_THROWS_MESSAGE(ArmStatsFromJson(negative, "x.json"), std::exception,
                            "^x\\.json: field 'histograms\\.m5\\.counts\\[0\\]': -1 is out of range");

  Segment seg;
  seg.trial = "a";
  seg.joint = "m5";
  seg.t_start = 1.5;
  seg.t_end = 2.0;
  seg.margin = -0.1;
  seg.worst = 1.67;
  seg.samples = 51;
  const Segment sb = SegmentFromJson(ToJson(seg, true), "s");
  EXPECT_EQ(sb.trial, "a");
  EXPECT_EQ(sb.joint, "m5");
  EXPECT_DOUBLE_EQ(sb.margin, -0.1);
  EXPECT_EQ(sb.samples, 51);
  EXPECT_FALSE(ToJson(seg, false).contains("trial"));
  // The units of its numbers: m5 is an angle; l1 a length.
  const nlohmann::json rad = {{"t_start", "s"}, {"t_end", "s"}, {"margin", "rad"}, {"worst", "rad"}};
  EXPECT_EQ(ToJson(seg, false)["units"], rad);
  seg.joint = "l1";
  EXPECT_EQ(ToJson(seg, false)["units"]["margin"], "m");
}

}  // namespace
}  // namespace rtw::replay
