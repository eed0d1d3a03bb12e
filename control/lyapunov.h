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

// Real Schur form A = U T U' (dgees); T quasi upper triangular.
void RealSchur(const Eigen::MatrixXd& a, Eigen::MatrixXd* t, Eigen::MatrixXd* u);

}  // namespace rtw::control

#endif  // RTW_CONTROL_LYAPUNOV_H_
