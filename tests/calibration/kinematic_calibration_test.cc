// Kinematic calibration on synthetic recordings with known truth (a few seeds;
// the 100-seed Monte Carlo is kinematic_monte_carlo_test, label `long`):
// recovery within the reported uncertainty, outliers, errors before/after,
// and deliberately unidentifiable setups.
#include "rtwin/calibration/kinematic_calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "rtwin/src/base/errors.h"
#include "tests/calibration/calibration_test_util.h"
#include "tests/test_support.h"

namespace rtw::calibration {
namespace {

using testing::LoadTwin;
using testing::SynthFor;
using testing::ZScores;

const testing::Twin& TheTwin() {
  static const testing::Twin* const kTwin = new testing::Twin(LoadTwin());
  return *kTwin;
}

KinematicCalibrationResult Calibrate(const SynthOptions& so, const SynthResult& synth,
                                     std::vector<std::string> freeze = {}) {
  KinematicCalibrationOptions o;
  o.nominal = so.nominal;
  o.freeze = std::move(freeze);
  return CalibrateKinematics(synth.recording, o);
}

const ParameterEstimate& Find(const KinematicCalibrationResult& r, const std::string& name) {
  for (const ParameterEstimate& e : r.parameters) {
    if (e.name == name) return e;
  }
  throw std::out_of_range(name);
}

TEST(KinematicCalibrationTest, FewSeedsRecoverTheTruthWithinTheReportedSigma) {
  int checked = 0, within3 = 0;
  double worst = 0;
  for (std::uint64_t seed : {11, 12, 13, 14, 15}) {
    const SynthOptions so = SynthFor(TheTwin(), seed, 300);
    const SynthResult synth = SynthesizeRecording(so);
    const KinematicCalibrationResult r = Calibrate(so, synth);
    for (const auto& [name, z] : ZScores(r, synth.truth)) {
      for (double x : z) {
        ++checked;
        within3 += std::abs(x) < 3;
        worst = std::max(worst, std::abs(x));
      }
    }
    // Every identifiable scalar of the report was checked.
    EXPECT_EQ(r.identifiability.estimated.size(), 47u) << "seed " << seed;
  }
  std::printf("%d of %d estimates within 3 sigma, worst |z| %.2f\n", within3, checked, worst);
  EXPECT_GE(within3, static_cast<int>(0.97 * checked));
  EXPECT_LT(worst, 5.0);
}

TEST(KinematicCalibrationTest, FlagsTheInjectedOutliersAndReachesTheNoiseFloor) {
  const SynthOptions so = SynthFor(TheTwin(), 21, 400);
  const SynthResult synth = SynthesizeRecording(so);
  const KinematicCalibrationResult r = Calibrate(so, synth);
  std::vector<int> truth_lines;
  for (int k : synth.outlier_samples) truth_lines.push_back(synth.recording.samples[k].line);
  EXPECT_EQ(r.outlier_lines, truth_lines);
  // 3D position rms of pure noise is sqrt(3) sigma; orientation likewise.
  const double noise_p = std::sqrt(3.0) * so.sigma_position;
  const double noise_r = std::sqrt(3.0) * so.sigma_orientation;
  EXPECT_NEAR(r.fit_after.rms_position, noise_p, 0.1 * noise_p);
  EXPECT_NEAR(r.fit_after.rms_orientation, noise_r, 0.1 * noise_r);
  EXPECT_LT(r.heldout_after.rms_position, 1.15 * noise_p);
  EXPECT_GT(r.fit_before.rms_position, 2 * r.fit_after.rms_position);
  EXPECT_GT(r.heldout_before.rms_position, 2 * r.heldout_after.rms_position);
  EXPECT_NEAR(r.variance_factor, 1.0, 0.15);
  EXPECT_EQ(r.samples_heldout, 80);
  EXPECT_EQ(r.termination, ceres::CONVERGENCE);
}

TEST(KinematicCalibrationTest, NamesTheGaugeFreedomsOfTheFullModel) {
  const SynthOptions so = SynthFor(TheTwin(), 31, 300);
  const KinematicCalibrationResult r = Calibrate(so, SynthesizeRecording(so));
  std::vector<std::string> names;
  for (const TangentParameter& t : TangentParameters()) names.push_back(t.name);
  std::vector<std::string> frozen;
  for (int k : r.identifiability.frozen) frozen.push_back(names[k]);
  std::sort(frozen.begin(), frozen.end());
  EXPECT_EQ(frozen, (std::vector<std::string>{"U1.y", "offset.motor2", "offset.motor3"}));
  EXPECT_EQ(r.identifiability.rank, 47);
  for (const Dependency& d : r.identifiability.dependencies) {
    const std::string text = DependencyText(d, names);
    if (names[d.parameter] == "U1.y") {
      // A rotation of the base about z_B: base anchors, fulcrum, registration.
      EXPECT_NE(text.find("registration.rz"), std::string::npos) << text;
      EXPECT_NE(text.find("fulcrum.y"), std::string::npos) << text;
    } else if (names[d.parameter] == "offset.motor2") {
      // Only the yaw part of the motor offsets is seen; roll = marker rotation.
      EXPECT_NE(text.find("offset.motor1"), std::string::npos) << text;
      EXPECT_NE(text.find("tool.rz"), std::string::npos) << text;
    } else {
      EXPECT_TRUE(d.no_effect) << text;
    }
  }
  EXPECT_FALSE(Find(r, "U1.y").identifiable);
  EXPECT_TRUE(std::isnan(Find(r, "U1.y").sigma[0]));
  EXPECT_DOUBLE_EQ(Find(r, "U1.y").value[0], Find(r, "U1.y").nominal[0]);
  EXPECT_GT(r.identifiability.condition_number, 1.0);
  EXPECT_TRUE(std::isfinite(r.identifiability.condition_number));
  EXPECT_FALSE(std::isfinite(r.identifiability.condition_number_all));
}

TEST(KinematicCalibrationTest, PositionOnlyTrackingCannotSeeTheMarkerRotation) {
  SynthOptions so = SynthFor(TheTwin(), 41, 300);
  so.orientation = false;
  const KinematicCalibrationResult r = Calibrate(so, SynthesizeRecording(so));
  for (const char* n : {"tool.rx", "tool.ry", "tool.rz"}) {
    EXPECT_FALSE(Find(r, n).identifiable) << n;
  }
  EXPECT_TRUE(Find(r, "d4").identifiable);
  EXPECT_TRUE(Find(r, "registration.rotation").identifiable);
}

TEST(KinematicCalibrationTest, AFixedJawOpeningLeavesTheMotor3ColumnUnidentified) {
  // Motor 3 becomes an affine function of motors 1 and 2, so its coupling
  // column is confounded with the others (exactly: no encoder quantisation).
  SynthOptions so = SynthFor(TheTwin(), 51, 300);
  so.fixed_grip = 0.004;
  so.motor_rad_per_count = 0;
  const KinematicCalibrationResult exact = Calibrate(so, SynthesizeRecording(so));
  EXPECT_FALSE(Find(exact, "coupling.yaw.motor3").identifiable);
  EXPECT_FALSE(Find(exact, "coupling.roll.motor3").identifiable);
  EXPECT_EQ(exact.identifiability.frozen.size(), 5u);
  // With quantisation noise the columns are no longer exactly dependent:
  // estimated, but with a sigma orders of magnitude above the well-designed
  // experiment's (practically unidentifiable, and reported so).
  so.motor_rad_per_count = 2 * kPi / 4096;
  const KinematicCalibrationResult noisy = Calibrate(so, SynthesizeRecording(so));
  const SynthOptions good = SynthFor(TheTwin(), 51, 300);
  const KinematicCalibrationResult reference = Calibrate(good, SynthesizeRecording(good));
  const ParameterEstimate& e = Find(noisy, "coupling.yaw.motor3");
  if (e.identifiable) {
    EXPECT_GT(e.sigma[0], 30 * Find(reference, "coupling.yaw.motor3").sigma[0]);
  }
}

TEST(KinematicCalibrationTest, FrozenParametersStayNominalAndAreReportedAsFrozen) {
  const SynthOptions so = SynthFor(TheTwin(), 61, 200);
  const KinematicCalibrationResult r =
      Calibrate(so, SynthesizeRecording(so), {"coupling", "offset.gross_rotation"});
  for (const char* n : {"coupling.yaw.motor1", "coupling.roll.motor3", "offset.gross_rotation"}) {
    const ParameterEstimate& e = Find(r, n);
    EXPECT_FALSE(e.identifiable) << n;
    EXPECT_TRUE(e.user_frozen) << n;
    EXPECT_DOUBLE_EQ(e.value[0], e.nominal[0]) << n;
  }
  RTW_EXPECT_THROWS_MESSAGE(MatchParameters("bogus"), OptionError,
      "^freeze: 'bogus' matches no calibration parameter \\(names: d1, A2\\.x, fulcrum\\.z, offset\\.leg1, offset\\.motor2, coupling\\.yaw\\.motor1, registration, tool\\.rx, \\.\\.\\.; a prefix such as 'A', 'coupling' or 'offset\\.motor' selects a group\\)");
  // An empty key matches nothing (it read past the key's start before, a
  // finding of the perturbation fuzz target).
  RTW_EXPECT_THROWS_MESSAGE(MatchParameters(""), OptionError, "^freeze: '' matches no calibration parameter");
  EXPECT_EQ(MatchParameters("A").size(), 9u);
  EXPECT_EQ(MatchParameters("offset.motor").size(), 3u);
  EXPECT_EQ(MatchParameters("registration").size(), 6u);
}

TEST(KinematicCalibrationTest, TooFewTrackedSamplesIsAnError) {
  SynthOptions so = SynthFor(TheTwin(), 71, 12);
  SynthResult synth = SynthesizeRecording(so);
  for (int k = 0; k < 4; ++k) synth.recording.samples[k].X_XM.reset();
  KinematicCalibrationOptions o;
  o.nominal = so.nominal;
  RTW_EXPECT_THROWS_MESSAGE(CalibrateKinematics(synth.recording, o), std::invalid_argument,
                            "only 8 tracked samples");
}

TEST(KinematicCalibrationTest, ReportHasTheDocumentedFields) {
  const SynthOptions so = SynthFor(TheTwin(), 81, 200);
  const KinematicCalibrationResult r = Calibrate(so, SynthesizeRecording(so));
  const nlohmann::json j = KinematicReportJson(r, "x.csv");
  for (const char* k : {"parameters", "rms_before", "rms_after", "heldout", "condition_number",
                        "identifiability", "samples", "noise", "variance_factor", "solver",
                        "status", "reasons"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  for (const std::string& name : ReportedNames()) {
    const nlohmann::json& p = j["parameters"][name];
    for (const char* k : {"value", "sigma", "nominal", "identifiable", "status"}) {
      EXPECT_TRUE(p.contains(k)) << name << "." << k;
    }
  }
  EXPECT_EQ(j["status"], "usable") << j["reasons"].dump(1);
  EXPECT_EQ(j["parameters"]["d1"]["status"], "estimated");
  EXPECT_EQ(j["parameters"]["registration.rotation"]["status"], "estimated");
  EXPECT_EQ(j["parameters"]["registration.rotation"]["value"].size(), 4u);
  EXPECT_EQ(j["parameters"]["registration.rotation"]["sigma"].size(), 3u);
  EXPECT_TRUE(j["parameters"]["U1.y"]["sigma"].is_null());
  EXPECT_GT(j["rms_before"]["position"].get<double>(), j["rms_after"]["position"].get<double>());
  EXPECT_TRUE(j["heldout"].contains("rms_after"));
  // Units per parameter: a leg offset is a length, the gross-rotation and
  // motor offsets angles, the coupling rad per rad.
  const nlohmann::json& u = j["units"];
  EXPECT_EQ(u["parameters.d1.*"], "m");
  EXPECT_EQ(u["parameters.offset.leg2.*"], "m");
  EXPECT_EQ(u["parameters.offset.gross_rotation.*"], "rad");
  EXPECT_EQ(u["parameters.offset.motor1.*"], "rad");
  EXPECT_EQ(u["parameters.coupling.roll.motor3.*"], "1");
  EXPECT_EQ(u["parameters.tool.rz.*"], "rad");
  EXPECT_EQ(u["parameters.registration.rotation.value"], "1");
  EXPECT_EQ(u["parameters.registration.rotation.sigma"], "rad");
  EXPECT_EQ(u["heldout.*.orientation"], "rad");
}

TEST(KinematicCalibrationTest, EveryParameterHasAUnit) {
  for (const TangentParameter& t : TangentParameters()) {
    const std::string unit = ParameterUnit(t.name);
    EXPECT_TRUE(unit == "m" || unit == "rad" || unit == "1") << t.name << ": " << unit;
  }
  for (const std::string& name : ReportedNames()) EXPECT_FALSE(ParameterUnit(name).empty()) << name;
  EXPECT_EQ(ParameterUnit("registration.rx"), "rad");
  EXPECT_EQ(ParameterUnit("fulcrum.z"), "m");
  EXPECT_THROW(ParameterUnit("B1.x"), std::invalid_argument);
}

}  // namespace
}  // namespace rtw::calibration
