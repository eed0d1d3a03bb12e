// The model observers of the palpation 2AFC (docs/teleop.md, "Observers"):
// each reads one cue of the felt (master-side) scan, answers which half of
// the gel holds the rod (-1 or +1) from its own seeded perceptual noise, and
// gives its exact expected probability of a correct answer for that run
// (the same noise model integrated, no sampling), so that a study compares
// controllers on a continuous per-run statistic as well as on coin flips.
//
// - half-mean: the secant stiffness of each half (mean push over mean depth),
//   perceived with multiplicative Gaussian noise of sd weber/(sqrt 2 z_0.75)
//   (teleop::ObserverAnswer); the larger perceived half is the rod's.
// - local-peak: the binned secant-stiffness profile along the scan, each bin
//   perceived with the same multiplicative noise; the half with the largest
//   perceived bin is the rod's (a finger that looks for a lump).
// - compliance: the mean depth the hand reaches on each half at the
//   operator's regulated push, perceived with multiplicative noise of the
//   position Weber fraction; the half pressed less deep is the rod's.
// - ideal: a signal-known-exactly likelihood ratio on the felt force-depth
//   trace. Per half the felt push is modelled as a k_s xbar + k_d xtilde
//   (xbar the depth's moving mean over one palpation cycle, xtilde the
//   residual; a least-squares fit per half), the observer knows both halves'
//   models but not which half is which, and feels the push with white
//   Gaussian noise of sd sigma_f per 10 ms sample. Its P(correct) is
//   Phi(D / (2 sigma_f)), D^2 = sum (mu_true - mu_swapped)^2: the upper
//   bound of what the felt channel carries under that noise.
#ifndef RTW_EXPERIMENTS_PALPATION_OBSERVERS_H_
#define RTW_EXPERIMENTS_PALPATION_OBSERVERS_H_

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace rtw::experiments {

enum class ObserverKind { kHalfMean = 0, kLocalPeak = 1, kCompliance = 2, kIdeal = 3 };
inline constexpr int kObserverCount = 4;
inline constexpr std::array<ObserverKind, kObserverCount> kObservers = {
    ObserverKind::kHalfMean, ObserverKind::kLocalPeak, ObserverKind::kCompliance, ObserverKind::kIdeal};
const char* ObserverName(ObserverKind k);  // "half_mean", "local_peak", "compliance", "ideal"

struct ObserverSet {
  double weber = 0.22;           // stiffness Weber fraction (half-mean, local-peak)
  double position_weber = 0.15;  // depth Weber fraction (compliance)
  double ideal_force_sd = 0.5;   // N per 10 ms sample (ideal)
};

// sd of the multiplicative noise of a Weber fraction: a difference of one
// fraction is seen 75 % of the time.
double WeberSigma(double weber);

// One observer's verdict on one run.
struct ObserverVerdict {
  int answer = 0;  // -1, +1; 0 not answered (no cue)
  bool correct = false;
  double expected_correct = 0.5;  // exact P(correct) under the noise model
};

// Two cues a, b (half -1, half +1), the larger perceived one answered
// (`larger` false: the smaller), multiplicative noise sd `sigma`.
double ExpectedCorrectPair(double minus, double plus, double sigma, bool larger, int rod_side);
int AnswerPair(double minus, double plus, double sigma, bool larger, std::uint64_t seed);

// Bins of each half (any count, empty halves allowed); the half of the
// largest perceived bin answered.
double ExpectedCorrectPeak(const std::vector<double>& minus, const std::vector<double>& plus, double sigma,
                           int rod_side);
int AnswerPeak(const std::vector<double>& minus, const std::vector<double>& plus, double sigma, std::uint64_t seed);

// The ideal observer's trace: per sample the half (-1, +1), the felt push y
// (N) and the two regressors xbar, xtilde (m).
struct IdealTrace {
  std::vector<int> half;
  std::vector<double> y, xbar, xtilde;
};
struct IdealModel {
  double mu_diff_norm = 0;               // D, N
  std::vector<double> mu_true, mu_swap;  // N, per sample
};
// The per-half fits and the hypotheses' means (rod on `rod_side` is true).
IdealModel FitIdeal(const IdealTrace& trace, int rod_side);
double ExpectedCorrectIdeal(const IdealModel& m, double sigma_f);
// One noisy reading of the trace and the likelihood-ratio answer.
int AnswerIdeal(const IdealTrace& trace, const IdealModel& m, double sigma_f, int rod_side, std::uint64_t seed);

}  // namespace rtw::experiments

#endif  // RTW_EXPERIMENTS_PALPATION_OBSERVERS_H_
