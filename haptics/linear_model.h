// Linearisation of a lumped element mesh for haptics (thesis 6.2-6.3): the
// instrument holds some contact nodes at prescribed positions (inputs); the
// output is the force the tissue applies to the instrument, the internal force
// on the contact nodes (thesis footnote 1 of 6.2, no penalty contact).
//
// With dampers the position-to-force map is improper (high-frequency
// asymptote k + b s, thesis 6.4.1), so the model is
//   dz/dt = A z + B u,  y = C z + D u + E du/dt,
// where the states z are the displacements of the free nodes and their
// velocities shifted by M^-1 C_fi u, so no derivative of the input enters the
// state equation. (A, B, C, D) is the proper part; E = -C_ii is exact and is
// never reduced. Units: m in, N out, s.
#ifndef RTW_HAPTICS_LINEAR_MODEL_H_
#define RTW_HAPTICS_LINEAR_MODEL_H_

#include <complex>
#include <vector>

#include <Eigen/Dense>

#include "rtwin/haptics/fem.h"
#include "rtwin/haptics/lem.h"

namespace rtw::haptics {

struct TissueLti {
  Eigen::MatrixXd A, B, C, D, E;
  // The free node of each displacement state 0..nq-1 and its axis (the
  // velocity-like state nq + s belongs to the same node and axis).
  std::vector<int> state_node, state_axis;
  // Mass of each displacement state's node (kg; empty when not known): with
  // it a proportionally damped model is reduced in modal coordinates.
  Eigen::VectorXd mass;
  int states() const { return static_cast<int>(A.rows()); }
  int inputs() const { return static_cast<int>(B.cols()); }
  int outputs() const { return static_cast<int>(C.rows()); }
};

// Linearises `mesh` at positions x0 (velocities zero) with the nodes in
// `contact` held by the instrument (inputs: their displacements, node-major,
// dim each). Free nodes: neither fixed nor contact. Throws
// std::invalid_argument when a contact node is fixed or out of range.
TissueLti LinearizeLem(const LemMesh& mesh, const Eigen::VectorXd& x0,
                       const std::vector<int>& contact);

// The same from given matrices (dim*n square) and masses (n).
TissueLti LinearModelFromMatrices(int dim, const Eigen::MatrixXd& K, const Eigen::MatrixXd& C,
                                  const Eigen::VectorXd& mass, const std::vector<bool>& fixed,
                                  const std::vector<int>& contact);

// G(j w) = C (j w I - A)^-1 B + D + j w E for each w (rad/s), through
// rtw::control's Hessenberg frequency response.
std::vector<Eigen::MatrixXcd> FrequencyResponse(const TissueLti& g, const std::vector<double>& w);
// Same, by a direct solve of the second-order equations of the mesh (the
// independent check of the state-space form).
Eigen::MatrixXcd MeshFrequencyResponse(int dim, const Eigen::MatrixXd& K, const Eigen::MatrixXd& C,
                                       const Eigen::VectorXd& mass, const std::vector<bool>& fixed,
                                       const std::vector<int>& contact, double w);
// Static gain G(0) = D - C A^-1 B.
Eigen::MatrixXd DcGain(const TissueLti& g);

// Zero-order-hold discretisation at dt (exact for A, B); E by the backward
// difference of the input.
struct DiscreteTissueLti {
  Eigen::MatrixXd Ad, Bd, C, D, E;
  double dt = 0;
};
DiscreteTissueLti Discretize(const TissueLti& g, double dt);
// One step: returns y[n] from z[n] and u[n] (u_prev: u[n-1]); advances z.
Eigen::VectorXd StepDiscrete(const DiscreteTissueLti& g, const Eigen::VectorXd& u,
                             const Eigen::VectorXd& u_prev, Eigen::VectorXd* z);

// The tissue slab of thesis Fig. 6.4: an nx x ny element lumped element mesh
// (12 x 12 elements: 13 x 13 nodes, so that a top-middle node exists, the
// thesis' input node at (50, 0)), bottom, left and right edges fixed, the
// instrument on the top middle node. Element constants from the FEM element
// (LEM-from-FEM block fit, thesis 5.62), dampers b = damping_time_s * k.
struct SlabOptions {
  int nx = 12, ny = 12;
  double width_m = 0.1;  // square elements of side width / nx; height ny x side
  double thickness_m = 0.01;
  double young_pa = 20e3, poisson = 0.3;
  Plane plane = Plane::kStrain;
  double density = 1000.0;      // kg/m^3
  double damping_time_s = 2e-3; // b = tau k for every spring
};
void ValidateSlabOptions(const SlabOptions& o);  // throws std::invalid_argument "field: ..."
struct Slab {
  LemMesh mesh;
  int contact = 0;  // the instrument's node
  SlabOptions options;
};
Slab MakeSlab(const SlabOptions& o);

// The chain of thesis Fig. 6.12: instrument node 0, `masses` masses of m,
// links (k, b) between neighbours, the last link to a fixed wall (1-D mesh).
LemMesh Chain(int masses, double m, double k, double b);

}  // namespace rtw::haptics

#endif  // RTW_HAPTICS_LINEAR_MODEL_H_
