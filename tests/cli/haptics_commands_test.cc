// rtwin haptics ... and rtwin tissue lem-from-fem, end to end.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/test_support.h"

namespace rtw {
namespace {

using nlohmann::json;
using testing::RunRtwin;

using testing::ReadJson;

std::string Dir(const std::string& name) {
  const std::string d = ::testing::TempDir() + "haptics_cli_" + name + "_" + std::to_string(getpid());
  std::filesystem::remove_all(d);
  return d;
}

TEST(TissueCli, LemFromFemPrintsTheClosedForm) {
  const auto r = RunRtwin("tissue lem-from-fem --young 10000 --poisson 0.3 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const json j = json::parse(r.out);
  const double E = 1e4, nu = 0.3, lambda = E * nu / ((1 + nu) * (1 - 2 * nu)), mu = E / (2 * (1 + nu));
  EXPECT_NEAR(j["k_edge"].get<double>(), lambda / 3 + mu / 2, 1e-9);
  EXPECT_NEAR(j["k_diag"].get<double>(), 5 * lambda / 12 + 3 * mu / 4, 1e-9);
  EXPECT_GT(j["rel_error_fro"].get<double>(), 0.0);
  const auto text = RunRtwin("tissue lem-from-fem --young 10000 --poisson 0.3 --plane stress");
  ASSERT_EQ(text.status, 0);
  EXPECT_NE(text.out.find("k_edge"), std::string::npos);
}

TEST(TissueCli, BadMaterialExitsTwo) {
  auto r = RunRtwin("tissue lem-from-fem --young 10000 --poisson 0.5");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("poisson"), std::string::npos) << r.err;
  r = RunRtwin("tissue lem-from-fem --young -1 --poisson 0.3");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("young"), std::string::npos) << r.err;
}

TEST(HapticsCli, ParadigmsReportAndPlot) {
  const std::string d = Dir("paradigms");
  const auto r = RunRtwin("haptics paradigms --out " + d);
  ASSERT_EQ(r.status, 0) << r.err;
  const json j = ReadJson(d + "/report.json");
  for (const char* p : {"ideal", "zoh", "lpf", "local_tangent"}) {
    ASSERT_TRUE(j["paradigms"].contains(p)) << p;
    EXPECT_TRUE(j["paradigms"][p]["snr_db"].is_number());
    EXPECT_TRUE(j["paradigms"][p]["lag_ms"].is_number());
  }
  EXPECT_GT(j["paradigms"]["local_tangent"]["snr_db"].get<double>(), j["paradigms"]["zoh"]["snr_db"].get<double>());
  EXPECT_TRUE(std::filesystem::exists(d + "/paradigms.png")) << r.err;
}

TEST(HapticsCli, ParadigmsSweepAndBadRate) {
  const std::string d = Dir("sweep");
  auto r = RunRtwin("haptics paradigms --sweep --no-plots --duration 2 --out " + d);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_GE(ReadJson(d + "/report.json")["sweep"].size(), 5u);
  const std::string bad = Dir("bad_rate");
  r = RunRtwin("haptics paradigms --model-rate 5000 --out " + bad);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--model-rate: must be in (0, haptic rate]"), std::string::npos) << r.err;  // the flag, not the field
  EXPECT_FALSE(std::filesystem::exists(bad + "/report.json"));
}

TEST(HapticsCli, ReduceSmallSlab) {
  const std::string d = Dir("reduce");
  const auto r = RunRtwin("haptics reduce --mesh 6x6 --width 0.05 --order 12 --no-plots --out " + d);
  ASSERT_EQ(r.status, 0) << r.err;
  const json j = ReadJson(d + "/report.json");
  EXPECT_EQ(j["full_order"].get<int>(), 4 * (5 * 6 - 1));
  EXPECT_EQ(j["reduced_order"].get<int>(), 12);
  EXPECT_LE(j["hinf_error"].get<double>(), j["error_bound"].get<double>() * (1 + 1e-6));
  EXPECT_GT(j["hinf_error"].get<double>(), 0.0);
  const json full = ReadJson(d + "/full.json"), red = ReadJson(d + "/reduced.json");
  EXPECT_EQ(full["A"].size(), 116u);
  EXPECT_EQ(red["A"].size(), 12u);
  EXPECT_EQ(red["B"][0].size(), 2u);
  EXPECT_EQ(ReadJson(d + "/states.json")["states"].size(), 12u);
}

TEST(HapticsCli, BadMeshExitsTwo) {
  const std::string d = Dir("badmesh");
  auto r = RunRtwin("haptics reduce --mesh 5x6 --out " + d);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--mesh"), std::string::npos) << r.err;
  r = RunRtwin("haptics reduce --mesh twelve --out " + d);
  EXPECT_EQ(r.status, 2);
  EXPECT_FALSE(std::filesystem::exists(d + "/report.json"));
}

TEST(HapticsCli, LocalAndMultirateSmallSlab) {
  const std::string d = Dir("local");
  auto r = RunRtwin("haptics local --mesh 6x6 --width 0.05 --no-plots --out " + d);
  ASSERT_EQ(r.status, 0) << r.err;
  const json l = ReadJson(d + "/report.json");
  EXPECT_EQ(l["local_fixed"]["states"].get<int>(), 20);
  EXPECT_EQ(l["reduced_same_order"]["states"].get<int>(), 20);
  // One set with its marker (rtw::OutputFolder), as every command's.
  EXPECT_TRUE(std::filesystem::exists(d + "/.rtwin-output"));
  EXPECT_NE(r.out.find("local_fixed           20"), std::string::npos) << r.out;
  const std::string m = Dir("multirate");
  r = RunRtwin("haptics multirate --mesh 6x6 --width 0.05 --model-rate 20 --duration 0.5 --no-plots --out " + m);
  ASSERT_EQ(r.status, 0) << r.err;
  const json j = ReadJson(m + "/report.json");
  for (const char* p : {"zoh", "lpf", "local", "reduced"}) ASSERT_TRUE(j["paradigms"].contains(p)) << p;
  EXPECT_GT(j["paradigms"]["local"]["snr_db"].get<double>(), j["paradigms"]["zoh"]["snr_db"].get<double>());
  r = RunRtwin("haptics multirate --paradigm fast --out " + m);
  EXPECT_EQ(r.status, 2);
  // The twin's flex pad (a coarse 4-cell one, to keep the test short).
  const std::string f = Dir("multirate_flex");
  r = RunRtwin("haptics multirate --tissue flex --cells 4 --model-rate 20 --duration 0.5 --no-plots --out " + f);
  ASSERT_EQ(r.status, 0) << r.err;
  const json k = ReadJson(f + "/report.json");
  EXPECT_EQ(k["tissue"], "flex");
  EXPECT_EQ(k["pad"]["vertices"].get<int>(), 9 * 9 * 3);
  for (const char* p : {"zoh", "lpf", "local", "reduced"}) ASSERT_TRUE(k["paradigms"].contains(p)) << p;
  EXPECT_EQ(k["paradigms"]["zoh"]["full_updates"].get<int>(), 10);
  EXPECT_FALSE(k["paradigms"]["zoh"].contains("linearizations"));
  EXPECT_EQ(k["reduced_model"]["relinearize_every"].get<int>(), 5);
  // reduced alone, a fixed order, linearised once.
  const std::string g = Dir("multirate_flex_reduced");
  r = RunRtwin("haptics multirate --tissue flex --cells 4 --paradigm reduced --order 6 --relinearize-every 0 "
               "--model-rate 20 --duration 0.5 --no-plots --out " + g);
  ASSERT_EQ(r.status, 0) << r.err;
  const json red = ReadJson(g + "/report.json")["paradigms"]["reduced"];
  EXPECT_EQ(red["linearizations"].get<int>(), 1);
  EXPECT_EQ(red["intersample_states"].get<int>(), 6);
  EXPECT_GT(red["mean_linearize_cpu_s"].get<double>(), 0);
  const std::string bad = Dir("multirate_flex_bad");
  for (const auto& [args, message] : {std::pair<const char*, const char*>{"--tissue flex --relinearize-every -1",
                                                                          "--relinearize-every: must be >= 0"},
                                       {"--tissue flex --rel-tol 0", "--rel-tol: must be in (0, 1)"},
                                       {"--rel-tol 0.01", "--rel-tol: only with"}}) {
    r = RunRtwin(std::string("haptics multirate ") + args + " --out " + bad);
    EXPECT_EQ(r.status, 2) << args;
    EXPECT_NE(r.err.find(std::string("rtwin: error: ") + message), std::string::npos) << args << ": " << r.err;
    EXPECT_FALSE(std::filesystem::exists(bad + "/report.json")) << args;
  }
  EXPECT_NE(r.err.find("--rel-tol: only with --tissue flex or --teleop"), std::string::npos) << r.err;
}

// --teleop: the bilateral loop on the pad. A 1 s trial of the hand-held
// probe with one paradigm: the reference and one multirate run.
TEST(HapticsCli, TeleopWritesReportTrialAndPlot) {
  const std::string d = Dir("teleop");
  const auto r = RunRtwin("haptics multirate --teleop probe --model-rate 50 --paradigm zoh --duration 1 --out " + d);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("felt SNR"), std::string::npos) << r.out;
  const json j = ReadJson(d + "/report.json");
  EXPECT_EQ(j["command"], "haptics multirate --teleop");
  EXPECT_EQ(j["controller"], "probe");
  EXPECT_EQ(j["model_rate_hz"].get<double>(), 50.0);
  EXPECT_TRUE(j["reference"]["stable"].get<bool>());
  EXPECT_EQ(j["reference"]["pad_steps"].get<int>(), 1000);
  ASSERT_TRUE(j["paradigms"].contains("zoh"));
  EXPECT_FALSE(j["paradigms"].contains("local"));
  const json& z = j["paradigms"]["zoh"];
  EXPECT_EQ(z["pad_steps"].get<int>(), 50);
  for (const char* k : {"felt_snr_db", "felt_lag_ms", "env_snr_db", "open_loop_env_snr_db", "open_loop_env_lag_ms",
                        "tip_rms_from_reference_mm", "cpu_s", "cpu_over_reference"}) {
    EXPECT_TRUE(z[k].is_number()) << k;
  }
  EXPECT_LT(z["environment_cpu_s"].get<double>(), j["reference"]["environment_cpu_s"].get<double>());
  std::ifstream csv(d + "/trial.csv");
  std::string line;
  int rows = 0, reference = 0;
  while (std::getline(csv, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (rows++ == 0) {
      EXPECT_EQ(line.rfind("run,t,phase,master_x", 0), 0u) << line;
      continue;
    }
    reference += line.rfind("reference,", 0) == 0;
  }
  EXPECT_EQ(rows, 1 + 2 * 1000);
  EXPECT_EQ(reference, 1000);
  EXPECT_TRUE(std::filesystem::exists(d + "/teleop.png")) << r.err;
}

TEST(HapticsCli, TeleopOptionErrorsExitTwoAndWriteNothing) {
  const std::string d = Dir("teleop_bad");
  const std::pair<const char*, const char*> cases[] = {
      {"--teleop pid", "--teleop: unknown controller 'pid'"},
      {"--teleop pff --paradigm fast", "--paradigm: fast not in"},
      {"--teleop pff --tissue lem", "--teleop: runs on the flex pad"},
      {"--teleop pff --depth 0.002", "--depth: not used with --teleop"},
      {"--teleop pff --layers 4", "--layers: not used with --teleop"},
      {"--teleop pff --model-rate 0.5", "--model-rate: must be in [1, 1000]"},
      {"--teleop pff --model-rate 2000", "--model-rate: must be in [1, 1000]"},
      {"--teleop kff --stroke 0.01", "--stroke:"},
      {"--teleop pff --delay-ms -3", "--delay-ms:"},
      {"--teleop pff --duration 0.5", "--duration: must be in [1, 60]"},
      {"--teleop pff --target-force 0", "--target-force:"},
      {"--seed 3", "--seed: only with --teleop"},
      {"--tissue flex --stroke 0.002", "--stroke: only with --teleop"},
  };
  for (const auto& [args, message] : cases) {
    const auto r = RunRtwin(std::string("haptics multirate ") + args + " --out " + d);
    EXPECT_EQ(r.status, 2) << args << ": " << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << args << ": " << r.err;
    EXPECT_FALSE(std::filesystem::exists(d)) << args;
  }
}

}  // namespace
}  // namespace rtw
