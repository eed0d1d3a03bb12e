// rtwin synth-recording and rtwin calibrate as real processes: outputs,
// exit statuses, error messages, nothing written on failure.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

#include <Eigen/Core>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rtwin/calibration/jobs.h"
#include "rtwin/calibration/mjcf_writer.h"
#include "rtwin/src/geometry.h"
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

TEST(CalibrationCommandsTest, AFinalStageThatDoesNotConvergeExitsThreeWithTheReport) {
  const std::string dir = TempPath("cli_kin_noconv");
  fs::remove_all(dir);
  RunResult r = RunRtwin("synth-recording --seed 4 --samples 120 --out " + dir + "/syn");
  ASSERT_EQ(r.status, 0) << r.err;
  r = RunRtwin("calibrate kinematics --max-iterations 1 --data " + dir +
               "/syn/recording.csv --out " + dir + "/out");
  EXPECT_EQ(r.status, 3) << r.err;
  EXPECT_NE(r.err.find("\nrtwin: fit not usable (not_converged): the solver ended with "
                       "NO_CONVERGENCE after "),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find(" (raise --max-iterations); see " + dir + "/out/report.json\n"),
            std::string::npos)
      << r.err;
  const nlohmann::json stopped = ReadJson(dir + "/out/report.json");
  EXPECT_EQ(stopped["status"], "not_converged");
  EXPECT_EQ(stopped["reasons"][0]["kind"], "not_converged");
  EXPECT_EQ(stopped["parameters"]["d1"]["status"], "unusable");
  EXPECT_FALSE(fs::exists(dir + "/out/scene_calibrated.xml"));
  EXPECT_FALSE(fs::exists(dir + "/out/calibrated.urdf"));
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
  EXPECT_EQ(rep["status"], "usable");
  EXPECT_EQ(rep["reasons"], nlohmann::json::array());
  EXPECT_EQ(rep["parameters"]["d1"]["status"], "estimated");
}

// Every line rtwin printed is its own ("rtwin: ..."), none is glog's or
// Ceres' ("WARNING: Logging before InitGoogleLogging() is written to
// STDERR", "E... covariance_impl.cc:772] Error: Covariance matrix is near
// rank deficient ...").
void ExpectOnlyRtwinLines(const std::string& err) {
  std::istringstream lines(err);
  for (std::string line; std::getline(lines, line);) {
    EXPECT_EQ(line.rfind("rtwin: ", 0), 0u) << "a line that is not rtwin's: " << line;
  }
  EXPECT_EQ(err.find("InitGoogleLogging"), std::string::npos) << err;
  EXPECT_EQ(err.find("rank deficient and the user"), std::string::npos) << err;
}

// The issue's example (issue 28): dynamics from a recording of the twin with
// the kinematic model of another robot. The fit ends with a cable time
// constant decades off; the report is written with the status and reasons,
// no calibrated model, exit status 3, and stderr holds rtwin's lines only.
TEST(CalibrationCommandsTest, DynamicsWithTheModelOfAnotherRobotExitsThree) {
  const std::string dir = TempPath("cli_dyn_other");
  fs::remove_all(dir);
  fs::create_directories(dir);
  RunResult r =
      RunRtwin("synth-recording --dynamics --seed 2 --duration 0.6 --out " + dir + "/syn");
  ASSERT_EQ(r.status, 0) << r.err;
  // Another robot: link lengths d1, d2, d4 and leg anchors tens of mm off,
  // written as a kinematic calibration of it would.
  const calibration::CalibrationArm twin =
      calibration::LoadCalibrationArm(testing::kMjcf + "rtw_arm.xml", std::nullopt);
  SlaveGeometry g = twin.geometry;
  g.d1 += 0.024;
  g.d2 -= 0.033;
  g.d4 -= 0.046;
  g.p_BoA_B[1] += Eigen::Vector3d(0.020, 0.029, 0);
  g.p_BoA_B[2] += Eigen::Vector3d(-0.016, -0.008, -0.010);
  g.X_BF.p += Eigen::Vector3d(-0.009, 0, 0.006);
  calibration::MjcfCalibration mc;
  mc.geometry = g;
  const std::string other = dir + "/other_robot.xml";
  std::ofstream(other) << calibration::CalibratedMjcf(testing::kMjcf + "rtw_arm.xml", "", mc);
  r = RunRtwin("calibrate dynamics --data " + dir + "/syn/recording.csv --model " + other +
               " --out " + dir + "/out");
  EXPECT_EQ(r.status, 3) << r.err;
  EXPECT_NE(r.err.find("\nrtwin: fit not usable ("), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("; see " + dir + "/out/report.json\n"), std::string::npos) << r.err;
  ExpectOnlyRtwinLines(r.err);
  const nlohmann::json rep = ReadJson(dir + "/out/report.json");
  EXPECT_NE(rep["status"], "usable");
  ASSERT_TRUE(rep["reasons"].is_array());
  bool cable = false;
  for (const nlohmann::json& reason : rep["reasons"]) {
    for (const nlohmann::json& p : reason["parameters"]) cable = cable || p == "cable.timeconst";
  }
  EXPECT_TRUE(cable) << rep["reasons"].dump(1);
  EXPECT_EQ(rep["parameters"]["cable.timeconst"]["status"], "unusable");
  EXPECT_FALSE(fs::exists(dir + "/out/scene_calibrated.xml"));
}

