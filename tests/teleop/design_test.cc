#include "rtwin/teleop/design.h"

#include <random>

#include <gtest/gtest.h>

namespace rtw::teleop {
namespace {

TEST(DesignTest, FindsFeasibleGainsWithActiveConstraints) {
  const Model m = PhantomModel();
  for (Architecture a : {Architecture::kPerr, Architecture::kKff}) {
    const DesignResult r = Design(m, a, 0.0);
    ASSERT_TRUE(r.feasible) << ArchitectureName(a);
    EXPECT_LE(r.measures.robust_stability, 1.0);
    EXPECT_LE(r.measures.tracking, 1.0);
    EXPECT_GT(r.measures.fidelity_worst, 0.0);
    // The optimum sits on the stability boundary: 5% more kf breaks it.
    Gains more = r.gains;
    more.kf *= 1.05;
    if (more.kf <= m.kf_max) {
      EXPECT_FALSE(Evaluate(m, more).feasible) << ArchitectureName(a);
    }
    // No random feasible point nearby beats it by more than the search tolerance.
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-0.3, 0.3);
    for (int k = 0; k < 20; ++k) {
      Gains g = r.gains;
      g.kp *= std::exp(u(rng));
      g.kd *= std::exp(u(rng));
      g.kf *= std::exp(u(rng));
      const Measures e = Evaluate(m, g);
      if (e.feasible) {
        EXPECT_LE(e.fidelity_worst, r.measures.fidelity_worst * 1.02) << k;
      }
    }
  }
}

TEST(DesignTest, InfeasibleProblemReturnsTheLeastViolatingPoint) {
  Model m = PhantomModel();
  m.kp_max = 50.0;  // N/m: far below what tracking needs (~200)
  m.kp_min = 10.0;
  const DesignResult r = Design(m, Architecture::kPerr, 0.0, DesignOptions{4, 4, 1, 20});
  EXPECT_FALSE(r.feasible);
  EXPECT_GT(r.measures.violation, 0.0);
  EXPECT_NEAR(r.gains.kp, 50.0, 1e-9);  // as close to tracking as the box allows
}

// The search runs on the thesis's N/mm scale inside and answers in SI: the
// designs of docs/teleop.md's Table 4.1 analogue (kp ~0.2 N/mm = ~200 N/m),
// and every gain inside the model's SI box.
TEST(DesignTest, AnswersInSi) {
  const Model m = PhantomModel();
  const DesignResult r = Design(m, Architecture::kPerr, 0.0);
  ASSERT_TRUE(r.feasible);
  EXPECT_NEAR(r.gains.kp, 201.269, 1e-3);     // N/m
  EXPECT_NEAR(r.gains.kd, 3.46049, 1e-5);     // N s/m
  EXPECT_NEAR(r.gains.kf, 0.737354, 1e-6);
  EXPECT_NEAR(r.measures.fidelity_worst, 0.168225, 1e-6);
  EXPECT_NEAR(r.measures.worst_K, 500.0, 1e-9);  // N/m
  const FidelitySurface f = ComputeFidelitySurface(m, Architecture::kPerr, 0.0, 3, 2, 1);
  EXPECT_DOUBLE_EQ(f.kp.front(), m.kp_min);
  EXPECT_NEAR(f.kp.back(), m.kp_max, 1e-9 * m.kp_max);
  for (const auto& row : f.kd) {
    for (double kd : row) {
      EXPECT_GE(kd, m.kd_min * (1 - 1e-12));
      EXPECT_LE(kd, m.kd_max * (1 + 1e-12));
    }
  }
}

}  // namespace
}  // namespace rtw::teleop
