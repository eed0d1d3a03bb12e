// System norms (rtw::control). Stable public interface (used by haptics).
#ifndef RTW_CONTROL_NORMS_H_
#define RTW_CONTROL_NORMS_H_

#include <cstdint>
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
  // SISO systems whose A is block diagonal (modal coordinates, or a
  // difference of such systems) are certified by a frequency-interval bound
  // instead of Hamiltonian eigenvalue problems; false: always the Hamiltonian.
  bool structured = true;
};

struct HinfResult {
  double norm = 0.0;            // sup_w sigma_max(G(jw)); +inf if unstable
  double peak_frequency = 0.0;  // rad/s where the sup is attained (inf: at w -> inf)
  int iterations = 0;            // Hamiltonian eigenvalue problems solved
  std::int64_t intervals = 0;    // frequency intervals bounded (structured path)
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
//
// Structured path (options.structured; at least 32 states and at most 16
// input-output pairs; A with at least two diagonal blocks of at most 64
// states, each diagonalisable with an eigenvector condition number below
// 1e6): with the poles p_i and
// rank-one residues r_i of the blocks, on a frequency interval of
// half-width h about w_c,
//   sigma(G(jw)) <= max(sigma(G_c + j h G'_c), sigma(G_c - j h G'_c))
//                   + h^2 / 2 sigma(G''_c) + h^3 sum ||r_i|| / d_i^4
// (Taylor's expansion with its cubic remainder; d_i the distance of p_i to
// the interval on the imaginary axis; G'_c and G''_c summed with their
// signs, so a small difference of large systems keeps a small bound), and
// beyond W = max |p_i| + sum ||r_i|| / ((1 + 2 tol) lb - sigma(D)) the tail
// is below the bound. Intervals of [0, W], first cut at the poles'
// frequencies, are halved until each is below (1 + 2 tol) lb (plus the
// round-off of the residue sum), lb rising with the centres evaluated: the
// guarantee of the level-set iteration's last step, at O(n) per interval
// instead of O((2n)^3). Any other system, or a search past 2 x 10^5
// intervals, takes the Hamiltonian path.
HinfResult HinfNorm(const StateSpace& g, const HinfOptions& options = {});

// The H2 norm: sqrt(trace(C P C')), A P + P A' + B B' = 0 (continuous; +inf
// when D != 0 or A is unstable); sqrt(trace(C P C' + D D')),
// A P A' - P + B B' = 0 (discrete).
double H2Norm(const StateSpace& g);

}  // namespace rtw::control

#endif  // RTW_CONTROL_NORMS_H_
