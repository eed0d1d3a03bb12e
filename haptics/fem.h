// Linear finite elements in 2-D (thesis 5.2.2, 5.43-5.54): four-node bilinear
// isoparametric quadrilaterals, 2x2 Gauss quadrature, isotropic plane strain
// or plane stress. SI units: Pa, m; stiffness per the given thickness (N/m).
#ifndef RTW_HAPTICS_FEM_H_
#define RTW_HAPTICS_FEM_H_

#include <array>
#include <vector>

#include <Eigen/Dense>

namespace rtw::haptics {

enum class Plane { kStrain, kStress };

// Lame constants from Young's modulus and Poisson's ratio (3-D values).
struct Lame {
  double lambda = 0, mu = 0;
};
Lame LameFromYoung(double young, double poisson);
// Throws std::invalid_argument ("young: ...", "poisson: ...") when E <= 0 or
// nu is outside (-1, 0.5) (plane strain) / (-1, 0.5] (plane stress), or NaN.
void ValidateMaterial(double young, double poisson, Plane plane);

// D: stress = D strain, strain = [e_xx, e_yy, gamma_xy] (5.54). Plane stress
// uses the reduced lambda* = 2 lambda mu / (lambda + 2 mu).
Eigen::Matrix3d ElasticityMatrix(double young, double poisson, Plane plane);

// Element stiffness (8x8, dofs [u1 v1 u2 v2 u3 v3 u4 v4]) of the quad with
// nodes X (2x4, counter-clockwise), per `thickness` (5.44-5.48).
Eigen::Matrix<double, 8, 8> Quad4Stiffness(const Eigen::Matrix<double, 2, 4>& X,
                                           const Eigen::Matrix3d& D, double thickness);
// Strain at the natural coordinates (xi, eta) for nodal displacements u (8).
Eigen::Vector3d Quad4Strain(const Eigen::Matrix<double, 2, 4>& X,
                            const Eigen::Matrix<double, 8, 1>& u, double xi, double eta);

struct FemMesh2D {
  Eigen::MatrixXd nodes;                  // 2 x n, m
  std::vector<std::array<int, 4>> quads;  // counter-clockwise node ids
  int num_dofs() const { return 2 * static_cast<int>(nodes.cols()); }
};
// Assembled stiffness (2n x 2n). Throws if an element is inverted.
Eigen::MatrixXd AssembleStiffness(const FemMesh2D& mesh, const Eigen::Matrix3d& D,
                                  double thickness);
// Lumped (nodal quadrature) masses, n: density x thickness x quarter areas.
Eigen::VectorXd LumpedMasses(const FemMesh2D& mesh, double density, double thickness);
// A regular nx x ny grid of h x h squares; node i + (nx+1) j at (i h, j h).
FemMesh2D GridFem2D(int nx, int ny, double h);

// Solves K u = f with the dofs in `prescribed` held at `values`; returns u.
Eigen::VectorXd SolveWithPrescribed(const Eigen::MatrixXd& K, const Eigen::VectorXd& f,
                                    const std::vector<int>& prescribed,
                                    const Eigen::VectorXd& values);

// 3-D: isotropic D (6x6), strain = [e_xx, e_yy, e_zz, g_xy, g_yz, g_zx].
Eigen::Matrix<double, 6, 6> ElasticityMatrix3D(double young, double poisson);
// Eight-node trilinear hexahedron, 2x2x2 Gauss. Nodes X (3x8): bottom face
// counter-clockwise seen from +z, then the top face in the same order.
// Throws std::domain_error for an inverted element.
Eigen::Matrix<double, 24, 24> Hex8Stiffness(const Eigen::Matrix<double, 3, 8>& X,
                                            const Eigen::Matrix<double, 6, 6>& D);
Eigen::Matrix<double, 6, 1> Hex8Strain(const Eigen::Matrix<double, 3, 8>& X,
                                       const Eigen::Matrix<double, 24, 1>& u, double xi, double eta,
                                       double zeta);
struct FemMesh3D {
  Eigen::MatrixXd nodes;                  // 3 x n, m
  std::vector<std::array<int, 8>> hexes;  // node ids in Hex8 order
  int num_dofs() const { return 3 * static_cast<int>(nodes.cols()); }
};
Eigen::MatrixXd AssembleStiffness3D(const FemMesh3D& mesh, const Eigen::Matrix<double, 6, 6>& D);
// A regular nx x ny x nz grid of cubes of side h; node i + (nx+1)(j + (ny+1) l).
FemMesh3D GridFem3D(int nx, int ny, int nz, double h);

}  // namespace rtw::haptics

#endif  // RTW_HAPTICS_FEM_H_
