#include "rtwin/teleop/two_port.h"

#include <cmath>

#include <gtest/gtest.h>

#include "tests/test_support.h"

#include "rtwin/control/norms.h"

namespace rtw::teleop {
namespace {

using Cx = std::complex<double>;

// Solves the plant and controller equations of spec sections 1-2 directly at
// one frequency: unknowns (x_s, F_h, F_mc, F_sc) given (x_m, F_e).
// `sensor` is the force sensor's transfer D(s) (1: the spec's ideal sensor).
Eigen::Vector2cd SolvePlant(const Model& m, const Gains& g, Cx s, Cx xm, Cx fe, Cx sensor = 1.0) {
  const Cx zm = m.master.M * s * s + m.master.B * s + m.master.K;
  const Cx zs = m.slave.M * s * s + (m.slave.B + m.slave.Dx) * s + m.slave.K;
  const Cx c = g.kp + g.kd * s;
  // Unknowns u = (x_s, F_h, F_mc, F_sc):
  //   Zs x_s - F_sc = F_e;  F_sc + C x_s = C x_m;
  //   F_h + F_mc = Zm x_m;  F_mc - Kf(1-a) C x_s = -Kf(1-a) C x_m + Kf a D F_e
  Eigen::Matrix4cd a = Eigen::Matrix4cd::Zero();
  Eigen::Vector4cd b;
  a(0, 0) = zs; a(0, 3) = -1.0; b(0) = fe;
  a(1, 3) = 1.0; a(1, 0) = c; b(1) = c * xm;
  a(2, 1) = 1.0; a(2, 2) = 1.0; b(2) = zm * xm;
  a(3, 2) = 1.0; a(3, 0) = -g.kf * (1.0 - g.alpha) * c;
  b(3) = -g.kf * (1.0 - g.alpha) * c * xm + g.kf * g.alpha * sensor * fe;
  const Eigen::Vector4cd u = a.partialPivLu().solve(b);
  return Eigen::Vector2cd(u(1), u(0));  // (F_h, x_s)
}

TEST(TwoPortTest, HybridParametersFollowFromThePlantEquations) {
  const Model m = PhantomModel();
  for (const Gains& g : {Gains{300.0, 4.0, 0.8, 0.0}, Gains{500.0, 10.0, 1.5, 1.0}, Gains{250.0, 2.0, 0.6, 0.4}}) {
    const HybridParameters h = ComputeHybrid(m, g);
    for (double w : {0.5, 10.0, 80.0, 700.0}) {
      const Cx s(0.0, w);
      const Eigen::Vector2cd col1 = SolvePlant(m, g, s, 1.0, 0.0);  // x_m = 1, F_e = 0
      const Eigen::Vector2cd col2 = SolvePlant(m, g, s, 0.0, 1.0);
      EXPECT_LT(std::abs(h.h11(s) - col1(0)), 1e-12 * std::abs(col1(0))) << w;
      EXPECT_LT(std::abs(h.h21(s) - col1(1)), 1e-12 * std::abs(col1(1))) << w;
      EXPECT_LT(std::abs(h.h12(s) - col2(0)), 1e-12 * std::abs(col2(0))) << w;
      EXPECT_LT(std::abs(h.h22(s) - col2(1)), 1e-12 * std::abs(col2(1))) << w;
    }
  }
}

// The spec's sensor seen 6.93 ms late (6 ms and half a 540 Hz period).
Model DelayedSensorModel() {
  Model m = PhantomModel();
  m.force_sensor_delay = 0.006 + 0.5 / 540.0;
  return m;
}

TEST(TwoPortTest, PadeDelayIsAStableAllPassCloseToTheDelay) {
  const auto [one_n, one_d] = PadeDelay(0.0, 4);
  EXPECT_EQ(one_n.degree(), 0);
  EXPECT_EQ(one_d(Cx(0, 3.0)), Cx(1.0));
  for (int order : {1, 2, 4, 8}) {
    const double tau = 0.00693;
    const auto [num, den] = PadeDelay(tau, order);
    ASSERT_EQ(num.degree(), order);
    for (const auto& r : den.Roots()) EXPECT_LT(r.real(), 0.0) << order;
    for (double w : {1.0, 30.0, 150.0, 600.0}) {
      const Cx s(0, w), d = num(s) / den(s);
      EXPECT_NEAR(std::abs(d), 1.0, 1e-12) << order << " " << w;
      // The (n, n) approximant is exact to order 2n + 1 in w tau.
      const double err = std::abs(d - std::exp(-s * tau));
      if (w * tau < 0.5) {
        EXPECT_LT(err, 10.0 * std::pow(w * tau, 2 * order + 1) / std::tgamma(2 * order + 2) + 1e-15) << order;
      }
    }
  }
  EXPECT_THROW(PadeDelay(-1e-3, 4), std::invalid_argument);
  EXPECT_THROW(PadeDelay(1e-3, 9), std::invalid_argument);
}

TEST(TwoPortTest, DelayedForceSensorFollowsFromThePlantEquations) {
  const Model m = DelayedSensorModel();
  const auto [sn, sd] = PadeDelay(m.force_sensor_delay, m.force_sensor_pade_order);
  for (const Gains& g : {Gains{500.0, 10.0, 1.5, 1.0}, Gains{250.0, 2.0, 0.6, 0.4}, Gains{300.0, 4.0, 0.8, 0.0}}) {
    const HybridParameters h = ComputeHybrid(m, g);
    for (double w : {0.5, 10.0, 80.0, 700.0}) {
      const Cx s(0.0, w), d = sn(s) / sd(s);
      const Eigen::Vector2cd col1 = SolvePlant(m, g, s, 1.0, 0.0, d);
      const Eigen::Vector2cd col2 = SolvePlant(m, g, s, 0.0, 1.0, d);
      EXPECT_LT(std::abs(h.h11(s) - col1(0)), 1e-12 * std::abs(col1(0))) << w;
      EXPECT_LT(std::abs(h.h12(s) - col2(0)), 1e-11 * std::abs(col2(0))) << w;
      EXPECT_LT(std::abs(h.h22(s) - col2(1)), 1e-12 * std::abs(col2(1))) << w;
    }
  }
  // Without force feedback from the sensor (PERR) the delay changes nothing
  // (the sensor's poles cancel, to round-off).
  const Gains perr{300.0, 4.0, 0.8, 0.0};
  const Measures delayed = Evaluate(m, perr), ideal = Evaluate(PhantomModel(), perr);
  EXPECT_NEAR(delayed.fidelity_worst, ideal.fidelity_worst, 1e-9 * ideal.fidelity_worst);
  EXPECT_NEAR(delayed.robust_stability, ideal.robust_stability, 1e-7 * ideal.robust_stability);
}

TEST(TwoPortTest, DelayedForceSensorStabilityMatchesItsDefinition) {
  const Model m = DelayedSensorModel();
  const Gains g{300.0, 4.0, 0.6, 0.7};
  const HybridParameters h = ComputeHybrid(m, g);
  const control::FrequencyResponse fw(WuT(m, g));
  const Impedance ze{350.0, 0.05};
  const control::TransferFunction dzt = ImpedanceSensitivity(m, g, ze);
  double peak = 0.0;
  for (double w : {0.3, 5.0, 40.0, 120.0, 900.0}) {
    const Cx s(0, w);
    const Cx zes = ze.Poly()(s), zhs = 1510.0 * (0.0219 * s + 1.0);
    const Cx p = -h.h12(s) * h.h21(s) * zes / ((h.h11(s) + zhs) * (1.0 + h.h22(s) * zes));
    const Cx t = p / (1.0 + p);
    const Cx wue = m.Delta(s) / (h.h22(s) * zes), wuh = m.Wuh(s);
    const Cx expect = (wue + wuh + wue * wuh) * t;
    EXPECT_LT(std::abs(fw.AtFrequency(w)(0, 0) - expect), 1e-9 * std::abs(expect)) << w;
    const Cx sens = -h.h12(s) * h.h21(s) / std::pow(1.0 + h.h22(s) * zes, 2);
    EXPECT_LT(std::abs(dzt(s) - sens), 1e-11 * std::abs(sens)) << w;
    peak = std::max(peak, std::abs(expect));
  }
  // The design search's estimate is a lower bound of the exact norm, close to it.
  const double exact = Evaluate(m, g).robust_stability;
  const double estimate = PeakEstimator(m).RobustStability(g);
  EXPECT_GE(exact, peak * (1 - 1e-9));
  EXPECT_LE(estimate, exact * (1 + 1e-6));
  EXPECT_GT(estimate, exact * (1 - 1e-3));
  // A pure delay in the loop costs stability margin at the same gains.
  EXPECT_GT(exact, Evaluate(PhantomModel(), g).robust_stability);
}

TEST(TwoPortTest, TransmittedImpedanceAndSensitivity) {
  const Model m = PhantomModel();
  const Gains g{300.0, 4.0, 0.8, 0.5};  // SI: N/m, N s/m
  const HybridParameters h = ComputeHybrid(m, g);
  const Impedance ze{350.0, 0.05};
  const control::TransferFunction dzt = ImpedanceSensitivity(m, g, ze);
  for (double w : {1.0, 30.0, 300.0}) {
    const Cx s(0.0, w), z = ze.Poly()(s);
    // Central difference of Z_t in Z_e against the closed form.
    const Cx dz = 1e-6 * z;
    const Cx num = (TransmittedImpedance(h, z + dz, s) - TransmittedImpedance(h, z - dz, s)) / (2.0 * dz);
    const Cx hh = -h.h12(s) * h.h21(s) / std::pow(1.0 + h.h22(s) * z, 2);
    EXPECT_LT(std::abs(num - hh), 1e-6 * std::abs(hh));
    EXPECT_LT(std::abs(dzt(s) - hh), 1e-12 * std::abs(hh));
    // Z_t with the operator's force: F_h / x_m for F_e = -Z_e x_s.
    const Cx fe_per_xs = -z;
    const Cx xs = h.h21(s) / (1.0 - h.h22(s) * fe_per_xs);
    const Cx fh = h.h11(s) + h.h12(s) * fe_per_xs * xs;
    EXPECT_LT(std::abs(TransmittedImpedance(h, z, s) - fh), 1e-12 * std::abs(fh));
  }
  // Fidelity scales with kf.
  const double f1 = Fidelity(m, g, ze);
  Gains g2 = g;
  g2.kf *= 2.0;
  EXPECT_NEAR(Fidelity(m, g2, ze), 2.0 * f1, 1e-12 * f1);
}

TEST(TwoPortTest, FidelityH2AgainstAFrequencyIntegral) {
  const Model m = PhantomModel();
  const Gains g{300.0, 4.0, 0.8, 0.3};
  const Impedance ze{350.0, 0.05};
  const control::TransferFunction dzt = ImpedanceSensitivity(m, g, ze);
  // (1/pi) int_0^inf |Ws dZt/dZe|^2 dw by the trapezoid rule in log w.
  double integral = 1e-3 * std::norm(dzt(Cx(0, 0))), prev = 0.0, prev_w = 0.0;  // [0, 1e-3]
  for (int i = 0; i <= 200000; ++i) {
    const double w = 1e-3 * std::pow(1e10, i / 200000.0);
    const double v = std::norm(m.Ws(Cx(0, w)) * dzt(Cx(0, w)));
    if (i > 0) integral += 0.5 * (v + prev) * (w - prev_w);
    prev = v;
    prev_w = w;
  }
  EXPECT_NEAR(Fidelity(m, g, ze), std::sqrt(integral / M_PI), 1e-6 * Fidelity(m, g, ze));
}

TEST(TwoPortTest, RobustStabilityAndTrackingMatchTheirDefinitions) {
  const Model m = PhantomModel();
  const Gains g{300.0, 4.0, 0.5, 0.2};
  const HybridParameters h = ComputeHybrid(m, g);
  const control::StateSpace wut = WuT(m, g), swp = SWp(m, g);
  const control::FrequencyResponse fw(wut), fs(swp);
  double peak = 0.0;
  for (double w : {0.3, 5.0, 40.0, 120.0, 900.0}) {
    const Cx s(0, w);
    const Cx zes = 350.0 * (0.05 * s + 1.0), zhs = 1510.0 * (0.0219 * s + 1.0);
    const Cx p = -h.h12(s) * h.h21(s) * zes / ((h.h11(s) + zhs) * (1.0 + h.h22(s) * zes));
    const Cx t = p / (1.0 + p);
    const Cx wue = m.Delta(s) / (h.h22(s) * zes), wuh = m.Wuh(s);
    const Cx expect = (wue + wuh + wue * wuh) * t;
    EXPECT_LT(std::abs(fw.AtFrequency(w)(0, 0) - expect), 1e-9 * std::abs(expect)) << w;
    EXPECT_LT(std::abs(Wu(m, g, s) - (wue + wuh + wue * wuh)), 1e-12 * std::abs(wue + wuh + wue * wuh));
    const Cx swp_expect = (1.0 - h.h21(s)) / m.b(s);
    EXPECT_LT(std::abs(fs.AtFrequency(w)(0, 0) - swp_expect), 1e-9 * std::abs(swp_expect)) << w;
    peak = std::max(peak, std::abs(expect));
  }
  const Measures r = Evaluate(m, g);
  EXPECT_TRUE(r.nominally_stable);
  EXPECT_GE(r.robust_stability, peak * (1 - 1e-9));
  // Tracking at DC: |S(0)/b(0)| = (K / (K + kp)) / (0.032 / 0.232) (b is dimensionless).
  EXPECT_GE(r.tracking, (32.2 / (32.2 + 300.0)) / (0.032 / 0.232) * (1 - 1e-9));
  EXPECT_EQ(r.feasible, r.robust_stability <= 1.0 && r.tracking <= 1.0);
  // Too soft a slave loop cannot track: kp = 100 < ~200 N/m.
  EXPECT_GT(Evaluate(m, Gains{100.0, 4.0, 0.5, 0.2}).tracking, 1.0);
}

TEST(TwoPortTest, NominalStabilityFromTheClosedLoop) {
  const Model m = PhantomModel();
  // Huge force feedback destabilises the nominal loop.
  const Gains g{2000.0, 0.0, 50.0, 0.0};
  const RobustStabilityParts parts = ComputeRobustStabilityParts(m, g);
  bool any_rhp = false;
  for (const auto& r : parts.characteristic.Roots()) any_rhp = any_rhp || r.real() >= 0.0;
  EXPECT_EQ(parts.nominally_stable, !any_rhp);
  const Measures r = Evaluate(m, Gains{300.0, 4.0, 0.0, 0.0});
  EXPECT_TRUE(r.nominally_stable);
  EXPECT_NEAR(r.fidelity_worst, 0.0, 1e-300);  // no force feedback, nothing felt
}

TEST(TwoPortTest, GainValidation) {
  RTW_EXPECT_THROWS_MESSAGE(ValidateGains(Gains{-1, 0, 0, 0}), std::invalid_argument, "kp must be >= 0");
  RTW_EXPECT_THROWS_MESSAGE(ValidateGains(Gains{1, std::nan(""), 0, 0}), std::invalid_argument,
      "kd must be a finite number");
  RTW_EXPECT_THROWS_MESSAGE(ValidateGains(Gains{1, 0, 0, 1.5}), std::invalid_argument,
      "alpha must be in \\[0, 1\\]");
  EXPECT_EQ(ParseArchitecture("pff"), Architecture::kPff);
  EXPECT_FALSE(ParseArchitecture("pid").has_value());
}

TEST(TwoPortTest, UncertaintyBoundsAreChecked) {
  const Model m = PhantomModel();
  const BoundCheck b = CheckUncertaintyBounds(m, Gains{300.0, 4.0, 0.5, 0.0});
  EXPECT_GT(b.env_max_ratio, 0.0);
  EXPECT_GT(b.hop_max_ratio, 0.0);
  // Grid points violate the bound exactly when the largest ratio exceeds 1.
  EXPECT_EQ(b.env_violated_fraction > 0, b.env_max_ratio > 1.0);
  EXPECT_EQ(b.hop_violated_fraction > 0, b.hop_max_ratio > 1.0);
  // The stiffnesses where the ratios peak are SI, inside the model's sets (N/m).
  EXPECT_GE(b.hop_K, m.hop_K_min);
  EXPECT_LE(b.hop_K, m.hop_K_max);
  EXPECT_LE(b.env_K, m.env_K_check_max);
  // A tiny Delta cannot bound the environment variation.
  Model tiny = m;
  tiny.Delta.gain *= 1e-3;
  const BoundCheck t = CheckUncertaintyBounds(tiny, Gains{300.0, 4.0, 0.5, 0.0});
  EXPECT_GT(t.env_max_ratio, 1.0);
  EXPECT_GT(t.env_violated_fraction, 0.0);
  EXPECT_GT(t.env_max_ratio, b.env_max_ratio);  // the same variation over a 1000x smaller bound
}

TEST(TwoPortTest, SetsAndMeasuresAreSi) {
  const Model m = PhantomModel();
  const std::vector<double> k = FidelitySetStiffnesses(m);
  ASSERT_EQ(k.size(), 16u);
  EXPECT_DOUBLE_EQ(k.front(), 200.0);  // N/m (0.2 N/mm)
  EXPECT_NEAR(k.back(), 500.0, 1e-12);
  // The worst case of the fidelity set is one of its stiffnesses, in N/m.
  const Measures r = Evaluate(m, Gains{300.0, 4.0, 0.8, 0.5});
  EXPECT_NEAR(r.worst_K, 500.0, 1e-9);
  EXPECT_NEAR(r.fidelity_worst, Fidelity(m, Gains{300.0, 4.0, 0.8, 0.5}, Impedance{r.worst_K, m.fid_tau}),
              1e-12 * r.fidelity_worst);
  // The characteristic polynomial is (N/m)^3: its leading coefficient is
  // M_s (M_m) (M_s) kg^3 (Dn det of the closed loop).
  const RobustStabilityParts parts = ComputeRobustStabilityParts(m, Gains{300.0, 4.0, 0.8, 0.5});
  const auto& c = parts.characteristic.coefficients();
  EXPECT_NEAR(c.back(), m.slave.M * m.master.M * m.slave.M, 1e-12 * c.back());
}

}  // namespace
}  // namespace rtw::teleop
