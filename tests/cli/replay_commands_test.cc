// rtwin replay, replay-merge, synth-trial and ports end to end: real
// processes on real files (the bundled trials and fixtures written here).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rtwin/replay/dynamic_replay.h"
#include "tests/replay/test_util.h"
#include "tests/test_support.h"

namespace rtw::replay {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::ReadFile;
using testing::TempDir;
using testing::WriteFile;

using rtw::testing::RunResult;
using rtw::testing::RunRtwin;

std::string Source(const std::string& rel) { return std::string(RTW_SOURCE_DIR) + "/" + rel; }

json Report(const std::string& dir) { return json::parse(ReadFile(dir + "/report.json")); }

TEST(ReplayCliTest, HelpOnEverySubcommand) {
  for (const char* sub : {"replay", "replay-merge", "synth-trial", "ports"}) {
    const RunResult r = RunRtwin(std::string(sub) + " --help");
    EXPECT_EQ(r.status, 0) << sub;
    EXPECT_NE(r.out.find("--out"), std::string::npos) << sub;
  }
}

// --per-trial prints the report's per_trial rows as a table before the
// summary (and only then); the rows are in report.json either way.
TEST(ReplayCliTest, PerTrialPrintsTheRowsOfTheReport) {
  const std::string dir = TempDir("cli_per_trial");
  for (const char* seed : {"1", "2"}) {
    ASSERT_EQ(RunRtwin(fmt::format("synth-trial --seed {0} --duration 30 --rate 20 --out {1}/t{0}.csv",
                                   seed, dir))
                  .status,
              0);
  }
  const RunResult r = RunRtwin(
      fmt::format("replay {0}/t1.csv {0}/t2.csv --per-trial --no-plots --out {0}/out", dir));
  ASSERT_EQ(r.status, 0) << r.err;
  const json report = Report(dir + "/out");
  ASSERT_EQ(report["per_trial"].size(), 4u);
  EXPECT_NE(r.out.find(PerTrialTable(report)), std::string::npos) << r.out;
  EXPECT_LT(r.out.find("Per trial (4 row(s)"), r.out.find("Joint ranges needed")) << r.out;
  const RunResult plain =
      RunRtwin(fmt::format("replay {0}/t1.csv {0}/t2.csv --no-plots --out {0}/plain", dir));
  ASSERT_EQ(plain.status, 0) << plain.err;
  EXPECT_EQ(plain.out.find("Per trial"), std::string::npos) << plain.out;
  EXPECT_EQ(Report(dir + "/plain")["per_trial"], report["per_trial"]);
}

TEST(ReplayCliTest, SynthTrialThenReplayWritesTheDocumentedOutputs) {
  const std::string dir = TempDir("cli_e2e");
  const RunResult s = RunRtwin(
      fmt::format("synth-trial --seed 3 --target 5 --duration 45 --rate 50 --out {}/t.csv", dir));
  ASSERT_EQ(s.status, 0) << s.err;
  EXPECT_NE(s.out.find("45.0 s at 50 Hz (2251 samples per hand"), std::string::npos) << s.out;
  const RunResult r = RunRtwin(fmt::format("replay {0}/t.csv --out {0}/out --progress", dir),
                               "RTWIN_PYTHON=/nonexistent/python");
  ASSERT_EQ(r.status, 0) << r.err;
  // The Table 3.2-style summary on stdout.
  EXPECT_NE(r.out.find("Joint ranges needed by the motion (1 trial(s), as_built limits"),
            std::string::npos)
      << r.out;
  for (const char* row : {"\nm6 ", "\nm5 ", "\nt6 ", "\nl3 ", "\nl2 ", "\nl1 "}) {
    EXPECT_NE(r.out.find(row), std::string::npos) << row;
  }
  // Plots: Python missing is a warning, not a failure; the progress bar ran.
  EXPECT_NE(r.err.find("rtwin: warning: plots skipped: no Python interpreter at "
                       "/nonexistent/python (set RTWIN_PYTHON)"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("replay ["), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("100% 4502/4502"), std::string::npos) << r.err;

  const json report = Report(dir + "/out");
  EXPECT_EQ(report["schema"], "rtwin.replay.report/1");
  EXPECT_EQ(report["limits"], "as_built");
  for (const char* arm : {"left", "right"}) {
    const json& a = report["arms"][arm];
    EXPECT_EQ(a["samples"].get<int>(), 2251) << arm;
    // The fractions are the counts over the samples.
    EXPECT_NEAR(a["reachable_fraction"].get<double>(),
                a["within_limits"].get<double>() / a["samples"].get<double>(), 1e-12)
        << arm;
    EXPECT_NEAR(a["solved_fraction"].get<double>(), a["solved"].get<double>() / a["samples"].get<double>(),
                1e-12)
        << arm;
    for (const char* j : {"l1", "l2", "l3", "t6", "m5", "m6", "m4"}) {
      const json& rg = a["ranges"][j];
      EXPECT_NEAR(rg["range"].get<double>(), rg["max"].get<double>() - rg["min"].get<double>(),
                  1e-12)
          << j;
    }
    for (const char* list : {"violations", "singular_segments"}) {
      ASSERT_TRUE(a[list].is_array());
      for (const json& seg : a[list]) {
        for (const char* k : {"joint", "t_start", "t_end", "margin"}) {
          EXPECT_TRUE(seg.contains(k)) << list << " " << k;
        }
        EXPECT_LE(seg["t_start"].get<double>(), seg["t_end"].get<double>());
        EXPECT_LT(seg["margin"].get<double>(), 0.0);
      }
    }
  }
  // Target 5 (tilted, turned): the right arm's yaw exceeds the as-built 90 deg.
  EXPECT_FALSE(report["arms"]["right"]["violations"].empty());
  // joints_<arm>.csv: the documented columns, one row per sample.
  for (const char* arm : {"left", "right"}) {
    std::ifstream in(fmt::format("{}/out/joints_{}.csv", dir, arm));
    std::string line, header;
    int rows = 0;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      if (header.empty()) {
        header = line;
      } else {
        ++rows;
      }
    }
    EXPECT_EQ(header, "t,status,l1,l2,l3,t1,t2,t3,t4,t5,t6,m4,m5,m6");
    EXPECT_EQ(rows, 2251);
  }
  // No temporary files left behind.
  for (const auto& e : fs::directory_iterator(dir + "/out")) {
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << e.path();
  }
}

TEST(ReplayCliTest, BundledTrialsReplay) {
  const std::string dir = TempDir("cli_bundled");
  const RunResult r = RunRtwin(fmt::format("replay {} --out {}/synth --no-plots",
                                           Source("data/trials/synth_target1_seed1.csv"), dir));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Report(dir + "/synth")["arms"]["right"]["samples"].get<int>(), 6001);

