// Lyapunov equations by Bartels-Stewart through LAPACK (rtw::control).
#ifndef RTW_CONTROL_LYAPUNOV_H_
#define RTW_CONTROL_LYAPUNOV_H_

#include <Eigen/Dense>

namespace rtw::control {

// X with A X + X A' + Q = 0 (real Schur form by dgees, the triangular
// Sylvester equation by dtrsyl). Throws std::invalid_argument for bad shapes
// and std::runtime_error when A and -A' share an eigenvalue (no unique X).
Eigen::MatrixXd ContinuousLyapunov(const Eigen::MatrixXd& a, const Eigen::MatrixXd& q);

// X with A X A' - X + Q = 0 (complex Schur form by zgees, then the triangular
// Stein equation column by column). Throws when some lambda_i lambda_j = 1.
Eigen::MatrixXd DiscreteLyapunov(const Eigen::MatrixXd& a, const Eigen::MatrixXd& q);

// Real Schur form A = U T U' (dgees); T quasi upper triangular. `eig`
// (optional) receives the eigenvalues.
void RealSchur(const Eigen::MatrixXd& a, Eigen::MatrixXd* t, Eigen::MatrixXd* u,
               Eigen::VectorXcd* eig = nullptr);

// The standardised real Schur form of a 2x2 matrix, a = q t q' (dlanv2): t
// upper triangular for real eigenvalues, else t(0,0) = t(1,1) and
// t(0,1) t(1,0) < 0; q a rotation.
void RealSchur2x2(const Eigen::Matrix2d& a, Eigen::Matrix2d* t, Eigen::Matrix2d* q);

// X with op(T) X + X op(T)' + Q = 0 for T in real Schur form (as RealSchur
// gives it): op(T) = T when `transpose` is false, T' when true. LAPACK's
// blocked dtrsyl3 (level-3 BLAS); a block-diagonal T (modal coordinates)
// decouples into 2x2 equations, O(n^2). Throws std::runtime_error when T and
// -T' share an eigenvalue.
Eigen::MatrixXd SchurLyapunov(const Eigen::MatrixXd& t, const Eigen::MatrixXd& q, bool transpose);

}  // namespace rtw::control

#endif  // RTW_CONTROL_LYAPUNOV_H_
