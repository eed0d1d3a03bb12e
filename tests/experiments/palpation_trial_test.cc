// The palpation trial on the real scene (experiments/palpation_trial.h): short
// trials (the operator's timeline compressed to 2 s) that really step the
// MuJoCo gel through the stepping loop.
#include "rtwin/experiments/palpation_trial.h"

#include <cmath>

#include <gtest/gtest.h>

#include "rtwin/teleop/bilateral.h"
#include "rtwin/teleop/model.h"
#include "rtwin/twin/model.h"
#include "rtwin/twin/palpation.h"
#include "tests/experiments/designed_gains.h"

namespace rtw::experiments {
namespace {

const twin::PalpationScene& Scene() {
  static const twin::PalpationScene s =
      twin::LoadPalpationScene(twin::PalpationScenePath(std::string(RTW_SOURCE_DIR) + "/mjcf/rtw", 10));
  return s;
}

TrialOptions Short(teleop::ControllerKind k, const teleop::Gains& g, std::uint64_t seed) {
  TrialOptions o;
  o.controller = k;
  o.gains = g;
  o.seed = seed;
  o.op.t_free = 0.4;
  o.op.t_scan = 0.8;
  o.op.t_lift = 1.9;
  o.op.duration = 2.0;
  return o;
}

using testing::kPerr;
using testing::kPff;

TEST(PalpationTrial, ProbeTouchesTheGelStably) {
  const PalpationTrialResult r = RunPalpationTrial(Scene(), teleop::PhantomModel(), Short(teleop::ControllerKind::kProbe, {}, 1), true);
  const TrialMetrics& m = r.metrics;
  EXPECT_TRUE(m.stable()) << StopReasonText(m.run);
  EXPECT_NEAR(m.simulated, 2.0, 1e-6);
  ASSERT_EQ(r.samples.size(), 2000u);
  int contact = 0;
  for (const auto& s : r.samples) contact += s.contact;
  EXPECT_GT(contact, 500);  // the scan is in contact
  // The operator regulates the push toward its 1 N target.
  EXPECT_GT(m.mean_push, 0.3);
  EXPECT_LT(m.mean_push, 2.0);
  // The hand-held probe: the felt force is the environment's.
  EXPECT_NEAR(m.force_ratio, 1.0, 0.15);
  EXPECT_EQ(m.rod_side, Scene().gel.rod_side);
  EXPECT_NE(m.answer, 0);
  EXPECT_EQ(m.correct, m.answer == m.rod_side);
}

TEST(PalpationTrial, BilateralControllersTrackAndStayStable) {
  for (auto [k, g] : {std::pair{teleop::ControllerKind::kPerr, kPerr}, std::pair{teleop::ControllerKind::kPff, kPff}}) {
    const PalpationTrialResult r = RunPalpationTrial(Scene(), teleop::PhantomModel(), Short(k, g, 2), false);
    const TrialMetrics& m = r.metrics;
    EXPECT_TRUE(m.stable()) << teleop::ControllerName(k) << ": " << StopReasonText(m.run);
    EXPECT_TRUE(std::isfinite(m.free_rms_m));
    EXPECT_LT(m.free_rms_m, 0.015) << teleop::ControllerName(k);  // m
    EXPECT_GT(m.mean_push, 0.2) << teleop::ControllerName(k);
    EXPECT_EQ(m.unreachable_periods, 0) << teleop::ControllerName(k);
  }
}

// Contact stays on while the probe slides over the gel at 1 kHz: during the
// scan, wherever the force over the surrounding 21 ms exceeds 0.3 N, no step
// reads under 0.05 N (the gel's contact once dropped out for single steps,
// about one scan step in five, and made up for it with twice the force in the
// next; docs/palpation.md).
TEST(PalpationTrial, ContactHoldsWhileTheProbeSlides) {
  for (auto [k, g] : {std::pair{teleop::ControllerKind::kProbe, teleop::Gains{}}, std::pair{teleop::ControllerKind::kPerr, kPerr}}) {
    const PalpationTrialResult r = RunPalpationTrial(Scene(), teleop::PhantomModel(), Short(k, g, 4), true);
    ASSERT_TRUE(r.metrics.stable()) << teleop::ControllerName(k) << ": " << StopReasonText(r.metrics.run);
    const auto normal = [&](std::size_t i) { return r.samples[i].env_force.dot(Scene().gel.normal_W); };
    int loaded = 0, dropped = 0;
    for (std::size_t i = 10; i + 10 < r.samples.size(); ++i) {
      if (r.samples[i].phase != teleop::OperatorPhase::kScan) continue;
      double mean = 0;
      for (std::size_t j = i - 10; j <= i + 10; ++j) mean += normal(j) / 21;
      if (mean < 0.3) continue;
      ++loaded;
      if (normal(i) < 0.05) ++dropped;
    }
    std::printf("%s: %d of %d loaded scan steps under 0.05 N\n", teleop::ControllerName(k), dropped, loaded);
    EXPECT_GT(loaded, 500) << teleop::ControllerName(k);
    EXPECT_EQ(dropped, 0) << teleop::ControllerName(k);
  }
}

TEST(PalpationTrial, SeededRunsRepeat) {
  const TrialOptions o = Short(teleop::ControllerKind::kPff, kPff, 7);
  const PalpationTrialResult a = RunPalpationTrial(Scene(), teleop::PhantomModel(), o, false);
  const PalpationTrialResult b = RunPalpationTrial(Scene(), teleop::PhantomModel(), o, false);
  EXPECT_EQ(MetricsJson(a.metrics).dump(), MetricsJson(b.metrics).dump());
}

// The observer sees every step, with the period's sample and data it may
// copy (as the video does), and changes nothing.
TEST(PalpationTrial, ObserverSeesEveryStepAndChangesNothing) {
  const TrialOptions o = Short(teleop::ControllerKind::kPff, kPff, 9);
  const PalpationTrialResult plain = RunPalpationTrial(Scene(), teleop::PhantomModel(), o, true);
  int calls = 0;
  bool in_step = true;
  twin::DataPtr copy = twin::MakeData(Scene().model.get());
  const TrialObserver observer = [&](const mjData* d, const PalpationTrialController& c) {
    in_step = in_step && std::abs(c.last_sample().t - 1e-3 * calls) < 1e-9;
    mj_copyData(copy.get(), Scene().model.get(), d);
    ++calls;
  };
  const PalpationTrialResult watched = RunPalpationTrial(Scene(), teleop::PhantomModel(), o, true, observer);
  EXPECT_EQ(calls, static_cast<int>(plain.samples.size()));
  EXPECT_TRUE(in_step) << "last_sample() is not the step's period";
  EXPECT_EQ(MetricsJson(plain.metrics).dump(), MetricsJson(watched.metrics).dump());
  ASSERT_EQ(plain.samples.size(), watched.samples.size());
  for (std::size_t i = 0; i < plain.samples.size(); ++i) {
    ASSERT_EQ(plain.samples[i].tip, watched.samples[i].tip) << i;
    ASSERT_EQ(plain.samples[i].env_force, watched.samples[i].env_force) << i;
    ASSERT_EQ(plain.samples[i].hand_force, watched.samples[i].hand_force) << i;
  }
  EXPECT_GT(watched.observer_wall_seconds, 0.0);
}

TEST(PalpationTrial, UnstableRunIsStoppedAndReported) {
  // A force-feedback gain far beyond the stability bound: the run must stop
  // as unstable, not continue.
  teleop::Gains g = kPerr;
  g.kf = 60.0;
  const PalpationTrialResult r = RunPalpationTrial(Scene(), teleop::PhantomModel(), Short(teleop::ControllerKind::kPerr, g, 3), false);
  EXPECT_FALSE(r.metrics.stable());
  // Stopped by the trial's stop rule or by MuJoCo, with its reason, at the
  // time the loop stopped.
  EXPECT_NE(r.metrics.run.reason, twin::StopReason::kReachedEnd);
  EXPECT_FALSE(r.metrics.run.message.empty());
  EXPECT_FALSE(StopReasonText(r.metrics.run).empty());
  EXPECT_LT(r.metrics.simulated, 2.0);
  EXPECT_NEAR(r.metrics.run.time_s, r.metrics.simulated, 1e-9);
  EXPECT_EQ(r.metrics.answer, 0);
  EXPECT_FALSE(r.metrics.correct);
}

}  // namespace
}  // namespace rtw::experiments
