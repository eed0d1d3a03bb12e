#include "teleop/design.h"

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
  m.kp_max = 0.05;  // far below what tracking needs
  m.kp_min = 0.01;
  const DesignResult r = Design(m, Architecture::kPerr, 0.0, DesignOptions{4, 4, 1, 20});
  EXPECT_FALSE(r.feasible);
  EXPECT_GT(r.measures.violation, 0.0);
  EXPECT_NEAR(r.gains.kp, 0.05, 1e-9);  // as close to tracking as the box allows
}

}  // namespace
}  // namespace rtw::teleop