  // The real d-lfd trial with its documented placement.
  const RunResult d = RunRtwin(fmt::format("replay {} --placement {} --out {}/dlfd --no-plots",
                                           Source("data/trials/dlfd/Arm1_Test_10_CPose.csv"),
                                           Source("data/trials/dlfd/placement.json"), dir));
  ASSERT_EQ(d.status, 0) << d.err;
  const json report = Report(dir + "/dlfd");
  ASSERT_EQ(report["trials"].size(), 1u);
  EXPECT_EQ(report["trials"][0]["name"], "Test_10");
  EXPECT_EQ(report["trials"][0]["arms"]["right"]["stream"], "arm1");
  EXPECT_EQ(report["trials"][0]["arms"]["left"]["stream"], "arm2");
  for (const char* arm : {"left", "right"}) {
    const json& a = report["arms"][arm];
    EXPECT_EQ(a["samples"].get<int>(), 183);
    EXPECT_DOUBLE_EQ(a["solved_fraction"].get<double>(), 1.0) << arm;
    // Leg lengths in the stroke (the placement keeps the tool near the target).
    for (const char* leg : {"l1", "l2", "l3"}) {
      EXPECT_GT(a["ranges"][leg]["min"].get<double>(), 0.33) << arm << leg;
      EXPECT_LT(a["ranges"][leg]["max"].get<double>(), 0.47) << arm << leg;
    }
  }
  // The needle arm turns the needle about the jaw axis: a large roll range.
  EXPECT_GT(report["arms"]["right"]["ranges"]["m6"]["range"].get<double>(), 1.0);
}

