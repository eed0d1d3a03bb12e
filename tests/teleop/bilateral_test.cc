// The pure models of the 3-axis teleoperator (teleop/bilateral.h): the
// master against eq. 4.47, encoder, force sensor, channel, clutch, observer,
// and each controller against its 1-DOF two-port in the linear limit.
#include "rtwin/teleop/bilateral.h"

#include <cmath>
#include <complex>
#include <numbers>

#include <gtest/gtest.h>

#include "tests/test_support.h"

#include "rtwin/control/state_space.h"
#include "rtwin/teleop/model.h"
#include "rtwin/teleop/two_port.h"

namespace rtw::teleop {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(MasterDevice, FrequencyResponseMatchesEq447) {
  const Model m = PhantomModel();
  MasterOptions o;
  const MasterDevice dev(m.master, 0.0, 0.0, o);
  const control::FrequencyResponse fr(dev.axes().discrete());
  for (double hz : {0.2, 1.0, 3.0, 10.0, 30.0, 60.0}) {
    const double w = 2.0 * kPi * hz;
    const std::complex<double> s(0.0, w);
    const std::complex<double> g = 1.0 / (m.master.M * s * s + m.master.B * s + m.master.K);
    const std::complex<double> gd = fr.AtFrequency(w)(0, 0);
    // A zero-order hold at T = 1 ms: G_d(e^{jwT}) = G(jw) e^{-jwT/2} to O((wT)^2).
    const double wt = w * o.period;
    EXPECT_NEAR(std::abs(gd) / std::abs(g), 1.0, 0.5 * wt * wt + 1e-6) << hz << " Hz";
    EXPECT_NEAR(std::arg(gd / g), -wt / 2.0, 0.2 * wt * wt + 1e-6) << hz << " Hz";
  }
}

TEST(MasterDevice, StepResponseExactAtSamples) {
  // ZOH is exact for a step: compare with the analytic step response of
  // M x'' + B x' + K x = F (underdamped for the Phantom).
  const Model m = PhantomModel();
  MasterOptions o;
  o.encoder_quantum = 0.0;
  MasterDevice dev(m.master, 0.0, 0.0, o);
  const double M = m.master.M, B = m.master.B, K = m.master.K, F = 0.1;
  const double wn = std::sqrt(K / M), z = B / (2.0 * std::sqrt(K * M));
  ASSERT_LT(z, 1.0);
  const double wd = wn * std::sqrt(1.0 - z * z);
  double worst = 0.0;
  for (int k = 1; k <= 1000; ++k) {
    dev.Step(Vec3(0.0, 0.0, F), Vec3::Zero());
    const double t = k * 1e-3;
    const double x = F / K * (1.0 - std::exp(-z * wn * t) * (std::cos(wd * t) + z * wn / wd * std::sin(wd * t)));
    worst = std::max(worst, std::abs(dev.position().z() - x));
  }
  EXPECT_LT(worst, 1e-9 * F / K);
}

TEST(MasterDevice, EncoderIsQuantised) {
  const Model m = PhantomModel();
  MasterDevice dev(m.master, 1510.0, 0.0219);  // SI: N/m
  for (int k = 0; k < 200; ++k) {
    dev.Step(Vec3(13.0, -20.0, 50.0), Vec3::Zero());  // N: tens of mm of deflection
    for (int i = 0; i < 3; ++i) {
      const double q = dev.Encoder()[i] / 3e-5;  // the 0.03 mm quantum, m
      EXPECT_NEAR(q, std::round(q), 1e-6);
      EXPECT_LE(std::abs(dev.Encoder()[i] - dev.position()[i]), 1.5e-5 + 1e-15);
    }
  }
}

TEST(MasterDevice, HandCouplingIsZhop) {
  // With the hand on it, the static deflection under F_h* is F/(K + k_hop) and
  // F_h = F_h* - k_hop x.
  const Model m = PhantomModel();
  MasterDevice dev(m.master, 1510.0, 0.0219);
  for (int k = 0; k < 3000; ++k) dev.Step(Vec3(0.0, 0.0, 1.0), Vec3::Zero());
  EXPECT_NEAR(dev.position().z(), 1.0 / (m.master.K + 1510.0), 1e-12);  // m: ~0.65 mm
  EXPECT_NEAR(dev.HandForce(Vec3(0.0, 0.0, 1.0)).z(), 1.0 - 1510.0 * dev.position().z(), 1e-9);
}

TEST(ForceSensor, DelayRateAndQuantisation) {
  ForceSensorOptions o;
  o.noise_sd = 0.0;
  ForceSensorModel s(o, 1);
  double first_change = -1.0;
  int updates = 0;
  Vec3 last = Vec3::Zero();
  for (int k = 0; k <= 1000; ++k) {
    const double t = k * 1e-3;
    const Vec3 f = t >= 0.1 ? Vec3(1.01, -0.3, 50.0 * t) : Vec3::Zero();
    const Vec3 y = s.Update(t, f);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(y[i] / 0.025, std::round(y[i] / 0.025), 1e-9);
    if (first_change < 0 && y.norm() > 0) first_change = t;
    if (t > 0.2 && y != last) ++updates;
    last = y;
  }
  // The step at 0.1 s is seen 6 ms later, plus at most one sampling period
  // (1/540 s) and one control tick.
  EXPECT_GE(first_change, 0.106 - 1e-9);
  EXPECT_LE(first_change, 0.106 + 1.0 / 540.0 + 1e-3 + 1e-9);
  EXPECT_NEAR(last.x(), 1.0, 1e-12);  // 1.01 quantised to 0.025
  // A ramp changes every sample: about 540 updates per second.
  EXPECT_NEAR(updates, 540 * 0.8, 3);
}

TEST(ForceSensor, NoiseIsSeeded) {
  ForceSensorOptions o;
  o.noise_sd = 0.05;
  ForceSensorModel a(o, 7), b(o, 7), c(o, 8);
  bool differs = false;
  for (int k = 0; k < 100; ++k) {
    const Vec3 ya = a.Update(k * 1e-3, Vec3(0.5, 0.5, 0.5));
    EXPECT_EQ(ya, b.Update(k * 1e-3, Vec3(0.5, 0.5, 0.5)));
    differs |= ya != c.Update(k * 1e-3, Vec3(0.5, 0.5, 0.5));
  }
  EXPECT_TRUE(differs);
}

TEST(Channel, DelayLossAndOrder) {
  Channel<double> ch({0.005, 0.0, 0.0}, 1);
  for (int k = 0; k < 50; ++k) {
    const double t = k * 1e-3;
    ch.Send(t, t);
    const double r = ch.Receive(t, -1.0);
    if (k < 5) {
      EXPECT_EQ(r, -1.0);
    } else {
      EXPECT_NEAR(r, t - 0.005, 1e-12);
    }
  }
  Channel<double> lossy({0.0, 0.0, 0.5}, 2);
  int received = 0;
  double last = -1.0;
  for (int k = 0; k < 4000; ++k) {
    lossy.Send(k, k);
    const double r = lossy.Receive(k, -1.0);
    if (r == k) ++received;
    EXPECT_LE(r, k);
    EXPECT_GE(r, last);  // holds the newest, never goes back
    last = r;
  }
  EXPECT_NEAR(received / 4000.0, 0.5, 0.05);
  Channel<double> jitter({0.002, 0.004, 0.0}, 3);
  last = -1.0;
  for (int k = 0; k < 1000; ++k) {
    const double t = k * 1e-3;
    jitter.Send(t, t);
    const double r = jitter.Receive(t, -1.0);
    EXPECT_GE(r, last);
    if (r >= 0) {
      EXPECT_GE(t - r, 0.002 - 1e-12);
    }
    last = r;
  }
  RTW_EXPECT_THROWS_MESSAGE(ValidateChannel({-1.0, 0.0, 0.0}), std::invalid_argument,
      "channel delay: must be a finite number >= 0 \\(got -1\\)");
  RTW_EXPECT_THROWS_MESSAGE(ValidateChannel({0.0, NAN, 0.0}), std::invalid_argument,
      "channel jitter: must be a finite number >= 0 \\(got nan\\)");
  RTW_EXPECT_THROWS_MESSAGE(ValidateChannel({0.0, 0.0, 1.0}), std::invalid_argument,
      "channel loss: must be in \\[0, 1\\) \\(got 1\\)");
}

TEST(Clutch, IndexingDoesNotJump) {
  Clutch c(2.0);
  c.Engage(Vec3(0, 0, 0), Vec3(100, 0, 0));
  EXPECT_TRUE(c.ToSlave(Vec3(1, 2, 3)).isApprox(Vec3(102, 4, 6)));
  c.Disengage(Vec3(5, 0, 0));
  EXPECT_TRUE(c.ToSlave(Vec3(-20, 0, 0)).isApprox(Vec3(110, 0, 0)));  // holds
  c.Engage(Vec3(-20, 0, 0), c.ToSlave(Vec3(-20, 0, 0)));
  EXPECT_TRUE(c.ToSlave(Vec3(-20, 0, 0)).isApprox(Vec3(110, 0, 0)));  // no jump
  EXPECT_TRUE(c.ToSlave(Vec3(-15, 0, 0)).isApprox(Vec3(120, 0, 0)));
  EXPECT_TRUE(c.ToMaster(Vec3(120, 0, 0)).isApprox(Vec3(-15, 0, 0)));
}

// Transmitted impedance F_h / x_m at `hz` of the discrete 3-axis
// teleoperator with an ideal slave (the robot tracks the command exactly) on
// the linear environment Z_e = K_e (tau_e s + 1), from a lock-in over whole
// periods of a sinusoidal hand force (no arm impedance).
std::complex<double> SimulatedZt(ControllerKind kind, const Gains& g, double hz, double ke, double tau_e) {
  const Model m = PhantomModel();
  BilateralOptions o;
  o.k_hop = 0.0;
  o.tau_hop = 0.0;
  o.master.encoder_quantum = 0.0;
  o.master.velocity_cutoff_hz = 0.0;
  Bilateral b(m, kind, g, o, 1);
  b.Reset(Vec3::Zero());
  const double T = 1e-3, w = 2.0 * kPi * hz;
  const int settle = static_cast<int>(std::ceil(6.0 * hz)) * static_cast<int>(std::round(1.0 / (hz * T)));
  const int periods = static_cast<int>(std::round(4.0 / (hz * T)));
  std::complex<double> xf = 0, ff = 0;
  for (int k = 0; k < settle + periods; ++k) {
    const double t = k * T;
    const Vec3 fh(0.0, 0.0, 0.2 * std::sin(w * t));
    const Vec3 fe = -ke * (b.slave_position() + tau_e * b.slave_velocity());
    const double xm = b.master_position().z();
    b.Step(t, fh, fe, fe);
    if (k >= settle) {
      const std::complex<double> e = std::exp(std::complex<double>(0.0, -w * t));
      xf += xm * e;
      ff += b.hand_force().z() * e;
    }
  }
  return ff / xf;
}

TEST(Bilateral, ReproducesTwoPortInLinearLimit) {
  const Model m = PhantomModel();
  const double ke = 350.0, tau_e = 0.05;  // N/m, s
  struct Case {
    ControllerKind kind;
    Gains g;
  };
  // Gains near the designs of docs/teleop.md (any stable gains would do).
  const Case cases[] = {{ControllerKind::kPerr, {201.3, 3.46, 0.737, 0.0}},
                        {ControllerKind::kKff, {201.6, 2.78, 0.693, 1.0}},
                        {ControllerKind::kPff, {201.3, 3.71, 0.700, 0.5}}};
  for (const Case& c : cases) {
    const HybridParameters h = ComputeHybrid(m, c.g);
    for (double hz : {0.5, 2.0, 5.0}) {
      const std::complex<double> s(0.0, 2.0 * kPi * hz);
      const std::complex<double> zt = TransmittedImpedance(h, ke * (tau_e * s + 1.0), s);
      const std::complex<double> zs = SimulatedZt(c.kind, c.g, hz, ke, tau_e);
      EXPECT_LT(std::abs(zs - zt) / std::abs(zt), 0.03)
          << ControllerName(c.kind) << " at " << hz << " Hz: simulated " << zs << ", two-port " << zt;
    }
  }
}

TEST(Bilateral, ProbeTransmitsTheEnvironment) {
  // The ideal teleoperator: Z_t = M s^2 + B s + Z_e (the probe and the tissue).
  const Model m = PhantomModel();
  for (double hz : {0.5, 2.0}) {
    const std::complex<double> s(0.0, 2.0 * kPi * hz);
    const std::complex<double> zt = m.master.M * s * s + m.master.B * s + 350.0 * (0.05 * s + 1.0);
    const std::complex<double> zs = SimulatedZt(ControllerKind::kProbe, {}, hz, 350.0, 0.05);
    EXPECT_LT(std::abs(zs - zt) / std::abs(zt), 0.03) << hz << " Hz: " << zs << " vs " << zt;
  }
}

TEST(Bilateral, DelayedChannelShiftsTheSlave) {
  const Model m = PhantomModel();
  BilateralOptions o;
  o.channel.delay = 0.02;
  Bilateral b(m, ControllerKind::kPerr, {200.0, 3.5, 0.7, 0.0}, o, 1);
  b.Reset(Vec3::Zero());
  double moved_at = -1.0;
  for (int k = 0; k < 100; ++k) {
    b.Step(k * 1e-3, Vec3(0.0, 0.0, 0.5), Vec3::Zero(), Vec3::Zero());
    if (moved_at < 0 && std::abs(b.slave_position().z()) > 1e-9) moved_at = k * 1e-3;  // m
  }
  EXPECT_GE(moved_at, 0.02 - 1e-9);
}

TEST(Bilateral, NamesAndGains) {
  EXPECT_EQ(ParseController("pff"), ControllerKind::kPff);
  EXPECT_EQ(ParseController("probe"), ControllerKind::kProbe);
  EXPECT_FALSE(ParseController("pid").has_value());
  EXPECT_EQ(ControllerArchitecture(ControllerKind::kKff), Architecture::kKff);
  RTW_EXPECT_THROWS_MESSAGE(ControllerArchitecture(ControllerKind::kProbe), std::invalid_argument,
      "the probe controller has no two-port architecture");
  RTW_EXPECT_THROWS_MESSAGE(Bilateral(PhantomModel(), ControllerKind::kPerr, {-1.0, 0.0, 0.0, 0.0}, {}, 1), std::invalid_argument,
      "kp must be >= 0");
}

TEST(Observer, WeberFractionGivesSeventyFivePercent) {
  ObserverOptions o;
  int correct_weber = 0, correct_big = 0, plus_equal = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    correct_weber += ObserverAnswer(o, 1.0, 1.0 + o.weber, i) == +1;
    correct_big += ObserverAnswer(o, 3.0, 1.0, i) == -1;
    plus_equal += ObserverAnswer(o, 1.0, 1.0, i) == +1;
  }
  // (1 + w) vs 1 with relative noise on both: close to 75 % (not exactly: the
  // noise scales with each stimulus).
  EXPECT_NEAR(correct_weber / double(n), 0.75, 0.04);
  EXPECT_GT(correct_big / double(n), 0.99);
  EXPECT_NEAR(plus_equal / double(n), 0.5, 0.04);
}

