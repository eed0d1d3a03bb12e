#include "rtwin/haptics/linear_model.h"

#include <cmath>
#include <complex>

#include <gtest/gtest.h>

#include "tests/test_support.h"

namespace rtw::haptics {
namespace {

using cd = std::complex<double>;

// Thesis 6.6: the four-layer chain, F/X in closed form.
cd ChainTf(double m, double k, double b, cd s) {
  const cd z = k + b * s, p = m * s * s + 2.0 * b * s + 2.0 * k;
  return z * (1.0 - z * (p * p - z * z) / (p * (p * p - 2.0 * z * z)));
}

TEST(Chain, MatchesTheAnalyticTransferFunction) {
  const double m = 0.01, k = 100, b = 0.3;
  const LemMesh c = Chain(3, m, k, b);
  const TissueLti g = LinearizeLem(c, c.RestVector(), {0});
  EXPECT_EQ(g.states(), 6);
  const std::vector<double> w = {0.1, 3, 30, 100, 300, 3000};
  const auto G = FrequencyResponse(g, w);
  for (size_t i = 0; i < w.size(); ++i) {
    // Force on the instrument is the reaction: minus the thesis' F/X.
    const cd expect = -ChainTf(m, k, b, cd(0, w[i]));
    EXPECT_LT(std::abs(G[i](0, 0) - expect), 1e-9 * std::abs(expect)) << w[i];
  }
  EXPECT_NEAR(DcGain(g)(0, 0), -k / 4, 1e-9);
  // Poles 6.7-6.9: roots of m s^2 + c b s + c k for c = 2 - sqrt 2, 2, 2 + sqrt 2.
  Eigen::EigenSolver<Eigen::MatrixXd> es(g.A);
  for (double cc : {2 - std::sqrt(2.0), 2.0, 2 + std::sqrt(2.0)}) {
    const cd disc = std::sqrt(cd(cc * cc * b * b - 4 * m * cc * k));
    const cd pole = (-cc * b + disc) / (2 * m);
    double best = 1e300;
    for (int i = 0; i < 6; ++i) best = std::min(best, std::abs(es.eigenvalues()(i) - pole));
    EXPECT_LT(best, 1e-8 * std::abs(pole));
  }
}

TEST(Slab, TwelveByTwelveMeshOrderAndResponse) {
  const Slab s = MakeSlab(SlabOptions{});
  EXPECT_EQ(s.mesh.num_nodes(), 13 * 13);
  EXPECT_NEAR(s.mesh.rest(0, s.contact), 0.05, 1e-12);  // the top middle node
  EXPECT_NEAR(s.mesh.rest(1, s.contact), 0.1, 1e-12);
  const Eigen::VectorXd x0 = s.mesh.RestVector();
  const TissueLti g = LinearizeLem(s.mesh, x0, {s.contact});
  // 11 free columns x 12 free rows, less the contact node: 131 nodes, 2 dofs, 2 states each.
  EXPECT_EQ(g.states(), 4 * 131);
  EXPECT_EQ(g.inputs(), 2);
  EXPECT_EQ(g.outputs(), 2);
  Eigen::EigenSolver<Eigen::MatrixXd> es(g.A);
  EXPECT_LT(es.eigenvalues().real().maxCoeff(), 0.0);
  const Eigen::MatrixXd K = TangentStiffness(s.mesh, x0), C = DampingMatrix(s.mesh, x0);
  const std::vector<double> w = {1.0, 50.0, 700.0, 5000.0};
  const auto G = FrequencyResponse(g, w);
  for (size_t i = 0; i < w.size(); ++i) {
    const Eigen::MatrixXcd direct = MeshFrequencyResponse(2, K, C, s.mesh.mass, s.mesh.fixed, {s.contact}, w[i]);
    EXPECT_LT((G[i] - direct).norm(), 1e-8 * direct.norm()) << w[i];
  }
  // Static: restoring (negative definite), symmetric, no normal-tangential
  // coupling at rest (mirror symmetry about the middle column).
  const Eigen::MatrixXd G0 = DcGain(g);
  EXPECT_LT(G0(0, 0), 0);
  EXPECT_LT(G0(1, 1), 0);
  EXPECT_LT(std::abs(G0(0, 1)), 1e-9 * std::abs(G0(1, 1)));
}

TEST(Discretize, StepResponseSettlesToTheDcGain) {
  const LemMesh c = Chain(3, 0.01, 100, 0.3);
  const TissueLti g = LinearizeLem(c, c.RestVector(), {0});
  const DiscreteTissueLti d = Discretize(g, 1e-3);
  Eigen::VectorXd z = Eigen::VectorXd::Zero(g.states()), u = Eigen::VectorXd::Constant(1, 1e-3),
                  u0 = Eigen::VectorXd::Zero(1);
  Eigen::VectorXd y = StepDiscrete(d, u, u0, &z);
  EXPECT_LT(y(0), -100.0 * 1e-3);  // the dampers resist the jump
  for (int i = 0; i < 5000; ++i) y = StepDiscrete(d, u, u, &z);
  EXPECT_NEAR(y(0), -100.0 / 4 * 1e-3, 1e-9);
}

TEST(Slab, RejectsBadOptions) {
  SlabOptions o;
  o.nx = 1;
  RTW_EXPECT_THROWS_MESSAGE(MakeSlab(o), std::invalid_argument, "nx: must be in \\[2, 200\\]");
  o = {};
  o.poisson = 0.6;
  RTW_EXPECT_THROWS_MESSAGE(MakeSlab(o), std::invalid_argument,
      "poisson: must be in \\(-1, 0\\.5\\) for plane strain");
  const Slab s = MakeSlab({});
  RTW_EXPECT_THROWS_MESSAGE(LinearizeLem(s.mesh, s.mesh.RestVector(), {0}), std::invalid_argument,
      "contact node 0 is fixed");  // fixed
}

}  // namespace
}  // namespace rtw::haptics
