// Lumped element models (thesis 5.2.3, eqs. 5.29-5.31): point masses at the
// nodes joined by linear springs (edges and diagonals) with dampers along the
// springs, in 1, 2 or 3 dimensions. Linearisation of 5.36-5.41. SI units:
// m, kg, N/m (springs), N s/m (dampers). A 2-D mesh is per its thickness:
// constants and masses of the slab, not per unit thickness.
#ifndef RTW_HAPTICS_LEM_H_
#define RTW_HAPTICS_LEM_H_

#include <vector>

#include <Eigen/Dense>

namespace rtw::haptics {

struct Spring {
  int i = 0, j = 0;   // node ids
  double k = 0.0;     // stiffness, N/m
  double b = 0.0;     // damper along the spring, N s/m
  double rest = 0.0;  // rest length L0, m
};

// The model: immutable during a simulation.
struct LemMesh {
  int dim = 2;
  Eigen::MatrixXd rest;       // dim x n rest positions, m
  Eigen::VectorXd mass;       // n, kg
  std::vector<Spring> springs;
  std::vector<bool> fixed;    // n: node held at its rest position
  int num_nodes() const { return static_cast<int>(rest.cols()); }
  int num_dofs() const { return dim * num_nodes(); }
  // Stacked rest positions (dim*n), node-major: [x0 y0 x1 y1 ...].
  Eigen::VectorXd RestVector() const;
};

// Internal forces (spring 5.31 + damper b (v_j - v_i).e e) on every node for
// stacked positions x and velocities v (dim*n each), N.
Eigen::VectorXd InternalForces(const LemMesh& mesh, const Eigen::VectorXd& x,
                               const Eigen::VectorXd& v);
// Tangent stiffness K(x) (dim*n square): dF = -K dx (5.37-5.42). At the rest
// configuration K is symmetric positive semi-definite.
Eigen::MatrixXd TangentStiffness(const LemMesh& mesh, const Eigen::VectorXd& x);
// Damping matrix C(x): dF = -C v.
Eigen::MatrixXd DampingMatrix(const LemMesh& mesh, const Eigen::VectorXd& x);

// Element constants of a lumped element building block (thesis Fig. 5.6):
// edge and diagonal springs and dampers. In 3-D the cube has 12 edges, 12
// face diagonals (k_diag) and 4 body diagonals (k_body).
struct LemElement {
  double k_edge = 0, k_diag = 0, k_body = 0;
  double b_edge = 0, b_diag = 0, b_body = 0;
};

// A regular grid of nx x ny square (cube) elements of side h, assembled
// element by element: a spring shared by two elements gets both elements'
// constants. Node (i, j[, l]) has id i + (nx+1) (j + (ny+1) l); x along i,
// y along j (y = 0 bottom, up), z along l. Lumped masses: density x volume
// share (thickness in 2-D). No node fixed.
LemMesh GridMesh2D(int nx, int ny, double h, double thickness, double density,
                   const LemElement& e);
LemMesh GridMesh3D(int nx, int ny, int nz, double h, double density, const LemElement& e);

// Nodes reachable from `start` through at most `hops` springs (hops >= 0).
std::vector<int> NodesWithinHops(const LemMesh& mesh, int start, int hops);
// Graph distance (springs) from every node to the nearest fixed node; -1 if
// none is reachable.
std::vector<int> HopsToFixed(const LemMesh& mesh);

}  // namespace rtw::haptics

#endif  // RTW_HAPTICS_LEM_H_