// The joint trajectory drives the MuJoCo twin: the simulated tool tips follow
// the analytic ones where the commands are in the joint ranges, the samples
// the servo clamps are counted apart, and the loops stay closed.
TEST(ReplayCliTest, SimDrivesTheTwin) {
  const std::string dir = TempDir("cli_sim");
  ASSERT_EQ(RunRtwin(fmt::format("synth-trial --seed 3 --duration 26 --out {}/t.csv", dir)).status,
            0);
  const RunResult r = RunRtwin(fmt::format("replay {0}/t.csv --sim --no-plots --out {0}/out", dir));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Report(dir + "/out")["complete"], true);
  const json sim = Report(dir + "/out")["trials"][0]["sim"];
  EXPECT_EQ(sim["complete"], true);
  EXPECT_FALSE(sim.contains("fault"));
  EXPECT_EQ(sim["steps"], 26000);
  for (const char* arm : {"left", "right"}) {
    const json& a = sim["arms"][arm];
    ASSERT_TRUE(a["active"].get<bool>()) << arm;
    EXPECT_GT(a["samples"].get<int>(), 20000);
    // Where the command stays in the joint ranges and the arm touches nothing
    // rigid the tip follows within 5 mm rms; clamped samples (the twin stops at
    // its limits) and samples in contact (the synthetic motion ignores the
    // other tool, the box walls and the arm's own links) are reported apart.
    EXPECT_LT(a["tip_error_rms_free"].get<double>(), 0.005) << arm;
    EXPECT_GT(a["free_samples"].get<int>(), 10000) << arm;
    EXPECT_LE(a["free_samples"].get<int>(), a["reachable_samples"].get<int>()) << arm;
    EXPECT_LE(a["tip_error_max_free"].get<double>(), a["tip_error_max_reachable"].get<double>());
    EXPECT_GT(a["tip_error_rms"].get<double>(), 0.0) << arm;
    EXPECT_LT(a["max_equality_residual"].get<double>(), 1e-3) << arm;
    // Samples the servo clamped to the joint ranges are reported apart.
    EXPECT_EQ(a["clamped_samples"].get<int>() + a["reachable_samples"].get<int>(),
              a["samples"].get<int>())
        << arm;
    EXPECT_LE(a["tip_error_max_reachable"].get<double>(), a["tip_error_max"].get<double>());
    std::printf(
        "%s: %d of %d samples clamped, %d in contact; tip error rms %.3g m (all), %.3g m "
        "(reachable), %.3g m (reachable, free)\n",
        arm, a["clamped_samples"].get<int>(), a["samples"].get<int>(),
        a["contact_samples"].get<int>(), a["tip_error_rms"].get<double>(),
        a["tip_error_rms_reachable"].get<double>(), a["tip_error_rms_free"].get<double>());
  }
  // Contact counts and first times agree (-1: never).
  for (const char* kind : {"arm_arm", "arm_box"}) {
    const json& c = sim["contacts"];
    EXPECT_EQ(c[std::string(kind) + "_steps"].get<int>() == 0,
              c["first_" + std::string(kind)].get<double>() < 0)
        << kind;
  }
  EXPECT_NE(r.out.find("tool-tip error rms"), std::string::npos);
  // Contacts by kind, in control steps; the terminal prints the JSON's numbers.
  for (const char* arm : {"left", "right"}) {
    const json& a = sim["arms"][arm];
    const json& c = a["contact_steps"];
    EXPECT_EQ(c["other_arm"], sim["contacts"]["arm_arm_steps"]) << arm;
    EXPECT_LE(c["box"].get<int>(), sim["contacts"]["arm_box_steps"].get<int>()) << arm;
    for (const char* kind : {"self", "other_arm", "box", "other"}) {
      EXPECT_LE(c[kind].get<int>(), c["any"].get<int>()) << arm << " " << kind;
    }
    EXPECT_LE(c["any"].get<int>(), c["self"].get<int>() + c["other_arm"].get<int>() +
                                        c["box"].get<int>() + c["other"].get<int>())
        << arm;
    EXPECT_LE(a["contact_samples"].get<int>(), c["any"].get<int>()) << arm;
  }
  const std::string name = Report(dir + "/out")["trials"][0]["name"].get<std::string>();
  EXPECT_NE(r.out.find(SimContactLine(name, sim)), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("self "), std::string::npos) << r.out;
}