// A kinematic calibration whose nominal model is of another robot (link
// lengths 30-60 mm off): corrections beyond the range of a calibration,
// exit 3 with the report.
TEST(CalibrationCommandsTest, KinematicsOfAnotherRobotExitsThree) {
  const std::string dir = TempPath("cli_kin_other");
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir + "/far.json")
      << R"({"d1": 0.06, "d2": 0.05, "d4": 0.05, "A": 0.03, "fulcrum": 0.03})";
  RunResult r = RunRtwin("synth-recording --seed 11 --samples 300 --perturb " + dir +
                         "/far.json --out " + dir + "/syn");
  ASSERT_EQ(r.status, 0) << r.err;
  r = RunRtwin("calibrate kinematics --data " + dir + "/syn/recording.csv --out " + dir + "/out");
  EXPECT_EQ(r.status, 3) << r.err;
  EXPECT_NE(r.err.find("\nrtwin: fit not usable (out_of_range): "), std::string::npos) << r.err;
  ExpectOnlyRtwinLines(r.err);
  const nlohmann::json rep = ReadJson(dir + "/out/report.json");
  EXPECT_EQ(rep["status"], "out_of_range");
  ASSERT_FALSE(rep["reasons"].empty());
  const nlohmann::json& first = rep["reasons"][0];
  EXPECT_EQ(first["kind"], "out_of_range");
  const std::string name = first["parameters"][0];
  EXPECT_EQ(rep["parameters"][name]["status"], "unusable");
  EXPECT_DOUBLE_EQ(first["value"].get<double>(), rep["parameters"][name]["value"].get<double>());
  EXPECT_NE(first["message"].get<std::string>().find(
                "by more than 20 mm means a model of another robot"),
            std::string::npos)
      << first["message"];
  EXPECT_FALSE(fs::exists(dir + "/out/scene_calibrated.xml"));
}

// A recording that says which robot it is of and a model of another robot
// are refused before any work (exit 2, nothing written).
TEST(CalibrationCommandsTest, InputsOfDifferentRobotsAreRefused) {
  const std::string dir = TempPath("cli_robots");
  fs::remove_all(dir);
  fs::create_directories(dir);
  RunResult r = RunRtwin("synth-recording --seed 3 --samples 60 --out " + dir + "/syn");
  ASSERT_EQ(r.status, 0) << r.err;
  std::stringstream csv;
  csv << std::ifstream(dir + "/syn/recording.csv").rdbuf();
  std::ofstream(dir + "/b.csv") << "# robot: rtw-B\n" << csv.str();
  std::stringstream xml;
  xml << std::ifstream(testing::kMjcf + "rtw_arm.xml").rdbuf();
  std::string model = xml.str();
  model.insert(model.find("<custom>") + 8, "<text name=\"rtw_robot\" data=\"rtw-A\"/>");
  std::ofstream(dir + "/a.xml") << model;
  for (const char* command : {"kinematics", "dynamics"}) {
    SCOPED_TRACE(command);
    r = RunRtwin(std::string("calibrate ") + command + " --data " + dir + "/b.csv --model " + dir +
                 "/a.xml --out " + dir + "/out");
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_EQ(r.err, "rtwin: error: " + dir + "/b.csv: metadata 'robot' is 'rtw-B', but " + dir +
                         "/a.xml is a model of robot 'rtw-A' (custom text 'rtw_robot'): a "
                         "recording and a model of different robots\n");
    EXPECT_FALSE(fs::exists(dir + "/out"));
  }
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
  RunResult r =
      RunRtwin("synth-recording --dynamics --seed 2 --duration 0.6 --out " + dir + "/syn");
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
