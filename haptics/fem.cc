#include "rtwin/haptics/fem.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "rtwin/src/base/errors.h"

namespace rtw::haptics {
namespace {

constexpr double kXi[4] = {-1, 1, 1, -1};
constexpr double kEta[4] = {-1, -1, 1, 1};

// B (3x8) and det J at (xi, eta).
double StrainDisplacement(const Eigen::Matrix<double, 2, 4>& X, double xi, double eta,
                          Eigen::Matrix<double, 3, 8>* B) {
  Eigen::Matrix<double, 2, 4> dN;  // d N_I / d(xi, eta)
  for (int a = 0; a < 4; ++a) {
    dN(0, a) = 0.25 * kXi[a] * (1 + kEta[a] * eta);
    dN(1, a) = 0.25 * kEta[a] * (1 + kXi[a] * xi);
  }
  const Eigen::Matrix2d J = dN * X.transpose();  // d(x,y)/d(xi,eta), row = natural
  const double det = J.determinant();
  if (!(det > 0)) throw std::domain_error("quad element inverted or degenerate (det J <= 0)");
  const Eigen::Matrix<double, 2, 4> dNx = J.inverse() * dN;
  B->setZero();
  for (int a = 0; a < 4; ++a) {
    (*B)(0, 2 * a) = dNx(0, a);
    (*B)(1, 2 * a + 1) = dNx(1, a);
    (*B)(2, 2 * a) = dNx(1, a);
    (*B)(2, 2 * a + 1) = dNx(0, a);
  }
  return det;
}

}  // namespace

Lame LameFromYoung(double young, double poisson) {
  return {young * poisson / ((1 + poisson) * (1 - 2 * poisson)), young / (2 * (1 + poisson))};
}

void ValidateMaterial(double young, double poisson, Plane plane) {
  if (!std::isfinite(young) || young <= 0) throw OptionError("young", "must be > 0 Pa");
  const bool ok = std::isfinite(poisson) && poisson > -1 &&
                  (plane == Plane::kStrain ? poisson < 0.5 : poisson <= 0.5);
  if (!ok) {
    throw OptionError("poisson", plane == Plane::kStrain ? "must be in (-1, 0.5) for plane strain"
                                                         : "must be in (-1, 0.5] for plane stress");
  }
}

Eigen::Matrix3d ElasticityMatrix(double young, double poisson, Plane plane) {
  ValidateMaterial(young, poisson, plane);
  double lambda, mu;
  if (plane == Plane::kStrain) {
    const Lame l = LameFromYoung(young, poisson);
    lambda = l.lambda;
    mu = l.mu;
  } else {  // lambda* = 2 lambda mu / (lambda + 2 mu) = E nu / (1 - nu^2)
    mu = young / (2 * (1 + poisson));
    lambda = young * poisson / (1 - poisson * poisson);
  }
  Eigen::Matrix3d D;
  D << lambda + 2 * mu, lambda, 0, lambda, lambda + 2 * mu, 0, 0, 0, mu;
  return D;
}

Eigen::Matrix<double, 8, 8> Quad4Stiffness(const Eigen::Matrix<double, 2, 4>& X,
                                           const Eigen::Matrix3d& D, double thickness) {
  Eigen::Matrix<double, 8, 8> K = Eigen::Matrix<double, 8, 8>::Zero();
  const double g = 1.0 / std::sqrt(3.0);
  Eigen::Matrix<double, 3, 8> B;
  for (double xi : {-g, g}) {
    for (double eta : {-g, g}) {
      const double det = StrainDisplacement(X, xi, eta, &B);
      K += thickness * det * B.transpose() * D * B;
    }
  }
  return K;
}

Eigen::Vector3d Quad4Strain(const Eigen::Matrix<double, 2, 4>& X,
                            const Eigen::Matrix<double, 8, 1>& u, double xi, double eta) {
  Eigen::Matrix<double, 3, 8> B;
  StrainDisplacement(X, xi, eta, &B);
  return B * u;
}

Eigen::MatrixXd AssembleStiffness(const FemMesh2D& mesh, const Eigen::Matrix3d& D, double thickness) {
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(mesh.num_dofs(), mesh.num_dofs());
  for (const auto& q : mesh.quads) {
    Eigen::Matrix<double, 2, 4> X;
    for (int a = 0; a < 4; ++a) X.col(a) = mesh.nodes.col(q[a]);
    const auto Ke = Quad4Stiffness(X, D, thickness);
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b < 4; ++b) K.block<2, 2>(2 * q[a], 2 * q[b]) += Ke.block<2, 2>(2 * a, 2 * b);
  }
  return K;
}

