// The calibration jobs (calibration/jobs.h): the words of the front ends, the
// arm a model names, option checks naming the field, the outputs in memory
// and their one atomic write, the refusal of a non-converged kinematic fit.
#include "calibration/jobs.h"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "src/base/errors.h"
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
  WriteOutputSet(synth, dir);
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
  WriteOutputSet(run, out);
  for (const OutputFile& f : run.files) EXPECT_EQ(Read(out + "/" + f.name), f.content) << f.name;

  // A final stage that does not converge is an error naming the data and
  // the option to raise by its field; the caller names it its own way.
  k.max_iterations = 1;
  RTW_EXPECT_THROWS_MESSAGE(RunKinematicCalibration(k), NotConvergedError,
                            "recording.csv: the final least-squares stage ended with "
                            "NO_CONVERGENCE after [0-9]+ iterations \\(raise max_iterations\\)$");
  const NotConvergedError e(k.data, ceres::NO_CONVERGENCE, 1);
  EXPECT_TRUE(e.at_iteration_limit());
  EXPECT_EQ(e.Message("--max-iterations"),
            k.data + ": the final least-squares stage ended with NO_CONVERGENCE after 1 iterations "
                     "(raise --max-iterations)");
  EXPECT_EQ(NotConvergedError(k.data, ceres::FAILURE, 3).Message("--max-iterations"),
            k.data + ": the final least-squares stage ended with FAILURE after 3 iterations");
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
  });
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
