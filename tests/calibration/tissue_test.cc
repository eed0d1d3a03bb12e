// Tissue calibration: the MuJoCo test rigs, recovery of the modulus of
// curves the twin made itself, the real phantom curves of data/phantom/, and
// the curve readers.
#include "rtwin/calibration/tissue.h"

#include <cmath>
#include <cstdio>
#include <random>
#include <regex>

#include <gtest/gtest.h>

#include "rtwin/src/base/csv.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/se3.h"
#include "tests/test_support.h"

namespace rtw::calibration {
namespace {

using rtw::testing::WriteTemp;

const std::string kPhantom = std::string(RTW_SOURCE_DIR) + "/data/phantom/";

// A curve made by the rig itself at `material`, resampled on its own grid,
// with seeded force noise.
ForceCurve SyntheticCurve(const TissueRig& rig, const TissueMaterial& material, double max,
                          int points, double noise, unsigned seed) {
  const RigCurve sim = SimulateRig(rig, material, 1.2 * max);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0, noise);
  ForceCurve c;
  c.name = "synthetic";
  for (int k = 1; k <= points; ++k) {
    const double x = max * (k - 0.3) / points;
    c.displacement.push_back(x);
    c.force.push_back(InterpolateForce(sim, x) + n(rng));
  }
  return c;
}

TEST(TissueTest, CompressionRigMatchesUniaxialStressAtSmallStrain) {
  TissueRig rig;
  TissueMaterial m;
  m.young = 40e3;
  const RigCurve c = SimulateRig(rig, m, 0.003);
  // Slipping plates: F = E A delta / H (the prism has the cylinder's area).
  const double area = kPi * rig.diameter * rig.diameter / 4;
  for (double x : {0.001, 0.002}) {
    EXPECT_NEAR(InterpolateForce(c, x), m.young * area * x / rig.height,
                2e-3 * m.young * area * x / rig.height);
  }
  // Quasi-static: a twice slower ramp gives the same force.
  TissueRig slow = rig;
  slow.ramp_time *= 2;
  EXPECT_NEAR(InterpolateForce(SimulateRig(slow, m, 0.003), 0.002), InterpolateForce(c, 0.002),
              1e-3 * InterpolateForce(c, 0.002));
}

TEST(TissueTest, RecoversTheModulusOfACompressionCurveOfTheTwin) {
  TissueRig rig;
  rig.test_rate = 10e-3 / 60;  // 10 mm/min
  const TissueMaterial truth{37e3, 0.45, 0.002};
  const ForceCurve c = SyntheticCurve(rig, truth, 0.004, 150, 0.02, 1);
  TissueFitOptions o;
  o.prior = {80e3, 0.45, 0.002};
  const TissueFitResult r = FitTissue({c}, rig, o);
  std::printf("E %.1f Pa (truth %.1f), sigma %.3g, %d simulations, %.2f s\n", r.material.young,
              truth.young, *r.parameters[0].sigma, r.simulations, r.seconds);
  EXPECT_NEAR(r.material.young, truth.young, 0.02 * truth.young);
  ASSERT_TRUE(r.parameters[0].sigma.has_value());
  EXPECT_LT(std::abs(r.material.young - truth.young), 4 * *r.parameters[0].sigma + 1e-6);
  // Slipping plates: Poisson's ratio has no effect; a 10 mm/min test too
  // slow for damping to show.
  EXPECT_FALSE(r.parameters[1].identifiable);
  EXPECT_FALSE(r.parameters[2].identifiable);
  EXPECT_DOUBLE_EQ(r.material.poisson, 0.45);
  EXPECT_LT(r.rms_residual, 0.03);
}

TEST(TissueTest, RecoversTheModulusOfAnIndentationCurveAndFlagsPoisson) {
  TissueRig rig;
  rig.test = TissueTest::kIndentation;
  rig.pad_size = 0.04;
  rig.punch_size = 0.02;
  rig.cells_xy = 2;
  rig.cells_z = 1;
  rig.ramp_time = 0.2;
  const TissueMaterial truth{8e3, 0.45, 0.0};
  const ForceCurve c = SyntheticCurve(rig, truth, 0.002, 40, 0.0, 2);
  TissueFitOptions o;
  o.max_depth = 0.002;
  o.prior = {20e3, 0.45, 0.0};
  const TissueFitResult r = FitTissue({c}, rig, o);
  EXPECT_NEAR(r.material.young, truth.young, 0.02 * truth.young);
  // E and nu scale the indentation force together: only one is estimated.
  EXPECT_FALSE(r.parameters[1].identifiable);
  EXPECT_GT(r.parameters[1].sensitivity, 0.01) << "nu matters, but is confounded with E";
  const nlohmann::json j = TissueReportJson(r, {c});
  EXPECT_EQ(j["status"], "usable");
  EXPECT_EQ(j["reasons"], nlohmann::json::array());
  EXPECT_EQ(j["young_modulus"]["status"], "estimated");
  EXPECT_EQ(j["poisson"]["status"], "unidentifiable");
  EXPECT_EQ(j["solver"]["termination"], "CONVERGENCE");
}

// A curve far softer than any tissue (E = 30 Pa): the fit finds it, and says
// the answer is outside the range of soft tissue (TissueRanges).
TEST(TissueTest, AModulusOutsideTheRangeOfTissueIsNotUsable) {
  TissueRig rig;
  rig.test = TissueTest::kIndentation;
  rig.pad_size = 0.04;
  rig.punch_size = 0.02;
  rig.cells_xy = 2;
  rig.cells_z = 1;
  rig.ramp_time = 0.2;
  const ForceCurve c = SyntheticCurve(rig, {30, 0.45, 0.0}, 0.002, 40, 0.0, 2);
  TissueFitOptions o;
  o.prior = {20e3, 0.45, 0.0};
  const TissueFitResult r = FitTissue({c}, rig, o);
  const nlohmann::json j = TissueReportJson(r, {c});
  std::printf("%s\n", j["reasons"].dump(1).c_str());
  EXPECT_EQ(j["status"], "out_of_range");
  ASSERT_FALSE(j["reasons"].empty());
  EXPECT_EQ(j["reasons"][0]["kind"], "out_of_range");
  EXPECT_EQ(j["reasons"][0]["parameters"], nlohmann::json({"young_modulus"}));
  EXPECT_TRUE(std::regex_search(j["reasons"][0]["message"].get<std::string>(),
                                std::regex("^young_modulus = 3[0-9.]* Pa \\(sigma .*\\) is below 100 Pa "
                                           "\\(soft tissue")))
      << j["reasons"][0]["message"];
  EXPECT_EQ(j["young_modulus"]["status"], "unusable");
}

TEST(TissueTest, RealPhantomsAreOrderedAndMatchTheirOwnLinearModulus) {
  // Softest to stiffest: EcoFlex 00-10 with thinner, 00-10, 00-30, 00-50.
  double previous = 0;
  for (const char* material : {"EF10_50T", "EF10_0T", "EF30_0T", "EF50_0T"}) {
    const std::string dir = kPhantom + material + "/" + material;
    std::vector<ForceCurve> curves = {ReadForceCurve(dir + "_A1.csv"),
                                      ReadForceCurve(dir + "_B1.csv")};
    TissueFitOptions o;
    const TissueFitResult r = FitTissue(curves, TissueRig(), o);
    std::printf("%-9s E = %6.1f kPa (sigma %.2f kPa, per curve %.1f / %.1f), linear slope %.1f "
                "kPa, residual %.1f%%, measured/simulated at 67%% strain %.2f\n",
                material, 1e-3 * r.material.young, 1e-3 * *r.parameters[0].sigma,
                1e-3 * r.young_per_curve[0], 1e-3 * r.young_per_curve[1],
                1e-3 * r.apparent_modulus, 100 * r.rms_relative, r.large_strain_ratio_at_max);
    EXPECT_GT(r.material.young, previous) << material;
    previous = r.material.young;
    // The simulated fit agrees with the slope of the data over the same range.
    EXPECT_NEAR(r.material.young, r.apparent_modulus, 0.12 * r.apparent_modulus) << material;
    EXPECT_LT(r.rms_relative, 0.10) << material;
    // Silicone stiffens at large strain; linear elasticity cannot follow.
    EXPECT_GT(r.large_strain_ratio_at_max, 1.5) << material;
    EXPECT_GT(r.large_strain_rms_relative, 0.1) << material;
  }
}

TEST(TissueTest, ReadsThePhantomFormatAndRejectsBadInput) {
  const ForceCurve c = ReadForceCurve(kPhantom + "EF30_0T/EF30_0T_A1.csv");
  EXPECT_EQ(c.name, "EF30_0T_A1");
  ASSERT_TRUE(c.height && c.diameter && c.rate);
  EXPECT_DOUBLE_EQ(*c.height, 0.030);
  EXPECT_DOUBLE_EQ(*c.diameter, 0.050);
  // The crosshead speed from the time column (the metadata says 10 mm/min).
  EXPECT_NEAR(*c.rate * 60e3, 10.0, 0.05);
  EXPECT_GT(c.displacement.size(), 1000u);

  const std::string bad = WriteTemp(
      "bad_phantom.csv",
      "X\nCylinder Height: 30mm;\nTime (s),Compression (mm),Load (N)\n0,0,0\n0.1,0.01,zz\n");
  RTW_EXPECT_THROWS_MESSAGE(ReadForceCurve(bad), InputError,
                            "bad_phantom\\.csv:5:10: column 'Load \\(N\\)': expected a number, got 'zz'");
  const std::string generic = WriteTemp(
      "generic_curve.csv", "# height: 0.02\ndisplacement,force,time\n0.001,0.5,1\n0.002,1.1,2\n");
  const ForceCurve g = ReadForceCurve(generic);
  EXPECT_DOUBLE_EQ(*g.height, 0.02);
  EXPECT_DOUBLE_EQ(*g.rate, 0.001);
  const std::string missing = WriteTemp("no_force.csv", "displacement,load\n0.001,0.5\n");
  RTW_EXPECT_THROWS_MESSAGE(ReadForceCurve(missing), InputError, "missing column 'force'");
  TissueFitOptions o;
  o.max_strain = 0.0001;
  RTW_EXPECT_THROWS_MESSAGE(FitTissue({c}, TissueRig(), o), std::invalid_argument, "fewer than 3 points");
}

// Regression: an all-zero curve was "fitted" to E = 0.02 Pa with a 5.6e8 %
// residual; forces of 1e308 ended in a library error (exit 1); hex floats
// were read.
TEST(TissueTest, CurvesOutsidePhysicalRangesAreRejected) {
  const std::string zero =
      WriteTemp("zero_curve.csv", "displacement,force\n0,0\n0,0\n0,0\n0,0\n");
  RTW_EXPECT_THROWS_MESSAGE(ReadForceCurve(zero), InputError,
                            "zero_curve\\.csv: the curve has no point with positive "
                            "displacement and force");
  const std::string huge =
      WriteTemp("huge_force.csv", "displacement,force\n0.001,1e308\n0.002,1e308\n");
  RTW_EXPECT_THROWS_MESSAGE(ReadForceCurve(huge), InputError,
                            "huge_force\\.csv: point 1: force 1e\\+308 N is beyond 100000 N");
  const std::string far =
      WriteTemp("far_curve.csv", "displacement,force\n0.001,1\n5,2\n");
  RTW_EXPECT_THROWS_MESSAGE(ReadForceCurve(far), InputError,
                            "point 2: displacement 5 m is beyond 1 m");
  const std::string hex = WriteTemp(
      "hex_phantom.csv", "Time (s),Compression (mm),Load (N)\n0,0,0\n0.1,0x1p-3,1\n");
  RTW_EXPECT_THROWS_MESSAGE(ReadForceCurve(hex), InputError,
                            "hex_phantom\\.csv:3:5: column 'Compression \\(mm\\)': expected a "
                            "number, got '0x1p-3'");
  RTW_EXPECT_THROWS_MESSAGE(ReadForceCurve("/dev/null"), InputError, "fewer than 2 points|no header");
}

// Rigs that cannot resolve the test or would take minutes (each ran a minute
// or more before): refused before any simulation, naming the option.
TEST(TissueTest, RefusesRigsItCannotResolveOrSimulateInBoundedWork) {
  ForceCurve c;
  c.name = "linear";
  c.height = 0.02;
  for (int k = 1; k <= 15; ++k) {
    c.displacement.push_back(0.0002 * k);  // to 3 mm
    c.force.push_back(0.3 * k);
  }
  const TissueFitOptions o;
  TissueRig pad;
  pad.test = TissueTest::kIndentation;
  pad.ramp_time = 0.3;  // the job's indentation ramp
  TissueRig r = pad;
  r.punch_size = 0.001;  // one node under a 10 mm cell
  RTW_EXPECT_THROWS_MESSAGE(FitTissue({c}, r, o), OptionError,
                            "^punch_size: 0.001 m is narrower than one cell of the pad \\(pad_size / cells = 0.01 m\\)");
  r = pad;
  r.pad_thickness = 0.001;  // the 2 mm fit range through a 1 mm pad
  RTW_EXPECT_THROWS_MESSAGE(FitTissue({c}, r, o), OptionError, "^max_depth: the fit range 2 mm .* 90% of the pad's");
  r = pad;
  r.pad_thickness = 0.003;  // the fit range fits, the 3 mm curve not
  TissueFitOptions shallow = o;
  shallow.max_depth = 0.001;
  RTW_EXPECT_THROWS_MESSAGE(FitTissue({c}, r, shallow), OptionError, "^pad_thickness: 0.003 m: the curve reaches 3 mm");
  r = pad;
  r.cells_xy = 16;
  r.cells_z = 5;
  RTW_EXPECT_THROWS_MESSAGE(FitTissue({c}, r, o), OptionError,
                            "^cells: 11979 vertices x 300 steps .* = 3.59e\\+06 vertex-steps per simulation, above the "
                            "limit 1e\\+06");
  // A 1 mm specimen of this curve is 38 MPa: a 0.12 ms timestep, 8,500 steps.
  TissueRig thin;
  thin.diameter = 0.001;
  RTW_EXPECT_THROWS_MESSAGE(FitTissue({c}, thin, o), OptionError, "^diameter: 125 vertices x 85[0-9][0-9] steps");
  EXPECT_EQ(RigVertices(pad), 13 * 13 * 5);
  EXPECT_DOUBLE_EQ(RigVertexSpacing(pad), 0.005);
  EXPECT_EQ(RigSteps(pad), 300);
}

TEST(TissueTest, ThighSkinLawHardensAndHasItsPole) {
  const ForceCurve law = ThighSkinLaw(0.030, 30);
  ASSERT_EQ(law.force.size(), 30u);
  for (std::size_t k = 1; k < law.force.size(); ++k) {
    // Secant stiffness f/x increases with depth (hardening).
    EXPECT_GT(law.force[k] / law.displacement[k], law.force[k - 1] / law.displacement[k - 1]);
  }
  RTW_EXPECT_THROWS_MESSAGE(ThighSkinLaw(0.039, 10), std::invalid_argument,
      "thigh-skin law: depth must be in \\(0, 38 mm\\) \\(the law has a pole at 38\\.4 mm\\), n >= 2");
}

}  // namespace
}  // namespace rtw::calibration
