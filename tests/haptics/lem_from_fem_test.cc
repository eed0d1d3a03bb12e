#include "rtwin/haptics/lem_from_fem.h"

#include <stdexcept>

#include <gtest/gtest.h>

#include "tests/test_support.h"

namespace rtw::haptics {
namespace {

TEST(LemFromFem, BlockFitIsTheThesisClosedForm) {
  for (Plane plane : {Plane::kStrain, Plane::kStress}) {
    for (double nu : {0.0, 0.25, 0.45}) {
      const LemFromFem r = FitLemToFem(15e3, nu, plane);
      EXPECT_NEAR(r.block.k_edge, r.k_edge_closed, 1e-10 * r.k_edge_closed);
      EXPECT_NEAR(r.block.k_diag, r.k_diag_closed, 1e-10 * r.k_diag_closed);
      EXPECT_EQ(r.fem_zero_modes, 3);
      EXPECT_EQ(r.lem_zero_modes, 3);
      // The LEM cannot represent the element exactly (thesis 5.5) ...
      EXPECT_GT(r.block.rel_error_fro, 0.05);
      EXPECT_LT(r.block.rel_error_fro, 1.0);
      // ... and the whole-matrix fit is at least as close in Frobenius norm.
      EXPECT_LE(r.full.rel_error_fro, r.block.rel_error_fro + 1e-12);
    }
  }
}

TEST(LemFromFem, LameConstantsOfThePlanes) {
  const double E = 10e3, nu = 0.3;
  const LemFromFem strain = FitLemToFem(E, nu, Plane::kStrain);
  const LemFromFem stress = FitLemToFem(E, nu, Plane::kStress);
  EXPECT_NEAR(strain.lambda, E * nu / ((1 + nu) * (1 - 2 * nu)), 1e-9);
  EXPECT_NEAR(strain.mu, E / (2 * (1 + nu)), 1e-9);
  EXPECT_NEAR(stress.lambda, 2 * strain.lambda * strain.mu / (strain.lambda + 2 * strain.mu), 1e-9);
  EXPECT_LT(stress.block.k_edge, strain.block.k_edge);
}

TEST(LemFromFem, ElementStiffnessScalesWithModulus) {
  const LemFromFem a = FitLemToFem(1e3, 0.3, Plane::kStrain), b = FitLemToFem(2e3, 0.3, Plane::kStrain);
  EXPECT_NEAR(b.block.k_edge, 2 * a.block.k_edge, 1e-12);
  EXPECT_NEAR(b.block.rel_error_2, a.block.rel_error_2, 1e-12);
}

TEST(LemFromFem, RejectsBadInput) {
  RTW_EXPECT_THROWS_MESSAGE(FitLemToFem(0, 0.3, Plane::kStrain), std::invalid_argument,
      "young: must be > 0 Pa");
  RTW_EXPECT_THROWS_MESSAGE(FitLemToFem(1e3, 0.5, Plane::kStrain), std::invalid_argument,
      "poisson: must be in \\(-1, 0\\.5\\) for plane strain");
}

}  // namespace
}  // namespace rtw::haptics
