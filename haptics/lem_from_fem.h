// LEM element constants from the linear FEM element (thesis 5.5, 5.56-5.62):
// the square four-node element against the fully connected four-mass LEM
// element (Fig. 5.6) with symmetric constants k_edge (four edges) and k_diag
// (two diagonals), fitted in the Frobenius norm.
#ifndef RTW_HAPTICS_LEM_FROM_FEM_H_
#define RTW_HAPTICS_LEM_FROM_FEM_H_

#include <Eigen/Dense>

#include "rtwin/haptics/fem.h"

namespace rtw::haptics {

struct LemFit {
  double k_edge = 0, k_diag = 0;  // N/m per unit thickness (N/m^2)
  double rel_error_fro = 0;       // ||R - K||_F / ||R||_F
  double rel_error_2 = 0;         // ||R - K||_2 / ||R||_2 (induced 2-norm)
};

struct LemFromFem {
  double young = 0, poisson = 0;
  Plane plane = Plane::kStrain;
  double lambda = 0, mu = 0;  // the Lame constants in D (lambda* in plane stress)
  // Thesis fit: each off-diagonal node block on its own (5.59-5.62).
  LemFit block;
  // Closed form of the block fit: k_edge = lambda/3 + mu/2, k_diag = 5 lambda/12 + 3 mu/4.
  double k_edge_closed = 0, k_diag_closed = 0;
  // Least squares over the whole 8x8 matrix (diagonal blocks included).
  LemFit full;
  Eigen::Matrix<double, 8, 8> fem;  // R: FEM element stiffness, unit square, unit thickness
  // LEM element stiffness for unit (k_edge, k_diag): K = k_edge K_edge + k_diag K_diag.
  Eigen::Matrix<double, 8, 8> lem_edge, lem_diag;
  // Nonzero eigenvalues agree? Rigid-body modes: counts of |eig| < 1e-9 |eig|max.
  int fem_zero_modes = 0, lem_zero_modes = 0;
};

// Nodes (0,0), (1,0), (1,1), (0,1): for a square the element stiffness per
// unit thickness does not depend on its size. Throws std::invalid_argument
// on a bad material (see ValidateMaterial).
LemFromFem FitLemToFem(double young, double poisson, Plane plane);

// The LEM element stiffness matrix of a unit square with given constants.
Eigen::Matrix<double, 8, 8> LemSquareStiffness(double k_edge, double k_diag);

}  // namespace rtw::haptics

#endif  // RTW_HAPTICS_LEM_FROM_FEM_H_
