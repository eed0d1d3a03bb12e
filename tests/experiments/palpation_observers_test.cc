// The palpation observers: each one's exact expected P(correct) against a
// Monte Carlo of the same observer (its own answer function, fresh seeds).
#include "rtwin/experiments/palpation_observers.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "rtwin/teleop/bilateral.h"

namespace rtw::experiments {
namespace {

constexpr int kObserverDraws = 40000;

// |MC - exact| within 4.5 binomial standard errors (and an absolute floor
// for the quadrature of the peak observer).
void ExpectObserverMatches(double exact, int correct, int n) {
  const double mc = static_cast<double>(correct) / n;
  const double se = std::sqrt(std::max(1e-4, exact * (1.0 - exact)) / n);
  EXPECT_NEAR(mc, exact, 4.5 * se + 1e-4) << "exact " << exact << " Monte Carlo " << mc;
}

TEST(PalpationObservers, HalfMeanAndComplianceMatchMonteCarlo) {
  const double s = WeberSigma(0.22);
  for (const auto& [minus, plus, larger, rod] :
       std::vector<std::tuple<double, double, bool, int>>{{350.0, 380.0, true, +1}, {420.0, 350.0, true, -1},
                                                          {3.1e-3, 2.7e-3, false, +1}, {2.0e-3, 2.0e-3, false, -1},
                                                          {350.0, 340.0, true, +1}}) {
    const double exact = ExpectedCorrectPair(minus, plus, s, larger, rod);
    int correct = 0;
    for (int i = 0; i < kObserverDraws; ++i) correct += AnswerPair(minus, plus, s, larger, 1000 + i) == rod;
    ExpectObserverMatches(exact, correct, kObserverDraws);
  }
  // The half-mean answers are teleop::ObserverAnswer's (the reports' earlier answers).
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    EXPECT_EQ(AnswerPair(350.0, 365.0, s, true, seed), teleop::ObserverAnswer({0.22}, 350.0, 365.0, seed));
  }
  EXPECT_NEAR(ExpectedCorrectPair(1.0, 1.0, s, true, +1), 0.5, 1e-12);
}

TEST(PalpationObservers, LocalPeakMatchesMonteCarlo) {
  const double s = WeberSigma(0.22);
  const std::vector<double> minus = {340.0, 352.0, 345.0, 360.0, 338.0, 341.0, 350.0};
  const std::vector<double> plus = {342.0, 380.0, 410.0, 371.0, 344.0, 339.0};
  for (int rod : {+1, -1}) {
    const double exact = ExpectedCorrectPeak(minus, plus, s, rod);
    int correct = 0;
    for (int i = 0; i < kObserverDraws; ++i) correct += AnswerPeak(minus, plus, s, 7000 + i) == rod;
    ExpectObserverMatches(exact, correct, kObserverDraws);
  }
  EXPECT_NEAR(ExpectedCorrectPeak(minus, plus, s, +1) + ExpectedCorrectPeak(minus, plus, s, -1), 1.0, 1e-4);
  EXPECT_EQ(ExpectedCorrectPeak({}, plus, s, +1), 1.0);
}

TEST(PalpationObservers, IdealMatchesMonteCarlo) {
  // A synthetic felt trace: palpation around a mean depth on each half, the
  // rod half stiffer, with a little unmodelled force.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  IdealTrace t;
  for (int i = 0; i < 600; ++i) {
    const int half = i < 300 ? -1 : +1;
    const double xbar = 3e-3 + 1e-4 * std::sin(0.01 * i), xt = 8e-4 * std::sin(0.6 * i);
    const double k = half > 0 ? 360.0 : 350.0, kd = half > 0 ? 300.0 : 310.0;
    t.half.push_back(half);
    t.xbar.push_back(xbar);
    t.xtilde.push_back(xt);
    t.y.push_back(k * xbar + kd * xt + 0.02 * n(rng));
  }
  for (double sigma : {0.3, 0.6, 1.5}) {
    const IdealModel m = FitIdeal(t, +1);
    const double exact = ExpectedCorrectIdeal(m, sigma);
    EXPECT_GT(exact, 0.5);
    EXPECT_LT(exact, 0.999);
    int correct = 0;
    const int draws = 6000;
    for (int i = 0; i < draws; ++i) correct += AnswerIdeal(t, m, sigma, +1, 100 + i) == +1;
    ExpectObserverMatches(exact, correct, draws);
  }
}

}  // namespace
}  // namespace rtw::experiments
