// The calibration jobs (calibration/jobs.h): the words of the front ends, the
// arm a model names, option checks naming the field, the outputs in memory
// and their one atomic write, the refusal of a non-converged kinematic fit.
#include "rtwin/calibration/jobs.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "rtwin/calibration/mjcf_writer.h"
#include "rtwin/src/base/errors.h"
#include "tests/calibration/calibration_test_util.h"
#include "tests/test_support.h"

namespace rtw::calibration {
namespace {

namespace fs = std::filesystem;
using testing::kArmXml;

const std::string kBimanual = std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/scene_bimanual.xml";

std::string Read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(JobsTest, ParseTheWordsOfTheFrontEnds) {
  EXPECT_EQ(ParseArmSide("right", "arm"), ArmSide::kRight);
  EXPECT_EQ(ParseLegUnits("m", "leg_units"), LegUnits::kMeters);
  EXPECT_EQ(ParseLossType("none", "loss"), LossType::kNone);
  EXPECT_EQ(ParseTissueTest("indentation", "test"), TissueTest::kIndentation);
  EXPECT_EQ(ParseTissueLaw("thigh-skin", "law"), TissueLaw::kThighSkin);
  RTW_EXPECT_THROWS_MESSAGE(ParseArmSide("middle", "--arm"), std::invalid_argument,
                            "^--arm: 'middle' is not one of left, right$");
  RTW_EXPECT_THROWS_MESSAGE(ParseLegUnits("inch", "leg_units"), std::invalid_argument,
                            "^leg_units: 'inch' is not one of counts, m$");
  RTW_EXPECT_THROWS_MESSAGE(ParseLossType("l1", "loss"), std::invalid_argument,
                            "^loss: 'l1' is not one of cauchy, huber, none$");
  RTW_EXPECT_THROWS_MESSAGE(ParseTissueTest("shear", "test"), std::invalid_argument,
                            "^test: 'shear' is not one of compression, indentation$");
  RTW_EXPECT_THROWS_MESSAGE(ParseTissueLaw("liver", "law"), std::invalid_argument,
                            "^law: 'liver' is not one of thigh-skin$");
}

TEST(JobsTest, LoadCalibrationArmPicksTheArm) {
  const CalibrationArm one = LoadCalibrationArm(kArmXml, std::nullopt);
  EXPECT_EQ(one.prefix, "");
  EXPECT_EQ(one.model_path, kArmXml);
  const CalibrationArm left = LoadCalibrationArm(kBimanual, ArmSide::kLeft);
  EXPECT_EQ(left.prefix, "left_");
  EXPECT_GT(left.geometry.d1, 0);
  RTW_EXPECT_THROWS_MESSAGE(LoadCalibrationArm(kBimanual, std::nullopt), rtw::OptionError,
                            "^arm: .*scene_bimanual.xml: the model has two arms; give left or right$");
  RTW_EXPECT_THROWS_MESSAGE(LoadCalibrationArm(kArmXml, ArmSide::kRight), rtw::OptionError,
                            "^arm: .*rtw_arm.xml: no arm 'right'$");
  RTW_EXPECT_THROWS_MESSAGE(LoadCalibrationArm("", std::nullopt), rtw::OptionError,
                            "^model: a path is required$");
}

TEST(JobsTest, OptionsOutsideTheCommandLineRangesNameTheField) {
  SynthRecordingOptions s;
  s.model = kArmXml;
  s.samples = 3;
  RTW_EXPECT_THROWS_MESSAGE(RunSynthRecording(s), rtw::OptionError,
                            "^samples: 3 is out of range \\[12, 1000000\\]$");
  KinematicsJobOptions k;
  k.model = kArmXml;
  k.data = "x.csv";
  k.heldout = 0.95;
  RTW_EXPECT_THROWS_MESSAGE(RunKinematicCalibration(k), rtw::OptionError, "^heldout: 0.95 is out of range");
  k.heldout = 0.2;
  k.sigma_position = -1.0;
  RTW_EXPECT_THROWS_MESSAGE(RunKinematicCalibration(k), rtw::OptionError, "^sigma_position: -1 must be positive$");
  k.sigma_position.reset();
  k.freeze = {"bogus"};
  RTW_EXPECT_THROWS_MESSAGE(RunKinematicCalibration(k), rtw::OptionError,
                            "^freeze: 'bogus' matches no calibration parameter");
  TissueJobOptions t;
  RTW_EXPECT_THROWS_MESSAGE(RunTissueCalibration(t), rtw::OptionError,
                            "^curves: give curve files or the law thigh-skin$");
  t.law = TissueLaw::kThighSkin;
  t.cells = 40;
  RTW_EXPECT_THROWS_MESSAGE(RunTissueCalibration(t), rtw::OptionError, "^cells: 40 is out of range");
}

TEST(JobsTest, SynthThenKinematicsInMemoryThenOneWrite) {
  SynthRecordingOptions s;
  s.model = kArmXml;
  s.seed = 7;
  s.samples = 60;
  const SynthRecordingRun synth = RunSynthRecording(s);
  ASSERT_EQ(synth.files.size(), 2u);
  EXPECT_EQ(synth.files[0].name, "recording.csv");
  EXPECT_EQ(synth.files[1].name, "truth.json");
  EXPECT_EQ(synth.files[1].content, synth.report.dump(2) + "\n");
  EXPECT_EQ(synth.samples, 60);
  const std::string dir = rtw::testing::TempPath("jobs_synth");
  fs::remove_all(dir);
  WriteOutputSet(synth, dir, nullptr);
  EXPECT_EQ(Read(dir + "/recording.csv"), synth.files[0].content);
  EXPECT_EQ(Read(dir + "/.rtwin-output"),
            "rtwin output set written by: rtwin synth-recording\nfiles: recording.csv "
            "truth.json\n");

  KinematicsJobOptions k;
  k.model = kArmXml;
  k.data = dir + "/recording.csv";
  int lines = 0;
  k.progress = [&](const std::string&) { ++lines; };
  const KinematicsRun run = RunKinematicCalibration(k);
  EXPECT_GT(lines, 3);
  EXPECT_TRUE(run.check.ok);
  EXPECT_EQ(run.report["model"], kArmXml);
  EXPECT_EQ(run.report["mjcf_check"]["ok"], true);
  ASSERT_EQ(run.files.size(), 3u);
  EXPECT_EQ(run.files[0].content, run.report.dump(2) + "\n");
  EXPECT_EQ(run.files[1].name, "scene_calibrated.xml");
  EXPECT_EQ(run.files[2].name, "calibrated.urdf");
  // Nothing on disk until Write, then the whole set.
  const std::string out = rtw::testing::TempPath("jobs_kin");
  fs::remove_all(out);
  EXPECT_FALSE(fs::exists(out));
  WriteOutputSet(run, out, nullptr);
  for (const OutputFile& f : run.files) EXPECT_EQ(Read(out + "/" + f.name), f.content) << f.name;

  // A final stage that does not converge: the fit is not usable, its report
  // says so and names the termination; no model is written.
  k.max_iterations = 1;
  const KinematicsRun stopped = RunKinematicCalibration(k);
  EXPECT_EQ(stopped.report["status"], "not_converged");
  ASSERT_EQ(stopped.report["reasons"].size(), 1u);
  EXPECT_EQ(stopped.report["reasons"][0]["kind"], "not_converged");
  EXPECT_TRUE(std::regex_search(
      stopped.report["reasons"][0]["message"].get<std::string>(),
      std::regex("^the solver ended with NO_CONVERGENCE after [0-9]+ iterations \\(the "
                 "iteration limit\\)$")))
      << stopped.report["reasons"][0]["message"];
  EXPECT_EQ(stopped.report["parameters"]["d1"]["status"], "unusable");
  EXPECT_EQ(stopped.report["parameters"]["U1.y"]["status"], "unidentifiable");
  EXPECT_TRUE(stopped.report["mjcf_check"].is_null());
  ASSERT_EQ(stopped.files.size(), 1u);
  EXPECT_EQ(stopped.files[0].name, "report.json");
}

// A model of another robot, as a kinematic calibration of it would write
// one: the twin with the link lengths d1, d2 and d4 changed by 30-50 mm.
std::string OtherRobotModel(const std::string& name) {
  const CalibrationArm nominal = LoadCalibrationArm(kArmXml, std::nullopt);
  SlaveGeometry g = nominal.geometry;
  g.d1 += 0.024;
  g.d2 -= 0.033;
  g.d4 -= 0.046;
  g.p_BoA_B[1] += Eigen::Vector3d(0.020, 0.029, 0);
  g.p_BoA_B[2] += Eigen::Vector3d(-0.016, -0.008, -0.010);
  g.X_BF.p += Eigen::Vector3d(-0.009, 0, 0.006);
  MjcfCalibration mc;
  mc.geometry = g;
  return rtw::testing::WriteTemp(name, CalibratedMjcf(kArmXml, "", mc));
}

// The issue's example: dynamics from a recording of the twin with the model
// of another robot. The fit ends (Ceres converges) with a cable time
// constant many decades off; it is reported not usable, with the reasons,
// and no calibrated model is part of the set.
TEST(JobsTest, DynamicsWithTheModelOfAnotherRobotIsNotUsable) {
  SynthRecordingOptions s;
  s.model = kArmXml;
  s.dynamics = true;
  s.seed = 2;
  s.duration = 0.6;
  const std::string dir = rtw::testing::TempPath("jobs_dyn_other");
  fs::remove_all(dir);
  WriteOutputSet(RunSynthRecording(s), dir, nullptr);
  DynamicsJobOptions d;
  d.data = dir + "/recording.csv";
  d.model = OtherRobotModel("jobs_other_robot.xml");
  const DynamicsRun run = RunDynamicCalibration(d);
  const nlohmann::json& rep = run.report;
  std::printf("%s\n", rep.dump(1).c_str());
  ASSERT_TRUE(rep.contains("status"));
  EXPECT_NE(rep["status"], "usable");
  ASSERT_TRUE(rep["reasons"].is_array());
  EXPECT_FALSE(rep["reasons"].empty());
  ASSERT_EQ(run.files.size(), 1u);
  EXPECT_EQ(run.files[0].name, "report.json");
}

// `text` with `line` inserted after its first line (a recording's metadata).
std::string WithLine(const std::string& text, const std::string& line) {
  const std::size_t eol = text.find('\n');
  return text.substr(0, eol + 1) + line + "\n" + text.substr(eol + 1);
}

// The one-arm twin stating the robot and arm it is of, as a calibration of
// that robot writes them (custom texts rtw_robot, rtw_arm).
std::string ModelOf(const std::string& name, const std::string& robot, const std::string& arm) {
  std::string xml = Read(kArmXml);
  const std::size_t at = xml.find("<custom>");
  xml.insert(at + 8, "\n    <text name=\"rtw_robot\" data=\"" + robot +
                         "\"/>\n    <text name=\"rtw_arm\" data=\"" + arm + "\"/>");
  return rtw::testing::WriteTemp(name, xml);
}

// A recording of one robot and a model of another are refused before any
// work, naming both files and the field; so are two arms.
TEST(JobsTest, InputsOfDifferentRobotsOrArmsAreRefused) {
  SynthRecordingOptions s;
  s.model = kArmXml;
  s.samples = 60;
  const std::string csv = RunSynthRecording(s).files[0].content;
  s.dynamics = true;
  s.duration = 0.2;
  const std::string dyn = RunSynthRecording(s).files[0].content;
  const std::string model_a = ModelOf("robot_a.xml", "rtw-A", "left");
  const std::string of_b =
      rtw::testing::WriteTemp("jobs_robot_b.csv", WithLine(csv, "# robot: rtw-B"));
  const std::string robot_message =
      "^" + rtw::testing::RegexQuote(of_b + ": metadata 'robot' is 'rtw-B', but " + model_a +
                                     " is a model of robot 'rtw-A' (custom text 'rtw_robot'): a "
                                     "recording and a model of different robots") + "$";
  KinematicsJobOptions k;
  k.model = model_a;
  k.data = of_b;
  RTW_EXPECT_THROWS_MESSAGE(RunKinematicCalibration(k), rtw::InputError, robot_message);
  DynamicsJobOptions d;
  d.model = model_a;
  d.data = rtw::testing::WriteTemp("jobs_dyn_robot_b.csv", WithLine(dyn, "# robot: rtw-B"));
  RTW_EXPECT_THROWS_MESSAGE(
      RunDynamicCalibration(d), rtw::InputError,
      "^" + rtw::testing::RegexQuote(d.data + ": metadata 'robot' is 'rtw-B', but " + model_a +
                                     " is a model of robot 'rtw-A'"));
  // The same robot, another arm.
  k.data = rtw::testing::WriteTemp("jobs_robot_a_right.csv",
                                   WithLine(csv, "# robot: rtw-A\n# arm: right"));
  RTW_EXPECT_THROWS_MESSAGE(
      RunKinematicCalibration(k), rtw::InputError,
      "^" + rtw::testing::RegexQuote(k.data + ": metadata 'arm' is 'right', but the arm of " +
                                     model_a + " being calibrated is 'left' (custom text "
                                               "'rtw_arm'): a recording and a model of different "
                                               "arms") + "$");
  // A two-arm scene's arm is the one asked for.
  k.model = kBimanual;
  k.arm = ArmSide::kLeft;
  k.data = rtw::testing::WriteTemp("jobs_right.csv", WithLine(csv, "# arm: right"));
  RTW_EXPECT_THROWS_MESSAGE(RunKinematicCalibration(k), rtw::InputError,
                            "jobs_right.csv: metadata 'arm' is 'right', but the arm of .*"
                            "scene_bimanual.xml being calibrated is 'left' \\(arm\\)");
}

// A calibration writes the robot and arm of its recording into the model,
// and a synthetic recording from that model is of them.
TEST(JobsTest, ACalibratedModelIsOfTheRobotAndArmOfItsRecording) {
  SynthRecordingOptions s;
  s.model = kArmXml;
  s.samples = 60;
  KinematicsJobOptions k;
  k.model = kArmXml;
  k.data = rtw::testing::WriteTemp(
      "jobs_robot_c.csv",
      WithLine(RunSynthRecording(s).files[0].content, "# robot: rtw-C\n# arm: left"));
  const KinematicsRun run = RunKinematicCalibration(k);
  ASSERT_TRUE(run.result.fit.usable()) << run.result.fit.Summary();
  EXPECT_EQ(run.report["robot"], "rtw-C");
  ASSERT_EQ(run.files[1].name, "scene_calibrated.xml");
  const std::string model = rtw::testing::WriteTemp("jobs_robot_c.xml", run.files[1].content);
  const CalibrationArm arm = LoadCalibrationArm(model, std::nullopt);
  EXPECT_EQ(arm.robot, "rtw-C");
  EXPECT_EQ(arm.side, "left");
  s.model = model;
  const std::string synth = RunSynthRecording(s).files[0].content;
  EXPECT_NE(synth.find("\n# robot: rtw-C\n# arm: left\n"), std::string::npos)
      << synth.substr(0, 300);
  // The nominal model states no robot: any recording goes with it.
  EXPECT_EQ(LoadCalibrationArm(kArmXml, std::nullopt).robot, "");
  EXPECT_EQ(LoadCalibrationArm(kBimanual, ArmSide::kRight).side, "right");
}

TEST(JobsTest, BadRecordingIsAnInputErrorNamingTheFile) {
  const std::string bad = rtw::testing::WriteTemp("jobs_bad.csv", "# rtw_recording: 1\nt,l1\n");
  KinematicsJobOptions k;
  k.model = kArmXml;
  k.data = bad;
  RTW_EXPECT_THROWS_MESSAGE(RunKinematicCalibration(k), rtw::InputError, "jobs_bad.csv");
}

TEST(JobsTest, TissueWriteRecordsASkippedPlot) {
  TissueJobOptions t;
  t.law = TissueLaw::kThighSkin;
  t.law_depth = 0.004;
  TissueRun run = RunTissueCalibration(t);
  EXPECT_EQ(run.report["plot"], "fit.png");
  EXPECT_FALSE(run.curves_json.empty());
  const std::string out = rtw::testing::TempPath("jobs_tissue");
  fs::remove_all(out);
  std::string seen_json;
  const std::string why = WriteTissueOutputSet(&run, out, [&](const std::string& json, const std::string& png) {
    seen_json = Read(json);
    std::ofstream(png) << "half a PNG";  // a failing plotter's leftover
    return std::string("no matplotlib here");
  }, nullptr);
  EXPECT_EQ(why, "no matplotlib here");
  EXPECT_EQ(seen_json, run.curves_json);
  EXPECT_TRUE(run.report["plot"].is_null());
  EXPECT_EQ(run.report["plot_skipped"], "no matplotlib here");
  EXPECT_FALSE(fs::exists(out + "/fit.png"));
  EXPECT_EQ(Read(out + "/report.json"), run.report.dump(2) + "\n");
  EXPECT_EQ(Read(out + "/.rtwin-output"),
            "rtwin output set written by: rtwin calibrate tissue\nfiles: curves.json "
            "report.json\n");
}

}  // namespace
}  // namespace rtw::calibration
