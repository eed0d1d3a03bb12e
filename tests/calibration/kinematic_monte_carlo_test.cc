// Monte Carlo recovery of the kinematic calibration (CTest label `long`):
// 100 synthetic recordings with independent perturbations, noise and
// outliers. Every identifiable parameter must lie within 3 sigma of the truth
// in >= 95% of the trials, and the reported 95% intervals must cover the
// truth in 90-99% of all (parameter, trial) pairs.
#include <algorithm>
#include <cstdio>
#include <cstdlib>

#include <gtest/gtest.h>

#include "tests/calibration/calibration_test_util.h"

namespace rtw::calibration {
namespace {

using testing::LoadTwin;
using testing::SynthFor;
using testing::ZScores;

TEST(KinematicMonteCarloTest, HundredSeedsRecoverTheTruthWithCalibratedUncertainty) {
  const char* env = std::getenv("RTW_MC_TRIALS");
  const int trials = env != nullptr ? std::atoi(env) : 100;
  const testing::Twin twin = LoadTwin();
  std::map<std::string, std::vector<double>> z;
  int outliers_total = 0, outliers_found = 0, false_alarms = 0;
  for (int seed = 1; seed <= trials; ++seed) {
    const SynthOptions so = SynthFor(twin, 1000 + seed, 300);
    const SynthResult synth = SynthesizeRecording(so);
    KinematicCalibrationOptions o;
    o.nominal = so.nominal;
    o.seed = seed;
    const KinematicCalibrationResult r = CalibrateKinematics(synth.recording, o);
    for (const auto& [name, v] : ZScores(r, synth.truth)) {
      z[name].insert(z[name].end(), v.begin(), v.end());
    }
    // Outliers: synthetic samples have no file line; compare by count.
    outliers_total += static_cast<int>(synth.outlier_samples.size());
    outliers_found += std::min<int>(r.outlier_lines.size(), synth.outlier_samples.size());
    false_alarms += std::max<int>(0, static_cast<int>(r.outlier_lines.size()) -
                                         static_cast<int>(synth.outlier_samples.size()));
  }
  int pairs = 0, covered = 0;
  for (const auto& [name, v] : z) {
    int within3 = 0, within95 = 0;
    for (double x : v) {
      within3 += std::abs(x) < 3.0;
      within95 += std::abs(x) < 1.959964;
    }
    pairs += static_cast<int>(v.size());
    covered += within95;
    const double f3 = static_cast<double>(within3) / v.size();
    std::printf("%-24s trials %3zu  |z|<3 %5.1f%%  95%%-coverage %5.1f%%\n", name.c_str(),
                v.size(), 100 * f3, 100.0 * within95 / v.size());
    EXPECT_GE(f3, 0.95) << name;
    EXPECT_GE(v.size(), static_cast<std::size_t>(trials)) << name << " not estimated every time";
  }
  const double coverage = static_cast<double>(covered) / pairs;
  std::printf("pooled 95%% coverage %.2f%% over %d (parameter, trial) pairs; outliers %d, "
              "flagged %d, extra flags %d\n",
              100 * coverage, pairs, outliers_total, outliers_found, false_alarms);
  EXPECT_GE(coverage, 0.90);
  EXPECT_LE(coverage, 0.99);
}

}  // namespace
}  // namespace rtw::calibration
