// Discretisation, the discrete algebraic Riccati equation and the steady
// Kalman filter (rtw::control).
#ifndef RTW_CONTROL_DISCRETE_H_
#define RTW_CONTROL_DISCRETE_H_

#include <Eigen/Dense>

#include "rtwin/control/state_space.h"

namespace rtw::control {

// Zero-order hold: A_d = e^{A T}, B_d = int_0^T e^{A t} dt B (one matrix
// exponential of [[A, B], [0, 0]] T); C, D unchanged. Throws for T <= 0.
StateSpace DiscretizeZoh(const StateSpace& g, double t);

// The bilinear (Tustin) transform s = a (z - 1) / (z + 1), a = 2 / T, in its
// power-symmetric form (Al-Saggaf and Franklin 1987): with M = (I + A_d)^-1,
//   A = a M (A_d - I),  B = sqrt(2a) M B_d,  C = sqrt(2a) C_d M,  D = D_d - C_d M B_d,
// and back with N = (aI - A)^-1,
//   A_d = (aI + A) N,  B_d = sqrt(2a) N B,  C_d = sqrt(2a) C N,  D_d = D + C N B.
// G(s) = G_d(z) on the unit circle (w = a tan(theta / 2)), stability is kept,
// and the two systems have the same gramians, so the same Hankel singular
// values: balanced truncation of the continuous image, transformed back, is
// the balanced truncation of the discrete system, with the same error bound.
// Throws std::invalid_argument for a continuous input (ToContinuous) or a
// discrete one (ToDiscrete), T <= 0, or -1 (a) an eigenvalue of A_d (A).
StateSpace BilinearToContinuous(const StateSpace& discrete);
StateSpace BilinearToDiscrete(const StateSpace& continuous, double t);

// Van Loan (1978): the covariance of the sampled process noise,
// Q_d = int_0^T e^{A t} G Qc G' e^{A' t} dt, from the exponential of
// [[-A, G Qc G'], [0, A']] T = [[., F12], [0, F22]]: A_d = F22', Q_d = A_d F12.
struct VanLoanResult {
  Eigen::MatrixXd ad, qd;
};
VanLoanResult VanLoanDiscretize(const Eigen::MatrixXd& a, const Eigen::MatrixXd& g,
                                const Eigen::MatrixXd& qc, double t);

struct DareOptions {
  double tolerance = 1e-13;  // relative change of the iterate
  int max_iterations = 100;
};

// X = A' X A - A' X B (R + B' X B)^-1 B' X A + Q (the control form) by the
// structure-preserving doubling algorithm (quadratic convergence). Needs
// (A, B) stabilisable, (A, Q) detectable, R > 0. Throws std::invalid_argument
// for bad shapes, std::runtime_error when the iteration does not converge.
Eigen::MatrixXd SolveDare(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b,
                          const Eigen::MatrixXd& q, const Eigen::MatrixXd& r,
                          const DareOptions& options = {});

// Steady Kalman filter of x[k+1] = A x[k] + w[k], y[k] = C x[k] + v[k],
// w ~ (0, Q), v ~ (0, R), in the convention of Lewis (thesis 4.30-4.33):
//   P  = A (P - P C'(C P C' + R)^-1 C P) A' + Q   a-priori error covariance
//   K  = P C' (C P C' + R)^-1                       gain (measurement update)
//   P+ = P - K C P                                  a-posteriori covariance
// The estimate is x+[k] = x-[k] + K (y[k] - C x-[k]), x-[k+1] = A x+[k].
struct KalmanResult {
  Eigen::MatrixXd p_prior, p_post, gain;
};
KalmanResult SteadyKalman(const Eigen::MatrixXd& a, const Eigen::MatrixXd& c,
                          const Eigen::MatrixXd& q, const Eigen::MatrixXd& r);

}  // namespace rtw::control

#endif  // RTW_CONTROL_DISCRETE_H_
