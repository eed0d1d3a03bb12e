// The multirate flex pad in the bilateral loop (experiments/teleop_multirate.h,
// experiments/virtual_tissue_trial.h): short trials (the operator's timeline
// compressed to 1.5 s) of the twin's probe arm on SteppingLoop, the pad
// stepped by MuJoCo at 1 kHz or at the model rate.
#include "rtwin/experiments/teleop_multirate.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "rtwin/experiments/virtual_tissue_trial.h"
#include "rtwin/teleop/bilateral.h"
#include "rtwin/teleop/model.h"
#include "rtwin/src/base/errors.h"
#include "tests/experiments/designed_gains.h"
#include "tests/test_support.h"

namespace rtw::experiments {
namespace {

const ProbeArmScene& Arm() {
  static const ProbeArmScene s =
      LoadProbeArmScene(std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/rtw_arm_probe.xml");
  return s;
}

TeleopMultirateOptions Short(teleop::ControllerKind controller) {
  TeleopMultirateOptions o;
  o.controller = controller;
  o.common.duration = 1.5;  // free 0.3 s, approach 0.15 s, scan 0.975 s, lift 0.075 s
  o.arm_xml = Arm().path;
  return o;
}

VirtualTissueTrialResult Reference(const VirtualTissueTrialOptions& v) {
  FlexPadEnvironment pad(FlexPadOptions{}, 1000.0);
  return RunVirtualTissueTrial(Arm(), teleop::PhantomModel(), &pad, v);
}

// Every controller, with teleop run's default (designed) gains, presses on
// and strokes the pad stepped at 1 kHz without going unstable, and the
// operator's push reaches the pad.
class TeleopOnThePad : public ::testing::TestWithParam<const char*> {};

TEST_P(TeleopOnThePad, StableAtTheReferenceRate) {
  const VirtualTissueTrialOptions v = MakeTeleopTrialOptions(Short(*teleop::ParseController(GetParam())));
  const VirtualTissueTrialResult r = Reference(v);
  EXPECT_TRUE(r.stable()) << StopReasonText(r.run);
  EXPECT_NEAR(r.simulated, 1.5, 1e-6);
  ASSERT_EQ(r.samples.size(), 1500u);
  EXPECT_EQ(r.unreachable_periods, 0);
  int contact = 0;
  double push = 0, env = 0, depth_max = 0;
  for (const auto& s : r.samples) {
    if (s.phase != teleop::OperatorPhase::kScan) continue;
    contact += s.contact;
    push += -s.hand_force.z();
    env += s.env_force.z();
    depth_max = std::max(depth_max, r.p_WoSurface_W.z() - s.tip.z());
  }
  EXPECT_GT(contact, 800) << "the scan is in contact";  // of 975 periods
  EXPECT_GT(env / contact, 0.2);       // N: the pad pushes back
  EXPECT_LT(env / contact, 2.0);
  EXPECT_GT(push / contact, 0.1);      // the hand feels it
  EXPECT_LT(depth_max, 0.008);         // within the 10 mm pad
  // The slave's tip follows its command (stiff position servo).
  double err = 0;
  for (const auto& s : r.samples) err = std::max(err, (s.tip - s.command).norm());
  EXPECT_LT(err, 0.003);
}

INSTANTIATE_TEST_SUITE_P(Controllers, TeleopOnThePad, ::testing::Values("perr", "kff", "pff", "probe"));

// The hand-held probe feels the pad's force itself: the felt push follows
// F_e (the probe's mass and damping between them).
TEST(TeleopMultirate, ProbeFeelsThePadForce) {
  TeleopMultirateOptions o = Short(teleop::ControllerKind::kProbe);
  const VirtualTissueTrialOptions v = MakeTeleopTrialOptions(o);
  const VirtualTissueTrialResult r = Reference(v);
  ASSERT_TRUE(r.stable()) << StopReasonText(r.run);
  double push = 0, env = 0;
  for (const auto& s : r.samples) {
    if (s.phase != teleop::OperatorPhase::kScan) continue;
    push += -s.hand_force.z();
    env += s.env_force.z();
  }
  EXPECT_NEAR(push / env, 1.0, 0.15);
}

using testing::kPff;

TeleopMultirateOptions ShortPff() {
  TeleopMultirateOptions o = Short(teleop::ControllerKind::kPff);
  o.gains = kPff;
  return o;
}

// The master feels the multirate model converge to the reference as the
// model rate rises (local tangent, P+FF: the felt push's SNR at 100 Hz above
// 10 Hz, the probe's path closer to the reference's).
TEST(TeleopMultirate, FeltForceConvergesWithTheModelRate) {
  const VirtualTissueTrialOptions v = MakeTeleopTrialOptions(ShortPff());
  const VirtualTissueTrialResult ref = Reference(v);
  ASSERT_TRUE(ref.stable()) << StopReasonText(ref.run);
  auto run = [&](double rate) {
    FlexPadEnvironment pad(FlexPadOptions{}, 1000.0, rate, haptics::MultirateParadigm::kLocal);
    const auto r = RunVirtualTissueTrial(Arm(), teleop::PhantomModel(), &pad, v);
    return std::pair{r, CompareWithReference(ref, r, v.op.t_free, v.op.t_lift, 1e-3)};
  };
  const auto [r10, a10] = run(10);
  const auto [r100, a100] = run(100);
  EXPECT_TRUE(r100.stable()) << StopReasonText(r100.run);
  EXPECT_GT(a100.felt_snr_db, a10.felt_snr_db + 3.0);
  EXPECT_GT(a100.felt_snr_db, 10.0);
  EXPECT_LT(a100.tip_rms_mm, a10.tip_rms_mm);
  EXPECT_GT(a100.samples, 1000);
}

// The held force lags the reference where the local tangent does not: the
// 10 Hz model stepped along the reference run's tip path (the force the
// master would be shown there).
TEST(TeleopMultirate, HoldLagsWhereTheLocalTangentDoesNot) {
  const VirtualTissueTrialOptions v = MakeTeleopTrialOptions(ShortPff());
  const VirtualTissueTrialResult ref = Reference(v);
  ASSERT_TRUE(ref.stable()) << StopReasonText(ref.run);
  auto lag = [&](haptics::MultirateParadigm p) {
    FlexPadEnvironment model(FlexPadOptions{}, 1000.0, 10.0, p);
    return OpenLoopAgreement(ref, v.op.t_free, v.op.t_lift, 1e-3, &model).second;
  };
  const double zoh = lag(haptics::MultirateParadigm::kZoh), local = lag(haptics::MultirateParadigm::kLocal);
  EXPECT_GT(zoh, 20.0);  // about half the 100 ms hold
  EXPECT_GT(zoh, local + 15.0);
}

// Thesis 6.5: the low-order model at the haptic rate stabilises the slow
// loop. At 20 Hz the P+FF loop on the held force cycles (docs/haptics.md);
// the reduced model of the 1 kHz pad, linearised once at the first contact,
// keeps it close to the reference.
TEST(TeleopMultirate, ReducedModelStabilisesTheSlowLoop) {
  TeleopMultirateOptions o = Short(teleop::ControllerKind::kPff);  // the designed gains, as the CLI
  o.common.duration = 3.0;                   // a scan of 2 s: the cycle needs time to build
  const VirtualTissueTrialOptions v = MakeTeleopTrialOptions(o);
  const VirtualTissueTrialResult ref = Reference(v);
  ASSERT_TRUE(ref.stable()) << StopReasonText(ref.run);
  FlexReducedOptions once;
  once.relinearize_every = 0;
  auto run = [&](haptics::MultirateParadigm p) {
    FlexPadEnvironment pad(FlexPadOptions{}, 1000.0, 20.0, p, once);
    const auto r = RunVirtualTissueTrial(Arm(), teleop::PhantomModel(), &pad, v);
    return std::pair{r, CompareWithReference(ref, r, v.op.t_free, v.op.t_lift, 1e-3)};
  };
  const auto [zoh, az] = run(haptics::MultirateParadigm::kZoh);
  const auto [red, ar] = run(haptics::MultirateParadigm::kReduced);
  std::printf("20 Hz: zoh felt %.2f dB, tip rms %.2f mm; reduced felt %.2f dB, tip rms %.2f mm\n", az.felt_snr_db,
              az.tip_rms_mm, ar.felt_snr_db, ar.tip_rms_mm);
  EXPECT_TRUE(red.stable()) << StopReasonText(red.run);
  EXPECT_GT(ar.felt_snr_db, az.felt_snr_db + 3.0);
  EXPECT_LT(ar.tip_rms_mm, az.tip_rms_mm);
}

// The same options give the same trial, sample for sample.
TEST(TeleopMultirate, SeededRunsRepeat) {
  TeleopMultirateOptions o = Short(teleop::ControllerKind::kPerr);
  o.common.duration = 1.0;
  const VirtualTissueTrialOptions v = MakeTeleopTrialOptions(o);
  auto once = [&] {
    FlexPadEnvironment pad(FlexPadOptions{}, 1000.0, 20.0, haptics::MultirateParadigm::kZoh);
    return RunVirtualTissueTrial(Arm(), teleop::PhantomModel(), &pad, v);
  };
  const auto a = once(), b = once();
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t i = 0; i < a.samples.size(); ++i) {
    ASSERT_EQ(a.samples[i].tip, b.samples[i].tip) << i;
    ASSERT_EQ(a.samples[i].hand_force, b.samples[i].hand_force) << i;
  }
}

TEST(TeleopMultirate, OptionErrorsNameTheField) {
  TeleopMultirateOptions o = Short(teleop::ControllerKind::kPff);
  EXPECT_NO_THROW(CheckTeleopMultirateOptions(o));
  o.paradigms = {haptics::MultirateParadigm::kReduced};
  EXPECT_NO_THROW(CheckTeleopMultirateOptions(o));
  o.paradigms.clear();
  RTW_EXPECT_THROWS_MESSAGE(CheckTeleopMultirateOptions(o), OptionError, "^paradigm: no paradigm given$");
  o = Short(teleop::ControllerKind::kPff);
  o.reduced.relinearize_every = -2;
  RTW_EXPECT_THROWS_MESSAGE(CheckTeleopMultirateOptions(o), OptionError,
                            "^relinearize_every: must be >= 0, 0: once \\(got -2\\)$");
  o = Short(teleop::ControllerKind::kPff);
  o.model_rate_hz = 0.5;
  RTW_EXPECT_THROWS_MESSAGE(CheckTeleopMultirateOptions(o), OptionError,
                            "^model_rate: must be in \\[1, 1000\\] Hz, the haptic rate at most \\(got 0.5\\)$");
  o = Short(teleop::ControllerKind::kPff);
  o.stroke_half_length_m = 0.008;  // + 5 mm radius beyond the 12 mm half side
  RTW_EXPECT_THROWS_MESSAGE(CheckTeleopMultirateOptions(o), OptionError,
                            "^stroke: must be >= 0 m and keep the probe inside the pad");
  o = Short(teleop::ControllerKind::kPff);
  o.common.delay_ms = -1;  // the shared options name their field
  RTW_EXPECT_THROWS_MESSAGE(CheckTeleopMultirateOptions(o), OptionError, "^delay_ms: ");
  o = Short(teleop::ControllerKind::kPff);
  o.pad.cells = 1;
  RTW_EXPECT_THROWS_MESSAGE(CheckTeleopMultirateOptions(o), OptionError, "^cells: must be in \\[2, 16\\] \\(got 1\\)$");
}

// The arm loaded by the pad's force: the servo holds the probe near its
// command, and without the load the tip sits on the command as in free space.
TEST(TeleopMultirate, PadForceLoadsTheArm) {
  TeleopMultirateOptions o = Short(teleop::ControllerKind::kProbe);
  o.common.duration = 1.0;
  VirtualTissueTrialOptions v = MakeTeleopTrialOptions(o);
  auto lag = [&](bool load) {
    v.load_arm = load;
    FlexPadEnvironment pad(FlexPadOptions{}, 1000.0, 50.0, haptics::MultirateParadigm::kZoh);
    const auto r = RunVirtualTissueTrial(Arm(), teleop::PhantomModel(), &pad, v);
    double up = 0;  // mean tip-above-command in contact (the load pushes the probe up)
    int n = 0;
    for (const auto& s : r.samples) {
      if (!s.contact || s.phase != teleop::OperatorPhase::kScan) continue;
      up += s.tip.z() - s.command.z();
      ++n;
    }
    return n ? up / n : NAN;
  };
  const double loaded = lag(true), free = lag(false);
  EXPECT_GT(loaded - free, 2e-6);  // m: about 8 um at 0.4 N (the servo is stiff)
  EXPECT_LT(loaded, 0.002);
}

}  // namespace
}  // namespace rtw::experiments
