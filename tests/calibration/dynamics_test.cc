// Dynamic identification with the twin in the loop, on recordings the twin
// made with known (perturbed) parameters.
#include "rtwin/calibration/dynamics.h"

#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "rtwin/src/base/errors.h"
#include "tests/calibration/calibration_test_util.h"
#include "tests/test_support.h"

namespace rtw::calibration {
namespace {

TEST(DynamicsTest, RecoversLegAndMotorParametersFromASyntheticRecording) {
  const twin::ModelPtr m = twin::LoadModel(testing::kArmXml);
  const twin::ArmBinding arm = twin::BindArm(m.get(), "");
  const DynamicParameters nominal = ReadDynamics(m.get(), arm);
  const DynamicParameters truth = PerturbDynamics(nominal, 5);
  const Recording rec = SynthesizeDynamicsRecording(m.get(), "", truth, 5, 1.0);
  DynamicsOptions o;
  const DynamicsResult r = IdentifyDynamics(m.get(), "", rec, o);
  const auto t = truth.ToArray(), n = nominal.ToArray();
  // Relative tolerance per parameter; cable.timeconst is reported but not
  // checked: its estimate is biased by the unmeasured cable stretch at the
  // segment starts (docs/calibration.md).
  const double tolerance[kNumDynamic] = {0.02, 0.02, 0.02, 0.01, 0.03, -1};
  for (int k = 0; k < kNumDynamic; ++k) {
    const DynamicsEstimate& e = r.parameters[k];
    std::printf("%-18s %.6g (truth %.6g, nominal %.6g, sigma %.3g)\n", e.name.c_str(), e.value,
                t[k], n[k], e.sigma);
    EXPECT_TRUE(e.identifiable) << e.name;
    EXPECT_DOUBLE_EQ(e.nominal, n[k]);
    if (tolerance[k] > 0) {
      EXPECT_NEAR(e.value, t[k], tolerance[k] * t[k]) << e.name;
    }
  }
  EXPECT_LT(r.rms_after[0], 0.05 * r.rms_before[0]) << "legs";
  EXPECT_LT(r.rms_after[2], 0.5 * r.rms_before[2]) << "motors";
  EXPECT_GE(r.correlation_time, 1.0);
  const nlohmann::json j = DynamicsReportJson(r, "x.csv");
  EXPECT_TRUE(j["parameters"]["leg.armature"].contains("sigma"));
  EXPECT_EQ(j["identifiability"]["rank"], 6);
  // The right model: a usable answer, every parameter estimated.
  EXPECT_EQ(j["status"], "usable") << j["reasons"].dump(1);
  EXPECT_EQ(j["solver"]["termination"], "CONVERGENCE");
  EXPECT_EQ(j["identifiability_at_solution"]["rank"], 6);
  for (const char* name : DynamicNames()) {
    EXPECT_EQ(j["parameters"][name]["status"], "estimated") << name;
  }
}

TEST(DynamicsTest, FrozenParametersStayAndBadRecordingsAreRejected) {
  const twin::ModelPtr m = twin::LoadModel(testing::kArmXml);
  const twin::ArmBinding arm = twin::BindArm(m.get(), "");
  const DynamicParameters nominal = ReadDynamics(m.get(), arm);
  Recording rec = SynthesizeDynamicsRecording(m.get(), "", PerturbDynamics(nominal, 6), 6, 0.5);
  DynamicsOptions o;
  o.freeze = {"cable", "motor"};
  o.max_iterations = 3;
  const DynamicsResult r = IdentifyDynamics(m.get(), "", rec, o);
  EXPECT_FALSE(r.parameters[4].identifiable);
  EXPECT_FALSE(r.parameters[5].identifiable);
  EXPECT_DOUBLE_EQ(r.calibrated.cable_timeconst, nominal.cable_timeconst);
  o.freeze = {"bogus"};
  RTW_EXPECT_THROWS_MESSAGE(IdentifyDynamics(m.get(), "", rec, o), OptionError,
                            "^freeze: 'bogus' is not a dynamic parameter");
  o.freeze.clear();
  rec.samples[7].command.reset();
  RTW_EXPECT_THROWS_MESSAGE(IdentifyDynamics(m.get(), "", rec, o), std::invalid_argument,
                            "needs the actuator commands");
}

}  // namespace
}  // namespace rtw::calibration
