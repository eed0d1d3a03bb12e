// System norms (rtw::control). Stable public interface (used by haptics).
#ifndef RTW_CONTROL_NORMS_H_
#define RTW_CONTROL_NORMS_H_

#include <limits>

#include "rtwin/control/state_space.h"

namespace rtw::control {

struct HinfOptions {
  // Relative accuracy of the result: stop when the bounds are within this.
  double tolerance = 1e-10;
  // An eigenvalue lambda of the Hamiltonian counts as imaginary when
  // |Re lambda| <= imaginary_tolerance * max(1, |lambda|).
  double imaginary_tolerance = 1e-7;
  int max_iterations = 60;
};

struct HinfResult {
  double norm = 0.0;            // sup_w sigma_max(G(jw)); +inf if unstable
  double peak_frequency = 0.0;  // rad/s where the sup is attained (inf: at w -> inf)
  int iterations = 0;
};

// The H-infinity norm of a continuous-time system by the Boyd-Balakrishnan /
// Bruinsma-Steinbuch level-set iteration: gamma = (1 + 2 tol) * lower bound;
// the imaginary eigenvalues of the Hamiltonian H(gamma) give the frequencies
// where sigma(G) = gamma; each candidate and the midpoints between them are
// checked with sigma(G(jw)) >= gamma, raising the lower bound; the iteration
// stops when no imaginary eigenvalue is left or the bound stalls. The lower
// bound starts at the sharpest resonances and is raised to the local peak by a
// golden-section search (O(n^2) per frequency) before each Hamiltonian
// eigenvalue problem (O(n^3)): most systems need one or two of those.
// Unstable A gives +inf. Throws for a discrete system.
HinfResult HinfNorm(const StateSpace& g, const HinfOptions& options = {});

// The H2 norm: sqrt(trace(C P C')), A P + P A' + B B' = 0 (continuous; +inf
// when D != 0 or A is unstable); sqrt(trace(C P C' + D D')),
// A P A' - P + B B' = 0 (discrete).
double H2Norm(const StateSpace& g);

}  // namespace rtw::control

#endif  // RTW_CONTROL_NORMS_H_
