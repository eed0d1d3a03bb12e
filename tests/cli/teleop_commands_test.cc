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
  for (const char* sub : {"teleop", "teleop evaluate", "teleop design", "teleop alpha-curve", "teleop kalman"}) {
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

}  // namespace
}  // namespace rtw