TEST(Operator, PhasesAndSeededTremor) {
  OperatorOptions o;
  ScanPlan p{Vec3(0, 0, 0.020), Vec3(0.010, 0.010, 0.020), Vec3(-0.050, 0, 0.010), Vec3(-0.050, 0, 0),
             Vec3(0.050, 0, 0)};  // m
  Operator a(o, p, 3), b(o, p, 3), c(o, p, 4);
  bool differs = false;
  for (int k = 0; k < 10000; ++k) {
    const double t = k * 1e-3;
    const Vec3 fa = a.IntentForce(t, Vec3::Zero());
    EXPECT_EQ(fa, b.IntentForce(t, Vec3::Zero()));
    differs |= fa != c.IntentForce(t, Vec3::Zero());
  }
  EXPECT_TRUE(differs);
  EXPECT_EQ(a.Phase(0.5), OperatorPhase::kFree);
  EXPECT_EQ(a.Phase(2.5), OperatorPhase::kApproach);
  EXPECT_EQ(a.Phase(5.0), OperatorPhase::kScan);
  EXPECT_EQ(a.Phase(9.9), OperatorPhase::kLift);
}

// The operator in SI: with nothing felt the force loop drives the intent to
// its deepest, 15 mm below the surface, and the palpation oscillation (0.8 mm)
// and tremor (0.03 mm) ride on it; the intent force is k_hop (N/m) times it.
TEST(Operator, ForceLoopDepthInMetres) {
  OperatorOptions o;
  o.noise_sd = 0.0;
  ScanPlan p{Vec3(0, 0, 0.020), Vec3(0.010, 0.010, 0.020), Vec3(-0.050, 0, 0.010), Vec3(-0.050, 0, 0),
             Vec3(0.050, 0, 0)};
  Operator op(o, p, 3);
  double lowest = 0.0, highest = -1.0;
  Vec3 f = Vec3::Zero();
  for (int k = 0; k < 9000; ++k) {
    const double t = k * 1e-3;
    f = op.IntentForce(t, Vec3::Zero());
    if (t > 6.0) {
      lowest = std::min(lowest, op.intent_position().z());
      highest = std::max(highest, op.intent_position().z());
    }
  }
  EXPECT_NEAR(lowest, -0.015 - 0.0008, 4e-5);
  EXPECT_NEAR(highest, -0.015 + 0.0008, 4e-5);
  EXPECT_LT(f.z(), -1510.0 * 0.014);  // N: the arm pulls ~22 N towards the deep intent
}

TEST(Slope, LeastSquares) {
  EXPECT_NEAR(Slope({0, 1, 2, 3}, {1, 3, 5, 7}), 2.0, 1e-12);
  EXPECT_EQ(Slope({1, 1, 1}, {1, 2, 3}), 0.0);
}

}  // namespace
}  // namespace rtw::teleop