// A fault in the twin (here a scene that goes unstable after ~0.19 s) stops
// replay --sim with the time and the cause, exit 3; the output folder keeps
// the kinematic results and the simulation up to the fault, marked
// incomplete, later trials are not simulated, and replay-merge refuses it.
TEST(ReplayCliTest, SimFaultKeepsTheResultsMarkedIncomplete) {
  const std::string dir = TempDir("cli_sim_fault");
  for (const char* name : {"a", "b"}) {
    ASSERT_EQ(RunRtwin(fmt::format("synth-trial --seed 3 --duration 26 --out {}/{}.csv", dir, name))
                  .status,
              0);
  }
  const std::string scene = rtw::testing::WriteUnstableScene(dir);
  const RunResult r = RunRtwin(fmt::format(
      "replay {0}/a.csv {0}/b.csv --sim --sim-scene {1} --no-plots --out {0}/out", dir, scene));
  EXPECT_EQ(r.status, 3) << r.err;
  EXPECT_NE(r.err.find("rtwin: simulation stopped at t = "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("marked incomplete"), std::string::npos) << r.err;
  const json report = Report(dir + "/out");
  EXPECT_EQ(report["complete"], false);
  const double t = report["fault"]["time_s"].get<double>();
  EXPECT_GT(t, 0.1);
  EXPECT_LT(t, 0.3);
  EXPECT_NE(report["fault"]["cause"].get<std::string>().find("joint 'unstable_probe'"),
            std::string::npos)
      << report["fault"];
  EXPECT_EQ(report["fault"]["trial"], report["trials"][0]["name"]);
  const json& sim = report["trials"][0]["sim"];
  EXPECT_EQ(sim["complete"], false);
  EXPECT_EQ(sim["fault"]["time_s"], report["fault"]["time_s"]);
  // The figures cover the steps before the fault.
  EXPECT_EQ(sim["steps"].get<int>(), static_cast<int>(std::lround(t / 0.001)) - 1);
  EXPECT_GT(sim["arms"]["left"]["samples"].get<int>(), 0);
  EXPECT_FALSE(report["trials"][1].contains("sim"));
  EXPECT_EQ(report["trials"].size(), 2u);
  EXPECT_TRUE(fs::exists(dir + "/out/joints_left.csv"));
  for (const auto& e : fs::directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
  }
  const RunResult m =
      RunRtwin(fmt::format("replay-merge {0}/out --out {0}/merged --no-plots", dir));
  EXPECT_EQ(m.status, 2);
  EXPECT_NE(m.err.find("incomplete replay output"), std::string::npos) << m.err;
  EXPECT_FALSE(fs::exists(dir + "/merged"));
}

TEST(ReplayCliTest, JigsawsFixtureReplays) {
  const std::string dir = TempDir("cli_jigsaws");
  std::string text;
  for (int i = 0; i < 90; ++i) {
    std::string row;
    for (int k = 0; k < 38; ++k) row += "0.0 ";
    for (double x : {0.03, -0.04}) {
      const double c = std::cos(0.01 * i), s = std::sin(0.01 * i);
      // Tool tip near the target, pointing down; 3-digit rotations (off unit).
      row += fmt::format("{:.4f} {:.4f} {:.4f} ", x, 0.01 * std::sin(0.1 * i), 0.01);
      row += fmt::format("{:.3f} {:.3f} 0 {:.3f} {:.3f} 0 0 0 1 ", c, -s, s, c);
      row += "0 0 0 0 0 0 0.1 ";
    }
    text += row + "\n";
  }
  WriteFile(dir + "/Suturing_X001.txt", text);
  const RunResult r =
      RunRtwin(fmt::format("replay {0}/Suturing_X001.txt --out {0}/out --no-plots", dir));
  ASSERT_EQ(r.status, 0) << r.err;
  const json report = Report(dir + "/out");
  EXPECT_EQ(report["trials"][0]["format"], "jigsaws");
  EXPECT_GT(report["trials"][0]["reader"]["max_orthonormality_error"].get<double>(), 1e-5);
  EXPECT_EQ(report["arms"]["left"]["samples"].get<int>(), 90);
  EXPECT_DOUBLE_EQ(report["arms"]["left"]["solved_fraction"].get<double>(), 1.0);
  // Without --placement a JIGSAWS trial gets the JIGSAWS placement (its
  // geometry: tests/replay/placement_test.cc).
  EXPECT_EQ(report["placement"], "(JIGSAWS default)");
  const json& left = report["trials"][0]["arms"]["left"]["placement"];
  EXPECT_EQ(left["stream"], "left");
  // --placement replaces it.
  const std::string box = WriteFile(dir + "/box.json", R"({"comment": "identity"})");
  const RunResult q = RunRtwin(fmt::format(
      "replay {0}/Suturing_X001.txt --placement {1} --out {0}/out2 --no-plots", dir, box));
  ASSERT_EQ(q.status, 0) << q.err;
  EXPECT_EQ(Report(dir + "/out2")["placement"], box);
}

TEST(ReplayCliTest, BadInputExitsTwoAndWritesNothing) {
  const std::string dir = TempDir("cli_bad");
  const std::string bad = WriteFile(dir + "/bad.csv",
                                    "t,arm,x,y,z,qw,qx,qy,qz\n0,left,0,0,0,1,0,0,0\n"
                                    "0.1,left,0,0,0,0.9,0,0,0\n");
  const RunResult r = RunRtwin(fmt::format("replay {} --out {}/out", bad, dir));
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, fmt::format("rtwin: error: {}:3:16: column 'qw': quaternion (qw,qx,qy,qz) "
                               "has norm 0.9, off unit by 0.1 > 1e-06\n",
                               bad));
  EXPECT_FALSE(fs::exists(dir + "/out"));
  // A good trial after a bad one: still nothing is written.
  RunRtwin(fmt::format("synth-trial --duration 30 --rate 20 --out {}/good.csv", dir));
  EXPECT_EQ(RunRtwin(fmt::format("replay {0}/good.csv {1} --out {0}/out", dir, bad)).status, 2);
  EXPECT_FALSE(fs::exists(dir + "/out"));

  // --sim with ports that are not the scene's.
  const std::string moved = WriteFile(
      dir + "/moved.json",
      R"({"arms": {"left": {"X_SF": {"p": [-0.12, 0, 0.17], "q": [1, 0, 0, 0]}}}})");
  const RunResult sim =
      RunRtwin(fmt::format("replay {0}/good.csv --sim --placement {1} --out {0}/out", dir, moved));
  EXPECT_EQ(sim.status, 2) << sim.err;
  EXPECT_NE(sim.err.find("--sim: the left port of the placement is not the scene's"),
            std::string::npos)
      << sim.err;
  const std::string placement = WriteFile(dir + "/p.json", R"({"arms": {"left": {"stream": "x"}}})");
  const RunResult p =
      RunRtwin(fmt::format("replay {0}/good.csv --placement {1} --out {0}/out", dir, placement));
  EXPECT_EQ(p.status, 2);
  EXPECT_NE(p.err.find("field 'arms.left.stream': stream 'x' is not in trial good"),
            std::string::npos)
      << p.err;
  EXPECT_EQ(RunRtwin(fmt::format("replay {0}/good.csv --shard 2/2 --out {0}/out", dir)).status, 2);
  EXPECT_EQ(RunRtwin(fmt::format("replay {0}/good.csv --limits huge --out {0}/out", dir)).status,
            2);
  EXPECT_FALSE(fs::exists(dir + "/out"));
  EXPECT_EQ(RunRtwin(fmt::format("synth-trial --target 7 --out {}/x.csv", dir)).status, 2);
  EXPECT_FALSE(fs::exists(dir + "/x.csv"));
}

