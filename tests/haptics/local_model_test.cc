#include "rtwin/haptics/local_model.h"

#include <cmath>
#include <complex>

#include <gtest/gtest.h>

namespace rtw::haptics {
namespace {

using cd = std::complex<double>;

TEST(LocalModel, OneDimensionalModelsOfTheThesis) {
  const double m = 0.01, k = 100, b = 0.3;
  const LemMesh c = Chain(3, m, k, b);
  LocalModelOptions o;
  const LocalModel first = BuildLocalModel(c, c.RestVector(), 0, o);
  o.kind = LocalKind::kScaled;
  const LocalModel second = BuildLocalModel(c, c.RestVector(), 0, o);
  EXPECT_EQ(first.lti.states(), 2);
  EXPECT_EQ(second.lti.states(), 2);
  const std::vector<double> w = {0.0, 1.0, 40.0, 400.0, 4000.0};
  const auto g1 = FrequencyResponse(first.lti, w), g2 = FrequencyResponse(second.lti, w);
  for (size_t i = 0; i < w.size(); ++i) {
    const cd s(0, w[i]), z = k + b * s;
    const cd tf610 = z * (1.0 - z / (m * s * s + 2.0 * b * s + 2.0 * k));          // (6.10)
    const cd tf612 = z * (1.0 - z / (2.0 * m * s * s + 4.0 / 3 * b * s + 4.0 / 3 * k));  // (6.12)
    EXPECT_LT(std::abs(g1[i](0, 0) + tf610), 1e-9 * std::abs(tf610));
    EXPECT_LT(std::abs(g2[i](0, 0) + tf612), 1e-9 * std::abs(tf612));
  }
  EXPECT_NEAR(DcGain(first.lti)(0, 0), -k / 2, 1e-9);   // thesis: DC gain k/2
  EXPECT_NEAR(DcGain(second.lti)(0, 0), -k / 4, 1e-9);  // k/4, the full chain's
}

TEST(BlockScaling, OneDimensionalIsSeriesAndHigherDimensionsStiffer) {
  for (int d = 1; d <= 5; ++d) EXPECT_NEAR(BlockScaling(1, d), 1.0 / d, 1e-12);
  EXPECT_NEAR(BlockScaling(2, 1), 1.0, 1e-12);
  // Finer blocks of the same element constants: 2-D softens more slowly than
  // 1-D, 3-D more slowly than 2-D (Fig. 6.16).
  for (int d = 2; d <= 4; ++d) {
    EXPECT_GT(BlockScaling(2, d), BlockScaling(1, d));
    EXPECT_GT(BlockScaling(3, d), BlockScaling(2, d));
  }
}

TEST(LocalModel, SlabLocalModelsMatchTheFullModelWhereTheThesisSays) {
  const Slab s = MakeSlab(SlabOptions{});
  const Eigen::VectorXd x0 = s.mesh.RestVector();
  const TissueLti full = LinearizeLem(s.mesh, x0, {s.contact});
  LocalModelOptions o;
  const LocalModel fixed = BuildLocalModel(s.mesh, x0, s.contact, o);
  EXPECT_EQ(fixed.local_nodes.size(), 5u);  // left, right, and three below
  EXPECT_EQ(fixed.lti.states(), 20);
  o.kind = LocalKind::kScaled;
  o.surface.assign(s.mesh.num_nodes(), false);
  for (int i = 0; i <= s.options.nx; ++i) o.surface[i + (s.options.nx + 1) * s.options.ny] = true;
  const LocalModel scaled = BuildLocalModel(s.mesh, x0, s.contact, o);
  const std::vector<double> w = {0.0, 2 * M_PI * 10, 2 * M_PI * 100, 2 * M_PI * 1000};
  const auto gf = FrequencyResponse(full, w), g1 = FrequencyResponse(fixed.lti, w),
             g2 = FrequencyResponse(scaled.lti, w);
  auto rel = [&](const std::vector<Eigen::MatrixXcd>& g, int i) {
    return std::abs(g[i](1, 1) - gf[i](1, 1)) / std::abs(gf[i](1, 1));
  };
  for (size_t i = 0; i < w.size(); ++i) {
    std::printf("w %8.1f full %.4g fixed %.4g (%.3f) scaled %.4g (%.3f)\n", w[i], std::abs(gf[i](1, 1)),
                std::abs(g1[i](1, 1)), rel(g1, i), std::abs(g2[i](1, 1)), rel(g2, i));
  }
  // Fixed: off at DC (too stiff), close at 1 kHz.
  EXPECT_GT(rel(g1, 0), 0.3);
  EXPECT_LT(rel(g1, 3), 0.1);
  // Scaled: closer at DC.
  EXPECT_LT(rel(g2, 0), rel(g1, 0));
}

}  // namespace
}  // namespace rtw::haptics
