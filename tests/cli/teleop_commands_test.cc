// `rtwin teleop ...` end to end: real processes, real files.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/test_support.h"

namespace rtw {
namespace {

namespace fs = std::filesystem;
using testing::RunResult;

RunResult Rtwin(const std::string& args) { return testing::RunRtwin(args); }

TEST(TeleopCliTest, HelpOnEverySubcommand) {
  for (const char* sub : {"teleop", "teleop evaluate", "teleop design", "teleop alpha-curve", "teleop kalman",
                          "teleop run", "teleop compare"}) {
    const RunResult r = Rtwin(std::string(sub) + " --help");
    EXPECT_EQ(r.status, 0) << sub;
    EXPECT_NE(r.out.find("--help"), std::string::npos) << sub;
  }
}

TEST(TeleopCliTest, EvaluatePrintsTheDocumentedFields) {
  const RunResult r = Rtwin("teleop evaluate --arch pff --kp 0.3 --kd 0.004 --kf 0.5 --alpha 0.4 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  for (const char* k : {"nominally_stable", "robust_stability", "tracking", "fidelity_nominal", "fidelity_worst",
                        "feasible", "bounds_check"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  EXPECT_TRUE(j["nominally_stable"].get<bool>());
  EXPECT_DOUBLE_EQ(j["alpha"].get<double>(), 0.4);
  EXPECT_LE(j["fidelity_worst"].get<double>(), j["fidelity_nominal"].get<double>() * 1.5);
}

TEST(TeleopCliTest, BadInputExitsTwoAndWritesNothing) {
  const std::string out = testing::TempPath("teleop_bad_out");
  fs::remove_all(out);
  const std::string bad_model = testing::WriteTemp("teleop_cli_bad.json", R"({"weights": {"Wuh": {"factors": [{"num": [1, 0, 0], "den": [1, 1]}]}}})");
  const std::string unknown = testing::WriteTemp("teleop_cli_unknown.json", R"({"slave": {"mass": 1}})");
  struct Case {
    std::string args, expect;
  };
  for (const Case& c : std::vector<Case>{
           {"teleop evaluate --arch perr --kp -1 --kd 0.004 --kf 0.5", "--kp"},
           {"teleop evaluate --arch perr --kp nan --kd 0.004 --kf 0.5", "--kp"},
           {"teleop evaluate --arch perr --kp 0.3 --kf 0.5", "--kd"},
           {"teleop evaluate --arch perr --kp 0.3 --kd 0.004 --kf 0.5 --alpha 0.5", "--alpha"},
           {"teleop evaluate --arch pff --kp 0.3 --kd 0.004 --kf 0.5 --alpha 1.5", "--alpha"},
           {"teleop evaluate --arch pid --kp 0.3 --kd 0.004 --kf 0.5", "--arch"},
           {"teleop design --arch pff --alpha -0.1 --out " + out, "--alpha"},
           {"teleop design --arch perr --model " + bad_model + " --out " + out, "/weights/Wuh"},
           {"teleop kalman --model " + unknown + " --out " + out, "/slave/mass"},
           {"teleop alpha-curve --points 1 --out " + out, "--points"},
       }) {
    const RunResult r = Rtwin(c.args);
    EXPECT_EQ(r.status, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.args;
  }
}

TEST(TeleopCliTest, KalmanWritesEightConfigurationsAndAChart) {
  const std::string out = testing::TempPath("teleop_kalman_out");
  fs::remove_all(out);
  const RunResult r = Rtwin("teleop kalman --out " + out);
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream f(out + "/kalman.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  ASSERT_EQ(j["configs"].size(), 8u);
  for (const auto& [name, c] : j["configs"].items()) {
    EXPECT_EQ(c["diag"].size(), 6u) << name;
    EXPECT_GE(c["norm"].get<double>(), c["slave_norm"].get<double>() * (1 - 1e-12)) << name;
  }
  EXPECT_TRUE(j["configs"].contains("pos+acc+F/pos+acc+F"));
  EXPECT_TRUE(fs::exists(out + "/kalman.png"));
}

TEST(TeleopCliTest, DesignWritesJsonTableAndPlots) {
  const std::string out = testing::TempPath("teleop_design_out");
  fs::remove_all(out);
  const RunResult r = Rtwin("teleop design --arch kff --surface-points 8 --out " + out);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("Table 4.1 analogue"), std::string::npos);
  std::ifstream f(out + "/design.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  const nlohmann::json& d = j["designs"]["kff"];
  for (const char* k : {"arch", "alpha", "gains", "nominally_stable", "robust_stability", "tracking",
                        "fidelity_nominal", "fidelity_worst", "feasible", "evaluations", "seconds"}) {
    EXPECT_TRUE(d.contains(k)) << k;
  }
  EXPECT_TRUE(d["feasible"].get<bool>());
  EXPECT_LE(d["robust_stability"].get<double>(), 1.0);
  EXPECT_TRUE(fs::exists(out + "/fidelity_surface_kff.png"));
  EXPECT_TRUE(fs::exists(out + "/bode_kff.png"));
}

// ---- teleop run / compare (the palpation experiment) --------------------

TEST(TeleopRunCliTest, BadInputExitsTwoAndWritesNothing) {
  const std::string out = testing::TempPath("teleop_run_bad_out");
  fs::remove_all(out);
  const std::string kff_only = testing::WriteTemp(
      "teleop_gains_kff.json",
      R"({"model": "x", "designs": {"kff": {"arch": "kff", "alpha": 1, "gains": {"kp": 0.2, "kd": 0.003, "kf": 0.7}}}})");
  const std::string one_perr = testing::WriteTemp(
      "teleop_gains_perr.json", R"({"arch": "perr", "alpha": 0, "gains": {"kp": 0.2, "kd": 0.003, "kf": 0.7}})");
  const std::string negative = testing::WriteTemp(
      "teleop_gains_neg.json", R"({"arch": "perr", "alpha": 0, "gains": {"kp": -0.2, "kd": 0.003, "kf": 0.7}})");
  const std::string broken = testing::WriteTemp("teleop_gains_broken.json", "{\"arch\": ");
  struct Case {
    std::string args, expect;
  };
  for (const Case& c : std::vector<Case>{
           {"teleop run --controller pid --out " + out, "--controller"},
           {"teleop run --controller perr --sample 9 --out " + out, "--sample"},
           {"teleop run --controller perr --delay-ms -1 --out " + out, "--delay-ms"},
           {"teleop run --controller perr --delay-ms nan --out " + out, "--delay-ms"},
           {"teleop run --controller perr --loss 1 --out " + out, "--loss"},
           {"teleop run --controller perr --k-hop 5 --out " + out, "--k-hop"},
           {"teleop run --controller perr --gains " + kff_only + " --out " + out, "wrong architecture"},
           {"teleop run --controller kff --gains " + one_perr + " --out " + out, "does not match"},
           {"teleop run --controller perr --gains " + negative + " --out " + out, "gains"},
           {"teleop run --controller perr --gains " + broken + " --out " + out, "teleop_gains_broken.json"},
           {"teleop run --controller perr --gains /nonexistent/g.json --out " + out, "g.json"},
           {"teleop run --controller probe --gains " + one_perr + " --out " + out, "--gains"},
           {"teleop compare --controllers perr,foo --out " + out, "--controllers"},
           {"teleop compare --samples 8,11 --out " + out, "--samples"},
           {"teleop compare --trials 0 --out " + out, "--trials"},
           {"teleop compare --delay-ms -5 --out " + out, "--delay-ms"},
       }) {
    const RunResult r = Rtwin(c.args);
    EXPECT_EQ(r.status, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.args;
  }
}

TEST(TeleopRunCliTest, ShortTrialWritesCsvAndReport) {
  const std::string out = testing::TempPath("teleop_run_out");
  fs::remove_all(out);
  const RunResult r = Rtwin("teleop run --controller pff --sample 10 --duration 2 --no-plots --seed 3 --out " + out);
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream f(out + "/report.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j["controller"], "pff");
  EXPECT_EQ(j["sample_depth_mm"], 10);
  EXPECT_TRUE(j["stable"].get<bool>()) << j.dump(2);
  EXPECT_TRUE(j["complete"].get<bool>()) << j.dump(2);
  EXPECT_NEAR(j["simulated_s"].get<double>(), 2.0, 2e-3);
  for (const char* k : {"free_space_tracking_mm", "force_tracking", "stiffness_N_per_mm", "oscillation_energy_mm2_per_s",
                        "rod_side", "answer", "correct", "gains"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  std::ifstream csv(out + "/trial.csv");
  std::string line;
  int rows = 0;
  bool units = false;
  while (std::getline(csv, line)) {
    if (line.rfind("# units", 0) == 0) units = true;
    if (!line.empty() && line[0] != '#') ++rows;
  }
  EXPECT_TRUE(units);
  EXPECT_EQ(rows, 1 + 2000);  // header + one row per 1 ms period
}

TEST(TeleopRunCliTest, CompareIsReproducible) {
  std::string reports[2];
  for (int k = 0; k < 2; ++k) {
    const std::string out = testing::TempPath("teleop_compare_out" + std::to_string(k));
    fs::remove_all(out);
    const RunResult r = Rtwin("teleop compare --controllers probe,perr --samples 8,14 --trials 1 --duration 1.5 "
                              "--jobs 2 --no-plots --seed 5 --out " + out);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("percent correct"), std::string::npos) << r.out;
    std::ifstream f(out + "/report.json");
    const nlohmann::json j = nlohmann::json::parse(f);
    for (const char* c : {"probe", "perr"}) {
      for (const char* d : {"8", "14"}) {
        const auto& s = j["controllers"][c]["samples"][d];
        EXPECT_EQ(s["trials"], 1) << c << d;
        EXPECT_GE(s["percent_correct"].get<double>(), 0.0);
      }
      for (const auto& run : j["controllers"][c]["runs"]) EXPECT_TRUE(run.contains("stable"));
    }
    nlohmann::json runs = {j["controllers"]["probe"]["runs"], j["controllers"]["perr"]["runs"]};
    for (auto& rs : runs) {
      for (auto& run : rs) {
        run.erase("wall_s");
        run.erase("cpu_s");
      }
    }
    reports[k] = runs.dump();
  }
  EXPECT_EQ(reports[0], reports[1]);
}

}  // namespace
}  // namespace rtw
