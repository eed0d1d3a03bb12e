// Identifiability analysis on small matrices with known structure.
#include "rtwin/calibration/identifiability.h"

#include <cmath>

#include <Eigen/SVD>
#include <gtest/gtest.h>

#include "tests/test_support.h"

namespace rtw::calibration {
namespace {

TEST(IdentifiabilityTest, FullRankKeepsEverything) {
  Eigen::MatrixXd J(6, 3);
  J << 1, 0, 0, 0, 2, 0, 0, 0, 3, 1, 1, 0, 0, 1, 1, 1, 0, 1;
  const IdentifiabilityReport r = AnalyzeIdentifiability(J, {0, 1, 2}, {}, 1e-8);
  EXPECT_EQ(r.rank, 3);
  EXPECT_EQ(r.estimated.size(), 3u);
  EXPECT_TRUE(r.frozen.empty());
  // The condition number and singular values are those of J with unit
  // columns, computed here by an independent SVD.
  Eigen::MatrixXd Jn = J;
  for (int c = 0; c < 3; ++c) Jn.col(c).normalize();
  const Eigen::VectorXd sv = Eigen::JacobiSVD<Eigen::MatrixXd>(Jn).singularValues();
  ASSERT_EQ(r.singular_values.size(), 3u);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(r.singular_values[k], sv[k], 1e-12) << k;
  EXPECT_NEAR(r.condition_number, sv[0] / sv[2], 1e-12 * sv[0] / sv[2]);
  EXPECT_GT(r.condition_number, 1.2);  // this J is not orthogonal (1.34)
  // Units do not matter: the second parameter in mm instead of m.
  Eigen::MatrixXd Jmm = J;
  Jmm.col(1) *= 1e-3;
  const IdentifiabilityReport mm = AnalyzeIdentifiability(Jmm, {0, 1, 2}, {}, 1e-8);
  EXPECT_EQ(mm.rank, 3);
  EXPECT_NEAR(mm.condition_number, r.condition_number, 1e-9 * r.condition_number);
}

TEST(IdentifiabilityTest, DependentColumnIsFrozenLastInOrderWithItsCombination) {
  // Column 2 = 2 * column 0 - 0.5 * column 1 (physical units), column 3 zero.
  Eigen::MatrixXd J(5, 4);
  J.col(0) << 1, 2, 0, 1, 3;
  J.col(1) << 0, 1, 4, 1, 1;
  J.col(2) = 2 * J.col(0) - 0.5 * J.col(1);
  J.col(3).setZero();
  const IdentifiabilityReport r = AnalyzeIdentifiability(J, {2, 1, 0, 3}, {}, 1e-8);
  EXPECT_EQ(r.rank, 2);
  ASSERT_EQ(r.frozen.size(), 2u);
  // Preferred order 2, 1, 0: column 0 is the one left out.
  EXPECT_EQ(r.estimated, (std::vector<int>{1, 2}));
  const std::vector<std::string> names = {"a", "b", "c", "z"};
  for (const Dependency& d : r.dependencies) {
    if (d.parameter == 3) {
      EXPECT_TRUE(d.no_effect);
      EXPECT_EQ(DependencyText(d, names), "z: no effect on the measurements");
      continue;
    }
    ASSERT_EQ(d.parameter, 0);
    // a = 0.5 c + 0.25 b.
    ASSERT_EQ(d.combination.size(), 2u);
    double coef_b = 0, coef_c = 0;
    for (const auto& [k, c] : d.combination) (k == 1 ? coef_b : coef_c) = c;
    EXPECT_NEAR(coef_c, 0.5, 1e-9);
    EXPECT_NEAR(coef_b, 0.25, 1e-9);
    EXPECT_LT(d.relative_residual, 1e-12);
  }
  const nlohmann::json j = IdentifiabilityToJson(r, names);
  EXPECT_EQ(j["unidentifiable"].size(), 2u);
  EXPECT_EQ(j["estimated"], (nlohmann::json{"b", "c"}));
}

TEST(IdentifiabilityTest, ExcludedColumnsAreLeftOutAndOrderIsChecked) {
  Eigen::MatrixXd J = Eigen::MatrixXd::Identity(4, 3);
  const IdentifiabilityReport r = AnalyzeIdentifiability(J, {0, 2}, {1}, 1e-8);
  EXPECT_EQ(r.parameters, 2);
  EXPECT_EQ(r.estimated, (std::vector<int>{0, 2}));
  RTW_EXPECT_THROWS_MESSAGE(AnalyzeIdentifiability(J, {0, 1}, {}, 1e-8), std::invalid_argument,
      "AnalyzeIdentifiability: a column is in neither list");
  RTW_EXPECT_THROWS_MESSAGE(AnalyzeIdentifiability(J, {0, 1, 1}, {2}, 1e-8), std::invalid_argument,
      "AnalyzeIdentifiability: order must list every column once");
}

TEST(IdentifiabilityTest, IllConditionedPairBelowToleranceIsFrozen) {
  Eigen::MatrixXd J(3, 2);
  J << 1, 1, 1, 1 + 1e-9, 1, 1;
  EXPECT_EQ(AnalyzeIdentifiability(J, {0, 1}, {}, 1e-6).frozen, (std::vector<int>{1}));
  EXPECT_TRUE(AnalyzeIdentifiability(J, {0, 1}, {}, 1e-12).frozen.empty());
}

}  // namespace
}  // namespace rtw::calibration
