// Balanced truncation by the square-root method (rtw::control). Stable
// public interface (the haptics issue reduces a ~500-state tissue mesh).
#ifndef RTW_CONTROL_BALANCED_TRUNCATION_H_
#define RTW_CONTROL_BALANCED_TRUNCATION_H_

#include <Eigen/Dense>

#include "control/state_space.h"

namespace rtw::control {

// Gramian factors L with W = L L'. They come from a symmetric eigen-
// decomposition W = V diag(l) V' with negative round-off eigenvalues set to
// zero, so numerically semidefinite gramians (where Cholesky fails, e.g. a
// 500-state mesh) still give factors.
struct GramianFactors {
  Eigen::MatrixXd lc;  // controllability gramian P = lc lc'
  Eigen::MatrixXd lo;  // observability gramian Q = lo lo'
};
GramianFactors ComputeGramianFactors(const StateSpace& g);

// Hankel singular values, descending: singular values of lo' lc.
Eigen::VectorXd HankelSingularValues(const StateSpace& g);

struct BalancedTruncationResult {
  StateSpace reduced;
  Eigen::VectorXd hankel_singular_values;  // all n, descending
  double error_bound = 0.0;                // 2 * sum of the discarded HSVs
};

// Reduces a stable continuous-time system to `order` states (clamped to the
// number of non-zero HSVs): with lo' lc = U S V', T_r = lc V_r S_r^-1/2,
// T_l = S_r^-1/2 U_r' lo', Ar = T_l A T_r, Br = T_l B, Cr = C T_r, Dr = D.
// ||G - Gr||inf <= error_bound. Throws std::invalid_argument for an unstable
// or discrete system or order < 0.
BalancedTruncationResult BalancedTruncation(const StateSpace& g, int order);

}  // namespace rtw::control

#endif  // RTW_CONTROL_BALANCED_TRUNCATION_H_