Eigen::VectorXd LumpedMasses(const FemMesh2D& mesh, double density, double thickness) {
  Eigen::VectorXd m = Eigen::VectorXd::Zero(mesh.nodes.cols());
  for (const auto& q : mesh.quads) {
    double area = 0;  // shoelace
    for (int a = 0; a < 4; ++a) {
      const auto p = mesh.nodes.col(q[a]), r = mesh.nodes.col(q[(a + 1) % 4]);
      area += 0.5 * (p.x() * r.y() - r.x() * p.y());
    }
    for (int a = 0; a < 4; ++a) m(q[a]) += 0.25 * density * thickness * area;
  }
  return m;
}

FemMesh2D GridFem2D(int nx, int ny, double h) {
  FemMesh2D m;
  m.nodes.resize(2, (nx + 1) * (ny + 1));
  auto id = [&](int i, int j) { return i + (nx + 1) * j; };
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) m.nodes.col(id(i, j)) << i * h, j * h;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) m.quads.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
  return m;
}

Eigen::VectorXd SolveWithPrescribed(const Eigen::MatrixXd& K, const Eigen::VectorXd& f,
                                    const std::vector<int>& prescribed, const Eigen::VectorXd& values) {
  const int n = static_cast<int>(K.rows());
  std::vector<int> is_p(n, -1);
  for (size_t a = 0; a < prescribed.size(); ++a) is_p[prescribed[a]] = static_cast<int>(a);
  std::vector<int> free;
  for (int i = 0; i < n; ++i)
    if (is_p[i] < 0) free.push_back(i);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(n);
  for (size_t a = 0; a < prescribed.size(); ++a) u(prescribed[a]) = values(a);
  const int nf = static_cast<int>(free.size());
  Eigen::MatrixXd Kff(nf, nf);
  Eigen::VectorXd rhs(nf);
  for (int a = 0; a < nf; ++a) {
    rhs(a) = f(free[a]);
    for (int c = 0; c < n; ++c) {
      if (is_p[c] >= 0) rhs(a) -= K(free[a], c) * u(c);
    }
    for (int b = 0; b < nf; ++b) Kff(a, b) = K(free[a], free[b]);
  }
  const Eigen::VectorXd uf = Kff.ldlt().solve(rhs);
  for (int a = 0; a < nf; ++a) u(free[a]) = uf(a);
  return u;
}

namespace {

constexpr double kHx[8] = {-1, 1, 1, -1, -1, 1, 1, -1};
constexpr double kHy[8] = {-1, -1, 1, 1, -1, -1, 1, 1};
constexpr double kHz[8] = {-1, -1, -1, -1, 1, 1, 1, 1};

double HexStrainDisplacement(const Eigen::Matrix<double, 3, 8>& X, double xi, double eta, double zeta,
                             Eigen::Matrix<double, 6, 24>* B) {
  Eigen::Matrix<double, 3, 8> dN;
  for (int a = 0; a < 8; ++a) {
    dN(0, a) = 0.125 * kHx[a] * (1 + kHy[a] * eta) * (1 + kHz[a] * zeta);
    dN(1, a) = 0.125 * kHy[a] * (1 + kHx[a] * xi) * (1 + kHz[a] * zeta);
    dN(2, a) = 0.125 * kHz[a] * (1 + kHx[a] * xi) * (1 + kHy[a] * eta);
  }
  const Eigen::Matrix3d J = dN * X.transpose();
  const double det = J.determinant();
  if (!(det > 0)) throw std::domain_error("hex element inverted or degenerate (det J <= 0)");
  const Eigen::Matrix<double, 3, 8> d = J.inverse() * dN;
  B->setZero();
  for (int a = 0; a < 8; ++a) {
    const int c = 3 * a;
    (*B)(0, c) = d(0, a);
    (*B)(1, c + 1) = d(1, a);
    (*B)(2, c + 2) = d(2, a);
    (*B)(3, c) = d(1, a);
    (*B)(3, c + 1) = d(0, a);
    (*B)(4, c + 1) = d(2, a);
    (*B)(4, c + 2) = d(1, a);
    (*B)(5, c) = d(2, a);
    (*B)(5, c + 2) = d(0, a);
  }
  return det;
}

}  // namespace

