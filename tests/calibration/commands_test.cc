// The calibration commands as library calls (calibration/commands.h): the
// arm a model names, option checks, the outputs in memory and their one
// atomic write, the refusal of a non-converged kinematic fit.
#include "calibration/commands.h"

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

TEST(CommandsTest, LoadCalibrationArmPicksTheArm) {
  const CalibrationArm one = LoadCalibrationArm(kArmXml, "");
  EXPECT_EQ(one.prefix, "");
  EXPECT_EQ(one.model_path, kArmXml);
  const CalibrationArm left = LoadCalibrationArm(kBimanual, "left");
  EXPECT_EQ(left.prefix, "left_");
  EXPECT_GT(left.geometry.d1, 0);
  RTW_EXPECT_THROWS_MESSAGE(LoadCalibrationArm(kBimanual, ""), std::invalid_argument,
                            "scene_bimanual.xml: the model has two arms; pass --arm left\\|right");
  RTW_EXPECT_THROWS_MESSAGE(LoadCalibrationArm(kBimanual, "middle"), std::invalid_argument,
                            "no arm 'middle'");
  RTW_EXPECT_THROWS_MESSAGE(LoadCalibrationArm("", ""), std::invalid_argument,
                            "model: a path is required");
}

TEST(CommandsTest, OptionsOutsideTheCommandLineRangesAreErrors) {
  SynthRecordingOptions s;
  s.model = kArmXml;
  s.samples = 3;
  RTW_EXPECT_THROWS_MESSAGE(RunSynthRecording(s), std::invalid_argument, "samples = 3");
  s.samples = 20;
  s.leg_units = "inch";
  RTW_EXPECT_THROWS_MESSAGE(RunSynthRecording(s), std::invalid_argument,
                            "leg_units = 'inch': expected one of counts, m");
  KinematicsCommandOptions k;
  k.model = kArmXml;
  k.data = "x.csv";
  k.heldout = 0.95;
  RTW_EXPECT_THROWS_MESSAGE(RunKinematicCalibration(k), std::invalid_argument, "heldout");
  k.heldout = 0.2;
  k.sigma_position = -1.0;
  RTW_EXPECT_THROWS_MESSAGE(RunKinematicCalibration(k), std::invalid_argument, "sigma_position");
  TissueCommandOptions t;
  RTW_EXPECT_THROWS_MESSAGE(RunTissueCalibration(t), std::invalid_argument,
                            "give curve files or the law thigh-skin");
  t.law = "thigh-skin";
  t.cells = 40;
  RTW_EXPECT_THROWS_MESSAGE(RunTissueCalibration(t), std::invalid_argument, "cells");
}

TEST(CommandsTest, SynthThenKinematicsInMemoryThenOneWrite) {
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
  const std::string dir = rtw::testing::TempPath("commands_synth");
  fs::remove_all(dir);
  synth.Write(dir);
  EXPECT_EQ(Read(dir + "/recording.csv"), synth.files[0].content);
  EXPECT_EQ(Read(dir + "/.rtwin-output"),
            "rtwin output set written by: rtwin synth-recording\nfiles: recording.csv "
            "truth.json\n");

  KinematicsCommandOptions k;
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
  const std::string out = rtw::testing::TempPath("commands_kin");
  fs::remove_all(out);
  EXPECT_FALSE(fs::exists(out));
  run.Write(out);
  for (const OutputFile& f : run.files) EXPECT_EQ(Read(out + "/" + f.name), f.content) << f.name;

  // A final stage that does not converge is an error naming the data.
  k.max_iterations = 1;
  RTW_EXPECT_THROWS_MESSAGE(RunKinematicCalibration(k), std::runtime_error,
                            "recording.csv: the final least-squares stage ended with "
                            "NO_CONVERGENCE after [0-9]+ iterations \\(raise --max-iterations\\)");
}

TEST(CommandsTest, BadRecordingIsAnInputErrorNamingTheFile) {
  const std::string bad = rtw::testing::WriteTemp("commands_bad.csv", "# rtw_recording: 1\nt,l1\n");
  KinematicsCommandOptions k;
  k.model = kArmXml;
  k.data = bad;
  RTW_EXPECT_THROWS_MESSAGE(RunKinematicCalibration(k), rtw::InputError, "commands_bad.csv");
}

TEST(CommandsTest, TissueWriteRecordsASkippedPlot) {
  TissueCommandOptions t;
  t.law = "thigh-skin";
  t.law_depth = 0.004;
  TissueRun run = RunTissueCalibration(t);
  EXPECT_EQ(run.report["plot"], "fit.png");
  EXPECT_FALSE(run.curves_json.empty());
  const std::string out = rtw::testing::TempPath("commands_tissue");
  fs::remove_all(out);
  std::string seen_json;
  const std::string why = run.Write(out, [&](const std::string& json, const std::string& png) {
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
