#include "rtwin/haptics/lem.h"

#include <cmath>

#include <gtest/gtest.h>

#include "rtwin/haptics/fem.h"

namespace rtw::haptics {
namespace {

int ZeroModes(const Eigen::MatrixXd& K) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(K);
  const double tol = 1e-9 * es.eigenvalues().cwiseAbs().maxCoeff();
  return static_cast<int>((es.eigenvalues().array().abs() < tol).count());
}

LemElement Element(double ke, double kd, double kb = 0) {
  LemElement e;
  e.k_edge = ke;
  e.k_diag = kd;
  e.k_body = kb;
  e.b_edge = 0.01 * ke;
  e.b_diag = 0.01 * kd;
  return e;
}

TEST(Lem, RigidBodyModesHaveZeroEnergy2D) {
  const LemMesh m = GridMesh2D(3, 2, 0.01, 0.005, 1000, Element(50, 30));
  EXPECT_EQ(ZeroModes(TangentStiffness(m, m.RestVector())), 3);
  // A finite rotation and translation: no internal force (nonlinear springs).
  const double th = 0.7;
  Eigen::Matrix2d R;
  R << std::cos(th), -std::sin(th), std::sin(th), std::cos(th);
  Eigen::MatrixXd moved = R * m.rest;
  moved.colwise() += Eigen::Vector2d(0.3, -0.2);
  const Eigen::VectorXd x = Eigen::Map<Eigen::VectorXd>(moved.data(), moved.size());
  EXPECT_LT(InternalForces(m, x, Eigen::VectorXd::Zero(x.size())).norm(), 1e-12);
  // Rigid velocity: dampers stay idle too.
  Eigen::VectorXd v(x.size());
  for (int i = 0; i < m.num_nodes(); ++i) v.segment<2>(2 * i) << -moved(1, i), moved(0, i);
  EXPECT_LT(InternalForces(m, x, v).norm(), 1e-12);
}

TEST(Lem, RigidBodyModesHaveZeroEnergy3D) {
  const LemMesh m = GridMesh3D(2, 2, 1, 0.01, 1000, Element(50, 30, 20));
  EXPECT_EQ(ZeroModes(TangentStiffness(m, m.RestVector())), 6);
  EXPECT_NEAR(m.mass.sum(), 1000 * 0.02 * 0.02 * 0.01, 1e-12);
  // 33 edges, 40 face diagonals, 4 cells x 4 body diagonals (shared ones once).
  EXPECT_EQ(m.springs.size(), 33u + 40u + 16u);
}

// Thesis 5.2.3: a grid of edge springs only cannot resist shear.
TEST(Lem, GridWithoutDiagonalsIsAMechanism) {
  const LemMesh m = GridMesh2D(3, 3, 0.01, 0.005, 1000, Element(50, 0));
  EXPECT_GT(ZeroModes(TangentStiffness(m, m.RestVector())), 3);
}

TEST(Lem, LinearisationMatchesFiniteDifferences) {
  LemMesh m = GridMesh2D(2, 2, 0.01, 0.005, 1000, Element(50, 30));
  Eigen::VectorXd x = m.RestVector();
  for (int i = 0; i < x.size(); ++i) x(i) += 1e-3 * std::sin(1.7 * i + 0.3);
  const Eigen::VectorXd v = Eigen::VectorXd::Zero(x.size());
  const Eigen::MatrixXd K = TangentStiffness(m, x), C = DampingMatrix(m, x);
  const double h = 1e-7;
  for (int j = 0; j < x.size(); ++j) {
    Eigen::VectorXd xp = x, xm = x, vp = v, vm = v;
    xp(j) += h;
    xm(j) -= h;
    vp(j) += h;
    vm(j) -= h;
    const Eigen::VectorXd dfx = (InternalForces(m, xp, v) - InternalForces(m, xm, v)) / (2 * h);
    const Eigen::VectorXd dfv = (InternalForces(m, x, vp) - InternalForces(m, x, vm)) / (2 * h);
    EXPECT_LT((dfx + K.col(j)).norm(), 1e-5 * K.norm());
    EXPECT_LT((dfv + C.col(j)).norm(), 1e-5 * C.norm());
  }
}

// Thesis 5.2.3: under a uniform load on top and bottom, a grid without cross
// springs does not expand laterally; with diagonals it does.
TEST(Lem, LateralExpansionNeedsCrossSprings) {
  const int n = 4;
  const double h = 0.01, strain = 0.02;
  // Edge springs only: uniform vertical compression with no lateral motion
  // is an exact (nonlinear) equilibrium of every node that is not loaded.
  {
    const LemMesh m = GridMesh2D(n, n, h, 0.005, 1000, Element(50, 0));
    Eigen::VectorXd x = m.RestVector();
    for (int i = 0; i < m.num_nodes(); ++i) x(2 * i + 1) *= 1 - strain;
    const Eigen::VectorXd f = InternalForces(m, x, Eigen::VectorXd::Zero(x.size()));
    for (int j = 1; j < n; ++j)
      for (int i = 0; i <= n; ++i) EXPECT_LT(f.segment<2>(2 * (i + (n + 1) * j)).norm(), 1e-12);
    // Loaded rows: only vertical forces.
    for (int i = 0; i <= n; ++i) EXPECT_LT(std::abs(f(2 * (i + (n + 1) * n))), 1e-12);
  }
  // With diagonals: the same squeeze (top and bottom rows held vertically,
  // sides free) widens the block.
  {
    const LemMesh m = GridMesh2D(n, n, h, 0.005, 1000, Element(50, 30));
    const Eigen::MatrixXd K = TangentStiffness(m, m.RestVector());
    std::vector<int> pre;
    std::vector<double> val;
    for (int i = 0; i <= n; ++i) {
      pre.push_back(2 * i + 1);
      val.push_back(0);
      pre.push_back(2 * (i + (n + 1) * n) + 1);
      val.push_back(-strain * n * h);
    }
    pre.push_back(2 * (n / 2));  // bottom middle held horizontally
    val.push_back(0);
    const Eigen::VectorXd u = SolveWithPrescribed(K, Eigen::VectorXd::Zero(K.rows()), pre,
                                                  Eigen::Map<Eigen::VectorXd>(val.data(), val.size()));
    const int mid = n / 2;
    const double widening = u(2 * (n + (n + 1) * mid)) - u(2 * (0 + (n + 1) * mid));
    EXPECT_GT(widening, 0.1 * strain * n * h);
  }
}

TEST(Lem, Neighbourhoods) {
  LemMesh m = GridMesh2D(4, 4, 0.01, 0.005, 1000, Element(50, 30));
  EXPECT_EQ(NodesWithinHops(m, 12, 0).size(), 1u);
  EXPECT_EQ(NodesWithinHops(m, 12, 1).size(), 9u);  // centre + 8 neighbours
  EXPECT_EQ(NodesWithinHops(m, 2, 1).size(), 6u);   // bottom middle
  for (int i = 0; i <= 4; ++i) m.fixed[i] = true;
  const auto d = HopsToFixed(m);
  EXPECT_EQ(d[0], 0);
  EXPECT_EQ(d[22], 4);
}

}  // namespace
}  // namespace rtw::haptics
