#include "rtwin/haptics/contact_mechanics.h"

#include <cmath>
#include <numbers>

namespace rtw::haptics {

double HertzForce(double E, double nu, double R, double depth) {
  if (depth <= 0) return 0;
  return 4.0 / 3.0 * E / (1 - nu * nu) * std::sqrt(R) * std::pow(depth, 1.5);
}

double BondedLayerForce(double E, double nu, double R, double h, double depth) {
  if (depth <= 0) return 0;
  constexpr double pi = std::numbers::pi;
  const double a0 = -(1.2876 - 1.4678 * nu + 1.3442 * nu * nu) / (1 - nu);
  const double b0 = (0.6387 - 1.0277 * nu + 1.5164 * nu * nu) / (1 - nu);
  const double chi = std::sqrt(R * depth) / h;
  const double c = 1 - 2 * a0 / pi * chi + 4 * a0 * a0 / (pi * pi) * chi * chi -
                   8 / (pi * pi * pi) * (a0 * a0 * a0 + 4 * pi * pi * b0 / 15) * chi * chi * chi +
                   -16 * a0 / (pi * pi * pi * pi) * (a0 * a0 * a0 + 3 * pi * pi * b0 / 5) *
                       chi * chi * chi * chi;
  return HertzForce(E, nu, R, depth) * c;
}

}  // namespace rtw::haptics
