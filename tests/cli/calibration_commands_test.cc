// rtwin synth-recording and rtwin calibrate as real processes: outputs,
// exit statuses, error messages, nothing written on failure.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/test_support.h"

namespace rtw {
namespace {

namespace fs = std::filesystem;
using testing::RunResult;
using testing::RunRtwin;
using testing::TempPath;

using testing::ReadJson;

TEST(CalibrationCommandsTest, HelpOnEverySubcommand) {
  for (const char* sub : {"synth-recording", "calibrate", "calibrate kinematics",
                          "calibrate dynamics", "calibrate tissue"}) {
    const RunResult r = RunRtwin(std::string(sub) + " --help");
    EXPECT_EQ(r.status, 0) << sub << r.err;
  }
}

TEST(CalibrationCommandsTest, SynthesizeThenCalibrateKinematics) {
  const std::string dir = TempPath("cli_kin");
  fs::remove_all(dir);
  RunResult r = RunRtwin("synth-recording --seed 4 --samples 250 --noise-tracker 0.3 --out " +
                         dir + "/syn");
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_TRUE(fs::exists(dir + "/syn/recording.csv"));
  const nlohmann::json truth = ReadJson(dir + "/syn/truth.json");
  EXPECT_EQ(truth["samples"], 250);
  EXPECT_DOUBLE_EQ(truth["noise"]["sigma_position"].get<double>(), 3e-4);

  r = RunRtwin("calibrate kinematics --data " + dir + "/syn/recording.csv --out " + dir + "/out");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("identifiability: rank 47 of 50"), std::string::npos) << r.err;
  const nlohmann::json rep = ReadJson(dir + "/out/report.json");
  EXPECT_TRUE(rep["mjcf_check"]["ok"].get<bool>());
  EXPECT_EQ(rep["samples"]["outlier_lines"], truth["outlier_lines"]);
  int checked = 0;
  for (const auto& [name, p] : rep["parameters"].items()) {
    ASSERT_TRUE(truth["parameters"].contains(name)) << name;
    if (!p["identifiable"].get<bool>() || name == "registration.rotation") continue;
    const double z = (p["value"].get<double>() - truth["parameters"][name].get<double>()) /
                     p["sigma"].get<double>();
    EXPECT_LT(std::abs(z), 4.5) << name;
    ++checked;
  }
  EXPECT_EQ(checked, 44);
  EXPECT_TRUE(fs::exists(dir + "/out/scene_calibrated.xml"));
  std::stringstream urdf;
  urdf << std::ifstream(dir + "/out/calibrated.urdf").rdbuf();
  EXPECT_NE(urdf.str().find("<robot"), std::string::npos);
  // The written MJCF is a model rtwin itself loads.
  r = RunRtwin("model check --scene " + dir + "/out/scene_calibrated.xml");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("\"max_equality_residual_home\": 0.0"), std::string::npos) << r.out;
}

TEST(CalibrationCommandsTest, AFinalStageThatDoesNotConvergeIsAnErrorAndWritesNothing) {
  const std::string dir = TempPath("cli_kin_noconv");
  fs::remove_all(dir);
  RunResult r = RunRtwin("synth-recording --seed 4 --samples 120 --out " + dir + "/syn");
  ASSERT_EQ(r.status, 0) << r.err;
  r = RunRtwin("calibrate kinematics --max-iterations 1 --data " + dir +
               "/syn/recording.csv --out " + dir + "/out");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("ended with NO_CONVERGENCE after"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(" iterations (raise --max-iterations)\n"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/out/report.json"));
  // The library names the field of a bad option, the CLI its flag.
  r = RunRtwin("calibrate kinematics --data " + dir + "/syn/recording.csv --model " + rtw::testing::kMjcf +
               "scene_bimanual.xml --out " + dir + "/out");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("rtwin: error: --arm: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("scene_bimanual.xml: the model has two arms; give left or right\n"), std::string::npos)
      << r.err;
  r = RunRtwin("calibrate kinematics --arm middle --data " + dir + "/syn/recording.csv --out " + dir + "/out");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("rtwin: error: --arm: 'middle' is not one of left, right\n"), std::string::npos) << r.err;
  // The report of a converged run says so.
  r = RunRtwin("calibrate kinematics --data " + dir + "/syn/recording.csv --out " + dir + "/ok");
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json rep = ReadJson(dir + "/ok/report.json");
  EXPECT_EQ(rep["solver"]["termination"], "CONVERGENCE");
  EXPECT_TRUE(rep["solver"]["converged"].get<bool>());
}

TEST(CalibrationCommandsTest, BadInputExitsWithStatus2AndWritesNothing) {
  const std::string dir = TempPath("cli_bad");
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string data = dir + "/bad.csv";
  std::ofstream(data) << "# rtw_recording: 1\nt,l1,l2,l3,t6,motor1,motor2,motor3,tracker_x,"
                         "tracker_y,tracker_z\n0,0.4,0.4,0.4,0,0,0,0,1,2,3\n"
                         "1,0.4,x,0.4,0,0,0,0,1,2,3\n";
  RunResult r = RunRtwin("calibrate kinematics --data " + data + " --out " + dir + "/out");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("bad.csv:4:7: column 'l2': expected a number, got 'x'"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir + "/out"));
  r = RunRtwin("calibrate kinematics --data " + data + " --freeze bogus --out " + dir + "/out");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("rtwin: error: --freeze: 'bogus' matches no calibration parameter"), std::string::npos) << r.err;
  r = RunRtwin("synth-recording --seed 1 --samples 3 --out " + dir + "/syn");
  EXPECT_EQ(r.status, 2);
  EXPECT_FALSE(fs::exists(dir + "/syn"));
  std::ofstream(dir + "/perturb.json") << "{\"A\": -1}";
  r = RunRtwin("synth-recording --seed 1 --perturb " + dir + "/perturb.json --out " + dir + "/syn");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("key 'A': expected a sigma >= 0"), std::string::npos) << r.err;
}