// Regression: adversarial inputs that used to crash, exit 1 with library text,
// or replace what --out named.
TEST(ReplayCliTest, AdversarialInputsExitTwoAndLeaveNoOutput) {
  const std::string dir = TempDir("cli_adversarial");
  ASSERT_EQ(
      RunRtwin(fmt::format("synth-trial --duration 30 --rate 20 --out {}/good.csv", dir)).status,
      0);
  // 100,000 nested arrays: SIGSEGV before (the message was built with dump()).
  const std::string deep = WriteFile(
      dir + "/deep.json",
      "{\"X_SX\": {\"p\": " + std::string(100000, '[') + std::string(100000, ']') + "}}");
  RunResult r =
      RunRtwin(fmt::format("replay {0}/good.csv --placement {1} --out {0}/out", dir, deep));
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, fmt::format("rtwin: error: {}:1:78: invalid JSON: nested deeper than 64 "
                               "levels\n",
                               deep));
  // 1e999: exit 1 with nlohmann's text before.
  const std::string big = WriteFile(dir + "/big.json", "{\"X_SX\": {\"p\": [1e999, 0, 0]}}");
  r = RunRtwin(fmt::format("replay {0}/good.csv --placement {1} --out {0}/out", dir, big));
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, fmt::format("rtwin: error: {}:1:17: invalid JSON: number 1e999 is out of the "
                               "range of a double\n",
                               big));
  const std::string dup =
      WriteFile(dir + "/dup.json", "{\"limits\": \"as_built\", \"limits\": \"geometry\"}");
  r = RunRtwin(fmt::format("replay {0}/good.csv --placement {1} --out {0}/out", dir, dup));
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find(dup + ":1:24: invalid JSON: duplicate key \"limits\""), std::string::npos)
      << r.err;
  const std::string comment = WriteFile(dir + "/comment.json", "{\"comment\": 5}");
  r = RunRtwin(fmt::format("replay {0}/good.csv --placement {1} --out {0}/out", dir, comment));
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("field 'comment': expected a string, got 5"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/out"));
  // --out naming a character device: it was replaced by a regular file.
  r = RunRtwin(fmt::format("replay {0}/good.csv --no-plots --out /dev/null", dir));
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "rtwin: error: /dev/null: output folder is a character device; give a folder "
                   "(new or from an earlier rtwin run)\n");
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  r = RunRtwin(fmt::format("synth-trial --duration 30 --out /dev/null"));
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("/dev/null: output is a character device"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  // A trial file name with byte 0xFF: exit 1 and an empty output folder
  // before; now the report holds the name with U+FFFD.
  fs::copy_file(dir + "/good.csv", dir + "/name_\xFF.csv");
  r = RunRtwin(fmt::format("replay '{0}/name_\xFF.csv' --no-plots --out {0}/utf8", dir));
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Report(dir + "/utf8")["trials"][0]["name"], "name_\xEF\xBF\xBD");
  // --rate 0 or nan used to be taken as 30 Hz.
  for (const char* rate : {"0", "nan", "-3"}) {
    r = RunRtwin(
        fmt::format("replay {0}/good.csv --rate {1} --no-plots --out {0}/rate", dir, rate));
    EXPECT_EQ(r.status, 2) << rate;
    EXPECT_NE(r.err.find("must be a positive number of Hz"), std::string::npos) << r.err;
  }
  EXPECT_FALSE(fs::exists(dir + "/rate"));
  // The folder holds one complete set and no temporaries.
  for (const auto& e : fs::directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
  }
}

