// Balanced truncation by the square-root method (rtw::control). Stable
// public interface (the haptics issue reduces a ~500-state tissue mesh).
#ifndef RTW_CONTROL_BALANCED_TRUNCATION_H_
#define RTW_CONTROL_BALANCED_TRUNCATION_H_

#include <functional>

#include <Eigen/Dense>

#include "rtwin/control/state_space.h"

namespace rtw::control {

// Gramian factors L with W = L L' (n x rank). Both gramians come from one
// real Schur form A = U T U' (dgees): the Lyapunov equations in Schur
// coordinates by the blocked Bartels-Stewart solver dtrsyl3, then a
// Cholesky factorisation with complete pivoting (dpstrf), which stops at the
// numerical rank, so semidefinite gramians (where plain Cholesky fails, e.g.
// a 500-state mesh) still give factors.
struct GramianFactors {
  Eigen::MatrixXd lc;  // controllability gramian P = lc lc'
  Eigen::MatrixXd lo;  // observability gramian Q = lo lo'
};
GramianFactors ComputeGramianFactors(const StateSpace& g);

// Hankel singular values, descending (all n; zeros beyond the numerical rank
// of the gramians): singular values of lo' lc.
Eigen::VectorXd HankelSingularValues(const StateSpace& g);

struct BalancedTruncationResult {
  StateSpace reduced;
  Eigen::VectorXd hankel_singular_values;  // all n, descending
  double error_bound = 0.0;                // 2 * sum of the discarded HSVs
  // The projections: reduced states z_r = left z (order x n), full states
  // z ~ right z_r (n x order); left * right = I.
  Eigen::MatrixXd left, right;
};

// Reduces a stable continuous-time system to `order` states (clamped to the
// number of non-zero HSVs): with lo' lc = U S V', T_r = lc V_r S_r^-1/2,
// T_l = S_r^-1/2 U_r' lo', Ar = T_l A T_r, Br = T_l B, Cr = C T_r, Dr = D.
// ||G - Gr||inf <= error_bound. Throws std::invalid_argument for an unstable
// or discrete system or order < 0.
BalancedTruncationResult BalancedTruncation(const StateSpace& g, int order);

// The same with the order chosen from the HSVs (all n, descending) by
// `choose_order`; the gramians are computed once.
BalancedTruncationResult BalancedTruncation(const StateSpace& g,
                                            const std::function<int(const Eigen::VectorXd&)>& choose_order);

// The same for a system whose A is already in real Schur form (quasi upper
// triangular; every 2x2 diagonal block in LAPACK's standard form, as dgees or
// dlanv2 give it), e.g. the modal coordinates of a damped mechanical system:
// no Schur decomposition, and a block-diagonal A makes the gramians O(n^2).
// Throws std::invalid_argument when A is not quasi triangular or unstable.
BalancedTruncationResult BalancedTruncationSchur(const StateSpace& g,
                                                 const std::function<int(const Eigen::VectorXd&)>& choose_order);

}  // namespace rtw::control

#endif  // RTW_CONTROL_BALANCED_TRUNCATION_H_
