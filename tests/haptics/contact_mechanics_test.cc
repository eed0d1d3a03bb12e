// The analytic references of the tissue checks: Hertz and the bonded elastic
// layer of Dimitriadis et al. (2002) against their published forms.
#include "rtwin/haptics/contact_mechanics.h"

#include <cmath>

#include <gtest/gtest.h>

namespace rtw::haptics {
namespace {

// Dimitriadis et al. (2002) print the bonded-layer correction for nu = 0.5 as
// 1 + 1.133 chi + 1.283 chi^2 + 0.769 chi^3 + 0.0975 chi^4; the general-nu
// formula must reproduce it, and Hertz as chi -> 0.
TEST(ContactMechanicsTest, BondedLayerMatchesThePublishedIncompressibleCoefficients) {
  const double E = 6e4, R = 0.005, h = 0.01;
  for (double depth : {1e-4, 5e-4, 1e-3, 2e-3, 4e-3}) {
    const double chi = std::sqrt(R * depth) / h;
    const double c = 1 + 1.133 * chi + 1.283 * chi * chi + 0.769 * chi * chi * chi +
                     0.0975 * chi * chi * chi * chi;
    EXPECT_NEAR(BondedLayerForce(E, 0.5, R, h, depth) / HertzForce(E, 0.5, R, depth), c, 2e-3 * c)
        << "depth " << depth;
  }
  EXPECT_NEAR(BondedLayerForce(E, 0.45, R, 100.0, 1e-3) / HertzForce(E, 0.45, R, 1e-3), 1.0, 1e-3);
  // Hertz: 4/3 E/(1 - nu^2) sqrt(R) d^1.5.
  EXPECT_NEAR(HertzForce(E, 0.45, R, 1e-3), 4.0 / 3 * E / (1 - 0.2025) * std::sqrt(R) * 1e-3 * std::sqrt(1e-3), 1e-12);
}

}  // namespace
}  // namespace rtw::haptics
