// Linear time-invariant systems in state-space form (rtw::control).
//
// Conventions: continuous time dx/dt = A x + B u, y = C x + D u (sample time 0),
// or discrete time x[k+1] = A x[k] + B u[k] (sample time T > 0). Matrices are
// dense doubles; inputs are validated at this API boundary (std::invalid_argument).
// This header is a stable public interface (used by the haptics reduction).
#ifndef RTW_CONTROL_STATE_SPACE_H_
#define RTW_CONTROL_STATE_SPACE_H_

#include <complex>
#include <vector>

#include <Eigen/Dense>

namespace rtw::control {

struct StateSpace {
  Eigen::MatrixXd A, B, C, D;
  double sample_time = 0.0;  // 0: continuous; > 0: discrete, seconds

  StateSpace() = default;
  // Checks the dimensions (and finiteness); throws std::invalid_argument.
  StateSpace(Eigen::MatrixXd a, Eigen::MatrixXd b, Eigen::MatrixXd c, Eigen::MatrixXd d,
             double ts = 0.0);
  // A static gain (no states).
  static StateSpace Gain(const Eigen::MatrixXd& d, double ts = 0.0);

  int states() const { return static_cast<int>(A.rows()); }
  int inputs() const { return static_cast<int>(B.cols()); }
  int outputs() const { return static_cast<int>(C.rows()); }
  bool discrete() const { return sample_time > 0.0; }
};

// y = g2(g1(u)): the output of g1 drives g2.
StateSpace Series(const StateSpace& g1, const StateSpace& g2);
// y = g1(u) + g2(u).
StateSpace Parallel(const StateSpace& g1, const StateSpace& g2);
// y = g1(u) - g2(u).
StateSpace Difference(const StateSpace& g1, const StateSpace& g2);
// Closed loop of g with h in the feedback path: u_g = r + sign * h(y),
// y = g(u_g); sign = -1 is negative feedback. Throws when I - sign D_g D_h is
// singular (an algebraic loop without a solution).
StateSpace Feedback(const StateSpace& g, const StateSpace& h, int sign = -1);
// k * g (output scaling).
StateSpace Scale(const StateSpace& g, double k);

// Eigenvalues of A (LAPACK dgeev with balancing).
Eigen::VectorXcd Eigenvalues(const Eigen::MatrixXd& a);

// The finest split of a square A into consecutive diagonal blocks with exact
// zeros outside them (e.g. modal coordinates, or the block-diagonal A of
// Parallel / Difference): the start of each block, then A.rows(). O(n^2).
std::vector<int> DiagonalBlockStarts(const Eigen::MatrixXd& a);

// Eigenvalues of A block by block (DiagonalBlockStarts; dgeev per block),
// in block order: the spectrum of Eigenvalues(a), O(sum n_b^3).
Eigen::VectorXcd BlockEigenvalues(const Eigen::MatrixXd& a);
Eigen::VectorXcd Poles(const StateSpace& g);
// Continuous: all poles with Re < 0; discrete: all |pole| < 1.
bool IsStable(const StateSpace& g);

// G(s) at one complex point (dense solve, O(n^3)).
Eigen::MatrixXcd Evaluate(const StateSpace& g, std::complex<double> s);

// Frequency response on many points: A is reduced to upper Hessenberg form
// once (O(n^3)); each point then costs a Hessenberg solve, O(n^2) per input.
// A block-diagonal A (DiagonalBlockStarts) is reduced and solved block by
// block: O(sum n_b^3) once and O(sum n_b^2) per point (O(n) in modal
// coordinates).
class FrequencyResponse {
 public:
  explicit FrequencyResponse(const StateSpace& g);
  // G(s) at the complex point s.
  Eigen::MatrixXcd At(std::complex<double> s) const;
  // G(j w) for continuous systems, G(exp(j w T)) for discrete ones; w in rad/s.
  Eigen::MatrixXcd AtFrequency(double w) const;
  // The largest singular value of G(j w).
  double MaxSingularValue(double w) const;

 private:
  Eigen::MatrixXd h_, b_, c_, d_;
  double ts_;
  std::vector<int> blocks_;  // DiagonalBlockStarts of A when it has more than one block, else empty
};

}  // namespace rtw::control

#endif  // RTW_CONTROL_STATE_SPACE_H_