// The outputs of synth-recording and calibrate are one set, swapped into
// place as one folder (docs/formats.md, "Outputs"): a rerun leaves no file of
// the earlier set beside the new one, and a folder of other files is refused
// untouched.
TEST(CalibrationCommandsTest, OutputsAreCommittedAsOneSet) {
  const std::string dir = TempPath("cli_set");
  fs::remove_all(dir);
  RunResult r = RunRtwin("synth-recording --seed 1 --samples 40 --out " + dir + "/syn");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir + "/syn/.rtwin-output"));
  std::ofstream(dir + "/syn/stale.csv") << "from an earlier run\n";
  r = RunRtwin("synth-recording --seed 2 --samples 40 --out " + dir + "/syn");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/syn/stale.csv"));
  EXPECT_TRUE(fs::exists(dir + "/syn/recording.csv"));
  EXPECT_EQ(ReadJson(dir + "/syn/truth.json")["seed"], 2);
  fs::create_directories(dir + "/mine");
  std::ofstream(dir + "/mine/notes.txt") << "keep\n";
  r = RunRtwin("synth-recording --seed 1 --samples 40 --out " + dir + "/mine");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("not an rtwin output set"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(dir + "/mine/notes.txt"));
  EXPECT_FALSE(fs::exists(dir + "/mine/recording.csv"));
  for (const auto& e : fs::directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
  }
}

TEST(CalibrationCommandsTest, TissueFitOfAPhantomWritesReportAndPlot) {
  const std::string dir = TempPath("cli_tissue");
  fs::remove_all(dir);
  const std::string curve = std::string(RTW_SOURCE_DIR) + "/data/phantom/EF10_50T/EF10_50T_A1.csv";
  const RunResult r = RunRtwin("calibrate tissue --test compression --curve " + curve + " --out " +
                               dir);
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json rep = ReadJson(dir + "/report.json");
  for (const char* k : {"young_modulus", "poisson", "damping"}) {
    ASSERT_TRUE(rep.contains(k)) << k;
    EXPECT_TRUE(rep[k].contains("value") && rep[k].contains("sigma")) << k;
  }
  EXPECT_GT(rep["young_modulus"]["value"].get<double>(), 1e3);
  EXPECT_TRUE(rep["poisson"]["sigma"].is_null());
  EXPECT_TRUE(rep.contains("residual_rms"));
  // The PNG when the project's Python is there, else a warning.
  if (rep["plot"].is_null()) {
    EXPECT_NE(r.err.find("plot skipped"), std::string::npos) << r.err;
  } else {
    EXPECT_GT(fs::file_size(dir + "/fit.png"), 1000u);
  }
  // Python missing: the fit still succeeds, the plot is skipped with a warning.
  const RunResult np = RunRtwin("calibrate tissue --test compression --curve " + curve +
                                " --python /nonexistent/python --out " + dir + "/np");
  EXPECT_EQ(np.status, 0) << np.err;
  EXPECT_NE(np.err.find("warning: plot skipped: no Python interpreter at /nonexistent/python"),
            std::string::npos)
      << np.err;
  EXPECT_FALSE(fs::exists(dir + "/np/fit.png"));
  const RunResult bad = RunRtwin("calibrate tissue --test compression --out " + dir + "/x");
  EXPECT_EQ(bad.status, 2);
}

TEST(CalibrationCommandsTest, DynamicsFromASyntheticRecording) {
  const std::string dir = TempPath("cli_dyn");
  fs::remove_all(dir);
  RunResult r = RunRtwin("synth-recording --dynamics --seed 2 --duration 0.6 --out " + dir + "/syn");
  ASSERT_EQ(r.status, 0) << r.err;
  r = RunRtwin("calibrate dynamics --data " + dir + "/syn/recording.csv --out " + dir + "/out");
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json rep = ReadJson(dir + "/out/report.json");
  const nlohmann::json truth = ReadJson(dir + "/syn/truth.json");
  const double got = rep["parameters"]["leg.armature"]["value"].get<double>();
  const double want = truth["parameters"]["leg.armature"].get<double>();
  EXPECT_NEAR(got, want, 0.03 * want);
  r = RunRtwin("model check --scene " + dir + "/out/scene_calibrated.xml");
  EXPECT_EQ(r.status, 0) << r.err;
}

}  // namespace
}  // namespace rtw