Eigen::Matrix<double, 6, 6> ElasticityMatrix3D(double young, double poisson) {
  if (!std::isfinite(young) || young <= 0) throw std::invalid_argument("young: must be > 0 Pa");
  if (!std::isfinite(poisson) || poisson <= -1 || poisson >= 0.5) {
    throw std::invalid_argument("poisson: must be in (-1, 0.5) in 3-D");
  }
  const Lame l = LameFromYoung(young, poisson);
  Eigen::Matrix<double, 6, 6> D = Eigen::Matrix<double, 6, 6>::Zero();
  D.topLeftCorner<3, 3>().setConstant(l.lambda);
  for (int i = 0; i < 3; ++i) D(i, i) += 2 * l.mu;
  for (int i = 3; i < 6; ++i) D(i, i) = l.mu;
  return D;
}

Eigen::Matrix<double, 24, 24> Hex8Stiffness(const Eigen::Matrix<double, 3, 8>& X,
                                            const Eigen::Matrix<double, 6, 6>& D) {
  Eigen::Matrix<double, 24, 24> K = Eigen::Matrix<double, 24, 24>::Zero();
  const double g = 1.0 / std::sqrt(3.0);
  Eigen::Matrix<double, 6, 24> B;
  for (double xi : {-g, g})
    for (double eta : {-g, g})
      for (double zeta : {-g, g}) {
        const double det = HexStrainDisplacement(X, xi, eta, zeta, &B);
        K += det * B.transpose() * D * B;
      }
  return K;
}

Eigen::Matrix<double, 6, 1> Hex8Strain(const Eigen::Matrix<double, 3, 8>& X,
                                       const Eigen::Matrix<double, 24, 1>& u, double xi, double eta,
                                       double zeta) {
  Eigen::Matrix<double, 6, 24> B;
  HexStrainDisplacement(X, xi, eta, zeta, &B);
  return B * u;
}

Eigen::MatrixXd AssembleStiffness3D(const FemMesh3D& mesh, const Eigen::Matrix<double, 6, 6>& D) {
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(mesh.num_dofs(), mesh.num_dofs());
  for (const auto& h : mesh.hexes) {
    Eigen::Matrix<double, 3, 8> X;
    for (int a = 0; a < 8; ++a) X.col(a) = mesh.nodes.col(h[a]);
    const auto Ke = Hex8Stiffness(X, D);
    for (int a = 0; a < 8; ++a)
      for (int b = 0; b < 8; ++b) K.block<3, 3>(3 * h[a], 3 * h[b]) += Ke.block<3, 3>(3 * a, 3 * b);
  }
  return K;
}

FemMesh3D GridFem3D(int nx, int ny, int nz, double h) {
  FemMesh3D m;
  m.nodes.resize(3, (nx + 1) * (ny + 1) * (nz + 1));
  auto id = [&](int i, int j, int l) { return i + (nx + 1) * (j + (ny + 1) * l); };
  for (int l = 0; l <= nz; ++l)
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) m.nodes.col(id(i, j, l)) << i * h, j * h, l * h;
  for (int l = 0; l < nz; ++l)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        m.hexes.push_back({id(i, j, l), id(i + 1, j, l), id(i + 1, j + 1, l), id(i, j + 1, l),
                           id(i, j, l + 1), id(i + 1, j, l + 1), id(i + 1, j + 1, l + 1), id(i, j + 1, l + 1)});
  return m;
}

}  // namespace rtw::haptics
