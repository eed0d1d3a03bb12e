// Balanced reduction of a linearised tissue model (thesis 6.3) through
// rtw::control (balanced truncation, H-infinity norm). Only the proper part
// (A, B, C, D) is reduced; the exact derivative feedthrough E is kept.
#ifndef RTW_HAPTICS_REDUCTION_H_
#define RTW_HAPTICS_REDUCTION_H_

#include <vector>

#include <Eigen/Dense>

#include "rtwin/haptics/linear_model.h"

namespace rtw::haptics {

struct Reduction {
  TissueLti reduced;
  std::vector<double> hsv;    // Hankel singular values of the full model, descending
  double hinf_full = 0;       // ||G||inf of the full proper part, N/m
  double hinf_error = 0;      // ||G - Gr||inf, N/m
  double error_bound = 0;     // 2 sum of the discarded HSVs
  // Reduced states from the full ones, z_r = projection z (order x n): the
  // left balancing projection S_r^-1/2 U_r' Lo' (signs of the singular vectors
  // are arbitrary; Fig. 6.6 shows magnitudes).
  Eigen::MatrixXd projection;
  // Full states from the reduced ones, z ~ shapes z_r (n x order): the right
  // projection Lc V_r S_r^-1/2; column r is the shape of reduced state r.
  Eigen::MatrixXd shapes;
  double wall_time_s = 0;     // balanced truncation alone
  double cpu_time_s = 0;      // the same in this thread's CPU time
  // True when the model had Rayleigh damping and was balanced in modal
  // coordinates (block-diagonal A, no Schur decomposition).
  bool modal = false;
};

// A model from LinearModelFromMatrices with Rayleigh damping (the slab's
// b = tau k at rest) is balanced in its modal coordinates; any other model
// through the real Schur form of A (rtw::control::BalancedTruncation).
// (allow_modal = false forces the latter). order > 0: that order. order == 0: the smallest order whose bound
// 2 sum(tail) <= rel_tol ||G||inf. Throws std::invalid_argument for an
// unstable model or order > states.
Reduction ReduceBalanced(const TissueLti& full, int order, double rel_tol, bool allow_modal = true);

// ||G_a - G_b||inf of the proper parts; +inf when E differs (the improper
// parts would not cancel) or a model is unstable.
double HinfError(const TissueLti& a, const TissueLti& b);

}  // namespace rtw::haptics

#endif  // RTW_HAPTICS_REDUCTION_H_
