#include "rtwin/haptics/fem.h"

#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "tests/test_support.h"

namespace rtw::haptics {
namespace {

// 2x2 patch with a distorted interior node and distorted outer midsides.
FemMesh2D Patch() {
  FemMesh2D m = GridFem2D(2, 2, 1.0);
  m.nodes.col(4) << 1.13, 0.91;
  m.nodes.col(1) << 0.87, 0.0;
  m.nodes.col(5) << 2.0, 1.2;
  return m;
}

class PatchTest : public ::testing::TestWithParam<Plane> {};

TEST_P(PatchTest, LinearFieldIsExactAndStressConstant) {
  const FemMesh2D m = Patch();
  const Eigen::Matrix3d D = ElasticityMatrix(1e4, 0.3, GetParam());
  const Eigen::MatrixXd K = AssembleStiffness(m, D, 0.01);
  // u = a + G p with an arbitrary constant strain and rotation.
  Eigen::Matrix2d G;
  G << 1e-3, 4e-4, -2e-4, -5e-4;
  const Eigen::Vector2d a(3e-4, -1e-4);
  std::vector<int> prescribed;
  Eigen::VectorXd values(16), exact(18);
  int c = 0;
  for (int i = 0; i < 9; ++i) {
    exact.segment<2>(2 * i) = a + G * m.nodes.col(i);
    if (i == 4) continue;  // the interior node is free
    for (int d = 0; d < 2; ++d) {
      prescribed.push_back(2 * i + d);
      values(c++) = exact(2 * i + d);
    }
  }
  const Eigen::VectorXd u = SolveWithPrescribed(K, Eigen::VectorXd::Zero(18), prescribed, values);
  EXPECT_LT((u - exact).cwiseAbs().maxCoeff(), 1e-14);
  const Eigen::Vector3d strain(G(0, 0), G(1, 1), G(0, 1) + G(1, 0));
  for (const auto& q : m.quads) {
    Eigen::Matrix<double, 2, 4> X;
    Eigen::Matrix<double, 8, 1> ue;
    for (int n = 0; n < 4; ++n) {
      X.col(n) = m.nodes.col(q[n]);
      ue.segment<2>(2 * n) = u.segment<2>(2 * q[n]);
    }
    for (double xi : {-0.7, 0.0, 0.5})
      for (double eta : {-0.3, 0.8}) EXPECT_LT((Quad4Strain(X, ue, xi, eta) - strain).norm(), 1e-12);
  }
  // Interior equilibrium: no force on the free node.
  EXPECT_LT((K * exact).segment<2>(8).norm(), 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Planes, PatchTest, ::testing::Values(Plane::kStrain, Plane::kStress));

TEST(Quad4, RigidBodyModesHaveZeroEnergy) {
  Eigen::Matrix<double, 2, 4> X;
  X << 0, 1.2, 1.0, -0.1, 0, 0.1, 0.9, 1.1;
  const auto K = Quad4Stiffness(X, ElasticityMatrix(1e4, 0.3, Plane::kStrain), 1.0);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 8, 8>> es(K);
  const double top = es.eigenvalues().maxCoeff();
  int zero = 0;
  for (int i = 0; i < 8; ++i) zero += std::abs(es.eigenvalues()(i)) < 1e-10 * top;
  EXPECT_EQ(zero, 3);
  Eigen::Matrix<double, 8, 1> rot;
  for (int n = 0; n < 4; ++n) rot.segment<2>(2 * n) << -X(1, n), X(0, n);
  EXPECT_LT((K * rot).norm(), 1e-10 * top);
}

TEST(Quad4, InvertedElementThrows) {
  Eigen::Matrix<double, 2, 4> X;
  X << 0, 0, 1, 1, 0, 1, 1, 0;  // clockwise
  RTW_EXPECT_THROWS_MESSAGE(Quad4Stiffness(X, ElasticityMatrix(1e4, 0.3, Plane::kStrain), 1.0), std::domain_error,
      "quad element inverted or degenerate \\(det J <= 0\\)");
}

// Uniaxial tension of a free strip: lateral contraction nu (plane stress) or
// nu / (1 - nu) (plane strain), Young's modulus E or E / (1 - nu^2).
TEST(Fem, UniaxialTensionMatchesElasticity) {
  const double E = 2e4, nu = 0.3, strain = 1e-3;
  for (Plane plane : {Plane::kStress, Plane::kStrain}) {
    const FemMesh2D m = GridFem2D(4, 2, 0.01);
    const Eigen::MatrixXd K = AssembleStiffness(m, ElasticityMatrix(E, nu, plane), 1.0);
    std::vector<int> pre;
    std::vector<double> val;
    for (int j = 0; j <= 2; ++j) {
      pre.push_back(2 * (0 + 5 * j));
      val.push_back(0);
      pre.push_back(2 * (4 + 5 * j));
      val.push_back(strain * 0.04);
    }
    pre.push_back(1);  // node 0 held vertically
    val.push_back(0);
    const Eigen::VectorXd u = SolveWithPrescribed(K, Eigen::VectorXd::Zero(30), pre,
                                                  Eigen::Map<Eigen::VectorXd>(val.data(), val.size()));
    const double lateral = (u(2 * 12 + 1) - u(2 * 2 + 1)) / 0.02;  // mid column, top minus bottom
    const double expect = plane == Plane::kStress ? nu : nu / (1 - nu);
    EXPECT_NEAR(-lateral / strain, expect, 1e-9);
    const Eigen::VectorXd f = K * u;
    double pull = 0;
    for (int j = 0; j <= 2; ++j) pull += f(2 * (4 + 5 * j));
    const double modulus = plane == Plane::kStress ? E : E / (1 - nu * nu);
    EXPECT_NEAR(pull / (0.02 * strain), modulus, 1e-6 * modulus);
  }
}

TEST(Fem, LumpedMassesSumToTheMass) {
  const FemMesh2D m = Patch();
  // Boundary nodes moved along their edges: the area stays 2 x 2.
  EXPECT_NEAR(LumpedMasses(m, 1000, 0.01).sum(), 1000 * 0.01 * 4.0, 1e-9);
}

TEST(Fem, RejectsBadMaterial) {
  RTW_EXPECT_THROWS_MESSAGE(ElasticityMatrix(1e4, 0.5, Plane::kStrain), std::invalid_argument, "poisson");
  EXPECT_NO_THROW(ElasticityMatrix(1e4, 0.5, Plane::kStress));
  RTW_EXPECT_THROWS_MESSAGE(ElasticityMatrix(-1, 0.3, Plane::kStress), std::invalid_argument,
      "young: must be > 0 Pa");
  RTW_EXPECT_THROWS_MESSAGE(ElasticityMatrix(NAN, 0.3, Plane::kStress), std::invalid_argument,
      "young: must be > 0 Pa");
}

TEST(Hex8, PatchTestAndRigidBodyModes) {
  FemMesh3D m = GridFem3D(2, 2, 2, 1.0);
  m.nodes.col(13) << 1.1, 0.93, 1.07;  // the interior node
  const auto D = ElasticityMatrix3D(1e4, 0.3);
  const Eigen::MatrixXd K = AssembleStiffness3D(m, D);
  Eigen::Matrix3d G;
  G << 1e-3, 2e-4, -3e-4, 5e-4, -4e-4, 1e-4, -2e-4, 3e-4, 6e-4;
  const int n = static_cast<int>(m.nodes.cols());
  Eigen::VectorXd exact(3 * n), values(3 * (n - 1));
  std::vector<int> pre;
  int c = 0;
  for (int i = 0; i < n; ++i) {
    exact.segment<3>(3 * i) = G * m.nodes.col(i);
    if (i == 13) continue;
    for (int d = 0; d < 3; ++d) {
      pre.push_back(3 * i + d);
      values(c++) = exact(3 * i + d);
    }
  }
  const Eigen::VectorXd u = SolveWithPrescribed(K, Eigen::VectorXd::Zero(3 * n), pre, values);
  EXPECT_LT((u - exact).cwiseAbs().maxCoeff(), 1e-14);
  Eigen::Matrix<double, 6, 1> strain;
  strain << G(0, 0), G(1, 1), G(2, 2), G(0, 1) + G(1, 0), G(1, 2) + G(2, 1), G(2, 0) + G(0, 2);
  const auto& h = m.hexes[0];
  Eigen::Matrix<double, 3, 8> X;
  Eigen::Matrix<double, 24, 1> ue;
  for (int a = 0; a < 8; ++a) {
    X.col(a) = m.nodes.col(h[a]);
    ue.segment<3>(3 * a) = u.segment<3>(3 * h[a]);
  }
  EXPECT_LT((Hex8Strain(X, ue, 0.3, -0.6, 0.1) - strain).norm(), 1e-12);
  // Six rigid-body modes of one element.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 24, 24>> es(Hex8Stiffness(X, D));
  const double top = es.eigenvalues().maxCoeff();
  EXPECT_EQ((es.eigenvalues().array().abs() < 1e-10 * top).count(), 6);
  RTW_EXPECT_THROWS_MESSAGE(ElasticityMatrix3D(1e4, 0.5), std::invalid_argument,
      "poisson: must be in \\(-1, 0\\.5\\) in 3-D");
}

}  // namespace
}  // namespace rtw::haptics
