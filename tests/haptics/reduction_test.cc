#include "rtwin/haptics/reduction.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "tests/test_support.h"

#include "rtwin/control/state_space.h"
#include "rtwin/haptics/local_model.h"

namespace rtw::haptics {
namespace {

TEST(Reduction, ChainKeepsTheBoundAndTheHankelLowerBound) {
  const LemMesh c = Chain(3, 0.01, 100, 0.3);
  const TissueLti g = LinearizeLem(c, c.RestVector(), {0});
  const Reduction exact = ReduceBalanced(g, 6, 0);
  EXPECT_LT(exact.hinf_error, 1e-8 * exact.hinf_full);
  const Reduction r = ReduceBalanced(g, 2, 0);
  ASSERT_EQ(r.reduced.states(), 2);
  ASSERT_EQ(r.hsv.size(), 6u);
  EXPECT_NEAR(r.error_bound, 2 * (r.hsv[2] + r.hsv[3] + r.hsv[4] + r.hsv[5]), 1e-12);
  EXPECT_LE(r.hinf_error, r.error_bound * (1 + 1e-9));
  EXPECT_GE(r.hinf_error, r.hsv[2] * (1 - 1e-6));
  EXPECT_TRUE(r.reduced.E.isApprox(g.E));
}

TEST(Reduction, SlabReducesToALocalLowOrderModel) {
  SlabOptions o;
  o.nx = 8;
  o.ny = 8;
  o.width_m = 0.08;
  const Slab s = MakeSlab(o);
  const TissueLti g = LinearizeLem(s.mesh, s.mesh.RestVector(), {s.contact});
  ASSERT_EQ(g.states(), 4 * (7 * 8 - 1));
  const Reduction r = ReduceBalanced(g, 0, 1e-3);
  EXPECT_LT(r.reduced.states(), g.states() / 4);
  EXPECT_LE(r.error_bound, 1e-3 * r.hinf_full);
  EXPECT_LE(r.hinf_error, r.error_bound * (1 + 1e-6));
  // Thesis Fig. 6.6: the reduced states are local. The shape of the dominant
  // one (its displacement part) peaks next to the instrument and decays
  // with depth.
  const int nq = g.states() / 2;
  std::vector<double> w(s.mesh.num_nodes(), 0.0);
  for (int k = 0; k < nq; ++k) w[g.state_node[k]] += r.shapes(k, 0) * r.shapes(k, 0);
  const auto peak = std::max_element(w.begin(), w.end()) - w.begin();
  const auto near = NodesWithinHops(s.mesh, s.contact, 1);
  EXPECT_NE(std::find(near.begin(), near.end(), peak), near.end());
  const int mid = o.nx / 2, stride = o.nx + 1;
  for (int j = o.ny - 1; j > 1; --j) EXPECT_GT(w[mid + stride * j], w[mid + stride * (j - 1)]);
  EXPECT_GT(w[mid + stride * (o.ny - 1)], 25 * w[mid + stride]);
}

// The reported error is the sup over frequency: at least sigma_max of the
// error system at any frequency, here a fine grid and every resonance of the
// full model with its half-power band. (The level set used to stop early on
// such lightly damped errors, below values this grid finds.)
TEST(Reduction, HinfErrorIsAtLeastTheErrorAtEveryFrequency) {
  const Slab s = MakeSlab(SlabOptions{});  // the 12x12 slab of `rtwin haptics reduce`
  const TissueLti g = LinearizeLem(s.mesh, s.mesh.RestVector(), {s.contact});
  const Reduction r = ReduceBalanced(g, 0, 1e-6);
  const auto proper = [](const TissueLti& t) { return control::StateSpace(t.A, t.B, t.C, t.D); };
  const control::FrequencyResponse e(control::Difference(proper(g), proper(r.reduced)));
  std::vector<double> w;
  for (int k = 0; k <= 1000; ++k) w.push_back(std::pow(10.0, -1.0 + 6.0 * k / 1000));
  for (const auto& p : control::Poles(proper(g))) {
    if (p.imag() < 0) continue;
    for (int k = -6; k <= 6; ++k) w.push_back(std::max(0.0, std::abs(p) + 0.25 * k * std::abs(p.real())));
  }
  double sampled = 0.0;
  for (double wk : w) sampled = std::max(sampled, e.MaxSingularValue(wk));
  EXPECT_GT(sampled, 0.0);
  EXPECT_GE(r.hinf_error, sampled * (1 - 1e-9));
  EXPECT_LE(r.hinf_error, r.error_bound * (1 + 1e-9));
}

TEST(Reduction, HinfErrorNeedsTheSameDerivativeTerm) {
  const LemMesh c = Chain(3, 0.01, 100, 0.3);
  const TissueLti g = LinearizeLem(c, c.RestVector(), {0});
  TissueLti h = g;
  h.E(0, 0) *= 2;
  EXPECT_TRUE(std::isinf(HinfError(g, h)));
  EXPECT_LT(HinfError(g, g), 1e-12);
  RTW_EXPECT_THROWS_MESSAGE(ReduceBalanced(g, 7, 0), std::invalid_argument, "order: must be in \\[0, 6\\]");
}

TEST(Reduction, ModalPathMatchesTheSchurPath) {
  // The slab at rest has b = tau k (Rayleigh damping): reduced in modal
  // coordinates. The general real-Schur path must give the same result.
  SlabOptions o;
  o.nx = 6;
  o.ny = 6;
  o.width_m = 0.06;
  const Slab s = MakeSlab(o);
  const TissueLti g = LinearizeLem(s.mesh, s.mesh.RestVector(), {s.contact});
  const Reduction m = ReduceBalanced(g, 10, 0), d = ReduceBalanced(g, 10, 0, false);
  EXPECT_TRUE(m.modal);
  EXPECT_FALSE(d.modal);
  ASSERT_EQ(m.hsv.size(), d.hsv.size());
  for (size_t i = 0; i < m.hsv.size(); ++i) EXPECT_LT(std::abs(m.hsv[i] - d.hsv[i]), 1e-8 * d.hsv[0]) << i;
  EXPECT_LT(std::abs(m.hinf_error - d.hinf_error), 1e-6 * d.hinf_error);
  const std::vector<double> w = {0.0, 30.0, 300.0, 3000.0};
  const auto fm = FrequencyResponse(m.reduced, w), fd = FrequencyResponse(d.reduced, w);
  for (size_t i = 0; i < w.size(); ++i) EXPECT_LT((fm[i] - fd[i]).norm(), 1e-7 * fd[i].norm()) << w[i];
  // The projections map the full model onto the reduced one in both.
  for (const Reduction* r : {&m, &d}) {
    EXPECT_LT((r->projection * r->shapes - Eigen::MatrixXd::Identity(10, 10)).norm(), 1e-8);
    EXPECT_LT((r->projection * g.A * r->shapes - r->reduced.A).norm(), 1e-8 * r->reduced.A.norm());
  }
  // Away from rest the tangent stiffness has geometric terms, the damping not:
  // no longer proportional, so the general path.
  Eigen::VectorXd x = s.mesh.RestVector();
  x(2 * s.contact + 1) -= 0.004;
  for (int i = 0; i < s.mesh.num_nodes(); ++i) {
    if (!s.mesh.fixed[i]) x(2 * i + 1) -= 0.001 * (1.0 + std::sin(1.0 * i));
  }
  const TissueLti gd = LinearizeLem(s.mesh, x, {s.contact});
  EXPECT_FALSE(ReduceBalanced(gd, 4, 0).modal);
}

}  // namespace
}  // namespace rtw::haptics