// Regression: SIGINT or SIGTERM during a run left `*.tmp-PID` files, and an
// earlier result in the folder could end mixed with the new one.
TEST(ReplayCliTest, InterruptedRunLeavesThePreviousSet) {
  const std::string dir = TempDir("cli_interrupt");
  ASSERT_EQ(
      RunRtwin(fmt::format("synth-trial --duration 30 --rate 20 --out {}/small.csv", dir)).status,
      0);
  ASSERT_EQ(RunRtwin(fmt::format("replay {0}/small.csv --no-plots --out {0}/out", dir)).status, 0);
  const std::string before = ReadFile(dir + "/out/report.json");
  ASSERT_EQ(
      RunRtwin(fmt::format("synth-trial --duration 900 --rate 100 --out {}/big.csv", dir)).status,
      0);
  for (int sig : {SIGINT, SIGTERM}) {
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      const std::string rtwin = std::string(RTW_BINARY_DIR) + "/rtwin";
      const std::string trial = dir + "/big.csv", out = dir + "/out";
      freopen("/dev/null", "w", stdout);
      freopen("/dev/null", "w", stderr);
      execl(rtwin.c_str(), rtwin.c_str(), "replay", trial.c_str(), "--no-plots", "--out",
            out.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    usleep(400000);
    kill(pid, sig);
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFSIGNALED(status) || (WIFEXITED(status) && WEXITSTATUS(status) == 0));
    EXPECT_EQ(ReadFile(dir + "/out/report.json").empty(), false);
    if (WIFSIGNALED(status)) {
      EXPECT_EQ(ReadFile(dir + "/out/report.json"), before);
    }
    for (const auto& e : fs::directory_iterator(dir)) {
      EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
      EXPECT_EQ(e.path().filename().string().find(".old-"), std::string::npos) << e.path();
    }
  }
}

