// The haptics jobs (experiments/haptics_jobs.h): the words of the front ends,
// option checks naming the field, and the typed results with the report and
// files they write (a 6 x 6 slab, half a second of the multirate loop, one
// second of the paradigms).
#include "rtwin/experiments/haptics_jobs.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/output.h"
#include "tests/test_support.h"

namespace rtw::experiments {
namespace {

using haptics::MultirateParadigm;
using json = nlohmann::json;

haptics::SlabOptions SmallSlab() {
  haptics::SlabOptions s;
  s.nx = 6;
  s.ny = 6;
  s.width_m = 0.05;
  return s;
}

std::string Read(const std::string& path) {
  std::stringstream s;
  s << std::ifstream(path).rdbuf();
  return s.str();
}

TEST(HapticsJobs, ParseTheWordsOfTheFrontEnds) {
  EXPECT_EQ(ParseMultirateParadigms("all", "paradigm"),
            (std::vector<MultirateParadigm>{MultirateParadigm::kZoh, MultirateParadigm::kLpf,
                                            MultirateParadigm::kLocal, MultirateParadigm::kReduced}));
  EXPECT_EQ(ParseMultirateParadigms("lpf", "paradigm"), std::vector<MultirateParadigm>{MultirateParadigm::kLpf});
  EXPECT_EQ(ParseLocalKind("scaled", "local_kind"), haptics::LocalKind::kScaled);
  EXPECT_STREQ(LocalKindName(haptics::LocalKind::kScaled), "scaled");
  EXPECT_EQ(ParseHapticsTissue("flex", "tissue"), HapticsTissue::kFlex);
  RTW_EXPECT_THROWS_MESSAGE(ParseMultirateParadigms("fast", "--paradigm"), std::invalid_argument,
                            "^--paradigm: 'fast' is not one of zoh, lpf, local, reduced, all$");
  RTW_EXPECT_THROWS_MESSAGE(ParseLocalKind("free", "local_kind"), std::invalid_argument,
                            "^local_kind: 'free' is not one of fixed, scaled$");
  RTW_EXPECT_THROWS_MESSAGE(ParseHapticsTissue("fem", "tissue"), std::invalid_argument,
                            "^tissue: 'fem' is not one of lem, flex$");
}

TEST(HapticsJobs, OptionErrorsNameTheField) {
  HapticsMultirateOptions o;
  EXPECT_NO_THROW(CheckHapticsMultirateOptions(o));
  o.paradigms.clear();
  RTW_EXPECT_THROWS_MESSAGE(CheckHapticsMultirateOptions(o), OptionError, "^paradigm: no paradigm given$");
  o = {};
  o.layers = 21;
  RTW_EXPECT_THROWS_MESSAGE(CheckHapticsMultirateOptions(o), OptionError, "^layers: must be in \\[1, 20\\] \\(got 21\\)$");
  o = {};
  o.order = 0;
  RTW_EXPECT_THROWS_MESSAGE(CheckHapticsMultirateOptions(o), OptionError, "^order: must be in \\[1, 10000\\]");
  o = {};
  o.pad.vertices_per_cell = 9;
  RTW_EXPECT_THROWS_MESSAGE(CheckHapticsMultirateOptions(o), OptionError, "^vertices_per_cell: must be in \\[1, 8\\]");
  // Past what MuJoCo compiles in bounded work: refused before any work.
  o = {};
  o.pad.cells = 17;
  RTW_EXPECT_THROWS_MESSAGE(CheckHapticsMultirateOptions(o), OptionError, "^cells: must be in \\[2, 16\\] \\(got 17\\)$");
  // Each in range, together a 129 x 129 vertex grid.
  o.pad.cells = 16;
  o.pad.vertices_per_cell = 8;
  RTW_EXPECT_THROWS_MESSAGE(CheckHapticsMultirateOptions(o), OptionError,
                            "^vertices_per_cell: cells x vertices_per_cell must be at most 48, a 49 x 49 x 3 vertex "
                            "grid \\(got 16 x 8\\)$");
  o.pad.vertices_per_cell = 3;
  EXPECT_NO_THROW(CheckHapticsMultirateOptions(o));
  // The flex run's work: 7,203 vertices x 10,000 steps > 5e7 vertex-steps.
  o.tissue = HapticsTissue::kFlex;
  o.o.duration_s = 10;
  RTW_EXPECT_THROWS_MESSAGE(CheckHapticsMultirateOptions(o), OptionError,
                            "^duration: 10 s: the flex pad's 7203 vertices .* = 7.2e\\+07 vertex-steps, above the "
                            "limit 5e\\+07");
  o.o.duration_s = 6;
  EXPECT_NO_THROW(CheckHapticsMultirateOptions(o));
  // The flex pad's reduced paradigm is checked on the flex pad only.
  o = {};
  o.flex_reduced.rel_tol = 0;
  EXPECT_NO_THROW(CheckHapticsMultirateOptions(o));
  o.tissue = HapticsTissue::kFlex;
  RTW_EXPECT_THROWS_MESSAGE(CheckHapticsMultirateOptions(o), OptionError, "^rel_tol: must be in \\(0, 1\\) \\(got 0\\)$");
  HapticsLocalOptions l;
  l.layers = 0;
  RTW_EXPECT_THROWS_MESSAGE(RunHapticsLocal(l), OptionError, "^layers: must be in \\[1, 20\\] \\(got 0\\)$");
  l.layers = 1;
  l.slab.young_pa = -5;
  RTW_EXPECT_THROWS_MESSAGE(RunHapticsLocal(l), OptionError, "^young: must be > 0 Pa$");
}

TEST(HapticsJobs, ParadigmsResultAndItsReport) {
  HapticsParadigmsOptions o;
  o.o.duration_s = 1.0;
  const HapticsParadigmsResult r = RunHapticsParadigms(o);
  ASSERT_EQ(r.run.paradigms.size(), 4u);
  for (const haptics::ParadigmResult& p : r.run.paradigms) {
    EXPECT_EQ(r.report["paradigms"][p.name]["snr_db"], p.snr_db) << p.name;
  }
  EXPECT_TRUE(r.sweep.is_null());
  EXPECT_EQ(r.trace["time_s"].size(), r.run.time_s.size());
  o.o.model_rate_hz = 2000;
  RTW_EXPECT_THROWS_MESSAGE(RunHapticsParadigms(o), OptionError, "^model_rate_hz: ");
}

TEST(HapticsJobs, ReduceResultAndItsReport) {
  HapticsReduceOptions o;
  o.slab = SmallSlab();
  o.order = 6;
  const HapticsReduceResult r = RunHapticsReduce(o);
  EXPECT_EQ(r.reduction.reduced.states(), 6);
  EXPECT_EQ(r.report["full_order"], r.full.states());
  EXPECT_EQ(r.report["hinf_error"], r.reduction.hinf_error);
  EXPECT_EQ(r.states["states"].size(), 6u);
  // Each matrix's units: a unit per row and per column (docs/formats.md):
  // the mesh states m then m/s, the balanced ones sqrt(N m s).
  const int n = r.full.states();
  const json full = SystemJson(r.full, "full", LtiCoordinates::kMesh);
  ASSERT_EQ(full["A_units"]["rows"].size(), static_cast<size_t>(n));
  EXPECT_EQ(full["A_units"]["columns"][0], "m");
  EXPECT_EQ(full["A_units"]["columns"][n / 2 - 1], "m");
  EXPECT_EQ(full["A_units"]["columns"][n / 2], "m/s");
  EXPECT_EQ(full["A_units"]["rows"][n - 1], "m/s^2");
  EXPECT_EQ(full["B_units"], (json{{"rows", full["A_units"]["rows"]}, {"columns", {"m", "m"}}}));
  EXPECT_EQ(full["C_units"], (json{{"rows", {"N", "N"}}, {"columns", full["A_units"]["columns"]}}));
  EXPECT_EQ(full["D_units"], (json{{"rows", {"N", "N"}}, {"columns", {"m", "m"}}}));
  EXPECT_EQ(full["E_units"], (json{{"rows", {"N", "N"}}, {"columns", {"m/s", "m/s"}}}));
  const json red = SystemJson(r.reduction.reduced, "reduced", LtiCoordinates::kBalanced);
  EXPECT_EQ(red["A_units"], (json{{"rows", std::vector<std::string>(6, "sqrt(N m/s)")},
                                  {"columns", std::vector<std::string>(6, "sqrt(N m s)")}}));
  EXPECT_EQ(red["units"], (json{{"states", "count"}}));
  o.order = 999;
  RTW_EXPECT_THROWS_MESSAGE(RunHapticsReduce(o), OptionError, "^order: 999 is above the full order [0-9]+$");
  o.order = 0;
  o.tol = 0;
  RTW_EXPECT_THROWS_MESSAGE(RunHapticsReduce(o), OptionError, testing::Exactly("tol: must be in (0, 1] (got 0)"));
  o.tol = NAN;
  RTW_EXPECT_THROWS_MESSAGE(RunHapticsReduce(o), OptionError, testing::Exactly("tol: must be in (0, 1] (got nan)"));
  o.tol = 1e-6;
  o.slab.nx = o.slab.ny = 60;  // a dense model of ~15,000 states would not fit in memory
  RTW_EXPECT_THROWS_MESSAGE(RunHapticsReduce(o), OptionError,
                            testing::Exactly("mesh: NX x NY must be at most 576 elements, 24x24 (got 60x60)"));
}

TEST(HapticsJobs, LocalResultAndItsFiles) {
  HapticsLocalOptions o;
  o.slab = SmallSlab();
  const HapticsLocalResult r = RunHapticsLocal(o);
  ASSERT_EQ(r.models.size(), 3u);
  EXPECT_EQ(r.models[0].name, "local_fixed");
  EXPECT_EQ(r.models[2].name, "reduced_same_order");
  for (const LocalModelSummary& m : r.models) {
    EXPECT_EQ(r.report[m.name]["states"], m.states) << m.name;
    EXPECT_EQ(r.report[m.name]["hinf_error"], m.hinf_error) << m.name;
  }
  EXPECT_EQ(r.models[0].states, 20);
  const std::string dir = rtw::testing::TempPath("haptics_local");
  std::filesystem::remove_all(dir);
  OutputFolder out(dir, "haptics local", nullptr);
  WriteHapticsLocal(r, &out);
  out.Commit();
  EXPECT_EQ(Read(dir + "/report.json"), r.report.dump(1) + "\n");
  EXPECT_EQ(Read(dir + "/.rtwin-output"),
            "rtwin output set written by: haptics local\nfiles: bode.json chain_bode.json scaling.json "
            "local_fixed.json local_scaled.json report.json\n");
}

TEST(HapticsJobs, MultirateResultPerParadigm) {
  HapticsMultirateOptions o;
  o.slab = SmallSlab();
  o.o.duration_s = 0.5;
  o.paradigms = {MultirateParadigm::kLocal, MultirateParadigm::kZoh};
  const HapticsMultirateResult r = RunHapticsMultirate(o);
  ASSERT_EQ(r.paradigms, o.paradigms);
  ASSERT_EQ(r.runs.size(), 2u);
  EXPECT_EQ(r.report["local_kind"], "fixed");
  EXPECT_EQ(r.report["paradigms"]["local"]["snr_db"], r.runs[0].snr_normal_db);
  EXPECT_EQ(r.report["paradigms"]["zoh"]["intersample_states"], r.runs[1].local_states);
  EXPECT_GT(r.runs[0].snr_normal_db, r.runs[1].snr_normal_db);
  EXPECT_EQ(r.trace["runs"][0]["paradigm"], "local");
  const std::string dir = rtw::testing::TempPath("haptics_multirate");
  std::filesystem::remove_all(dir);
  OutputFolder out(dir, "haptics multirate", nullptr);
  WriteHapticsMultirate(r, &out);
  out.Commit();
  EXPECT_EQ(Read(dir + "/trace.json"), r.trace.dump(1) + "\n");
  EXPECT_EQ(Read(dir + "/report.json"), r.report.dump(1) + "\n");
}

}  // namespace
}  // namespace rtw::experiments