TEST(ReplayCliTest, ShardsMergeIntoTheUnshardedResult) {
  const std::string dir = TempDir("cli_shards");
  std::string trials;
  for (int k = 1; k <= 3; ++k) {
    ASSERT_EQ(RunRtwin(fmt::format("synth-trial --seed {0} --target {0} --duration 30 --rate 25 "
                                   "--out {1}/t{0}.csv",
                                   k, dir))
                  .status,
              0);
    trials += fmt::format(" {}/t{}.csv", dir, k);
  }
  ASSERT_EQ(RunRtwin(fmt::format("replay{} --out {}/all --no-plots", trials, dir)).status, 0);
  for (int i = 0; i < 2; ++i) {
    const RunResult r =
        RunRtwin(fmt::format("replay{} --shard {}/2 --out {}/s{} --no-plots", trials, i, dir, i));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find(fmt::format("shard {}/2", i)), std::string::npos) << r.out;
  }
  EXPECT_EQ(Report(dir + "/s0")["trials"].size(), 1u);
  EXPECT_EQ(Report(dir + "/s1")["trials"].size(), 2u);
  const RunResult m =
      RunRtwin(fmt::format("replay-merge {0}/s1 {0}/s0 --out {0}/merged --no-plots", dir));
  ASSERT_EQ(m.status, 0) << m.err;
  const json all = Report(dir + "/all"), merged = Report(dir + "/merged");
  EXPECT_EQ(merged["arms"], all["arms"]);
  EXPECT_EQ(merged["trials"], all["trials"]);
  EXPECT_EQ(ReadFile(dir + "/merged/joints_left.csv"), ReadFile(dir + "/all/joints_left.csv"));
  const RunResult missing =
      RunRtwin(fmt::format("replay-merge {0}/s1 --out {0}/m2 --no-plots", dir));
  EXPECT_EQ(missing.status, 2);
  EXPECT_EQ(missing.err, "rtwin: error: replay-merge: shard 0/2 is missing\n");
}

TEST(ReplayCliTest, PortsSearchWritesAPlacementThatReplays) {
  const std::string dir = TempDir("cli_ports");
  ASSERT_EQ(
      RunRtwin(fmt::format("synth-trial --seed 2 --target 3 --duration 30 --out {}/t.csv", dir))
          .status,
      0);
  const RunResult r = RunRtwin(
      fmt::format("ports {0}/t.csv --out {0}/ports --elevation-deg 20:40:10 --azimuth-deg -30,0 "
                  "--tilt-deg 0 --jobs 2 --no-plots",
                  dir));
  ASSERT_EQ(r.status, 0) << r.err;
  const json ports = json::parse(ReadFile(dir + "/ports/ports.json"));
  for (const char* arm : {"left", "right"}) {
    const json& a = ports["arms"][arm];
    ASSERT_TRUE(a["searched"].get<bool>());
    ASSERT_FALSE(a["best"].empty());
    EXPECT_GE(a["best"][0]["reachable_fraction"].get<double>(),
              a["default"]["reachable_fraction"].get<double>());
  }
  EXPECT_TRUE(fs::exists(dir + "/ports/coverage_right.csv"));
  const RunResult again = RunRtwin(fmt::format(
      "replay {0}/t.csv --placement {0}/ports/placement_best.json --out {0}/best --no-plots", dir));
  ASSERT_EQ(again.status, 0) << again.err;
  // Replaying at full rate from the best port gives about the fraction the
  // search found on every fifth sample (~20 Hz).
  EXPECT_NEAR(Report(dir + "/best")["arms"]["right"]["reachable_fraction"].get<double>(),
              ports["arms"]["right"]["best"][0]["reachable_fraction"].get<double>(), 0.03);
  EXPECT_EQ(RunRtwin(fmt::format("ports {0}/t.csv --out {0}/p2 --elevation-deg 9:1:1", dir)).status,
            2);
}

TEST(ReplayCliTest, PlotsAreDrawnWithTheProjectPython) {
  const std::string python = Source(".venv/bin/python");
  if (access(python.c_str(), X_OK) != 0) GTEST_SKIP() << "no " << python;
  const std::string dir = TempDir("cli_plots");
  ASSERT_EQ(RunRtwin(fmt::format("synth-trial --duration 30 --rate 20 --out {}/t.csv", dir)).status,
            0);
  const RunResult r = RunRtwin(fmt::format("replay {0}/t.csv --out {0}/out", dir));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  for (const char* f : {"hist_left.png", "hist_right.png", "joints_left.png", "joints_right.png"}) {
    EXPECT_GT(fs::file_size(dir + "/out/" + f), 10000u) << f;
  }
}

}  // namespace
}  // namespace rtw::replay
