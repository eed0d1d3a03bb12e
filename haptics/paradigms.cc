#include "rtwin/haptics/paradigms.h"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

#include "rtwin/src/base/errors.h"

namespace rtw::haptics {
namespace {

constexpr double kMaxHapticRateHz = 10000.0;
constexpr double kMaxPositionQuantumM = 0.01;  // 10 mm
constexpr double kMaxForceQuantumN = 10.0;
constexpr double kMaxParadigmSamples = 1e6;

constexpr double kA = 5.4398;  // mm/N
constexpr double kB = 0.1418;  // 1/N

double Quantise(double v, double q) { return q > 0 ? q * std::round(v / q) : v; }

void Require(bool ok, const std::string& field, const std::string& what) {
  if (!ok) throw OptionError(field, what);
}

}  // namespace

double SkinForce(double x_m) {
  const double x_mm = 1e3 * x_m;
  return x_mm / (kA - kB * x_mm);
}

double SkinStiffness(double x_m) {
  const double d = kA - kB * 1e3 * x_m;
  return 1e3 * kA / (d * d);
}

double SkinSingularity() { return 1e-3 * kA / kB; }

void ValidateParadigmOptions(const ParadigmOptions& o) {
  auto finite = [](double v) { return std::isfinite(v); };
  // The run keeps seven traces of duration x haptic rate samples and its lag
  // search correlates them at up to max_lag x haptic rate shifts: both rates
  // and the length are bounded (1e6 samples, 56 MB; 5e9 multiply-adds).
  Require(finite(o.haptic_rate_hz) && o.haptic_rate_hz > 0 && o.haptic_rate_hz <= kMaxHapticRateHz,
          "haptic_rate_hz", fmt::format("must be in (0, {:g}] Hz (got {:g})", kMaxHapticRateHz, o.haptic_rate_hz));
  Require(finite(o.model_rate_hz) && o.model_rate_hz > 0 && o.model_rate_hz <= o.haptic_rate_hz,
          "model_rate_hz", "must be in (0, haptic rate]");
  Require(finite(o.lpf_cutoff_hz) && o.lpf_cutoff_hz >= 0 && o.lpf_cutoff_hz < o.haptic_rate_hz / 2,
          "lpf_cutoff_hz", "must be in [0, haptic rate / 2)");
  // A quantum beyond the stimulus (under 34.5 mm) or the device's force
  // range (a Phantom's is under 10 N) quantises every sample to zero.
  Require(finite(o.position_quantum_m) && o.position_quantum_m >= 0 && o.position_quantum_m <= kMaxPositionQuantumM,
          "position_quantum_m", fmt::format("must be in [0, {:g}] m (got {:g})", kMaxPositionQuantumM, o.position_quantum_m));
  Require(finite(o.force_quantum_n) && o.force_quantum_n >= 0 && o.force_quantum_n <= kMaxForceQuantumN, "force_quantum_n",
          fmt::format("must be in [0, {:g}] N (got {:g})", kMaxForceQuantumN, o.force_quantum_n));
  Require(finite(o.offset_m) && finite(o.amplitude_m) && o.amplitude_m >= 0 &&
              o.offset_m - o.amplitude_m > 0,
          "amplitude_m", "the stimulus must keep contact (offset - amplitude > 0)");
  Require(o.offset_m + o.amplitude_m < 0.9 * SkinSingularity(), "offset_m",
          "offset + amplitude must stay below 90% of the skin law's singular indentation");
  Require(finite(o.frequency_hz) && o.frequency_hz > 0, "frequency_hz", "must be > 0");
  Require(finite(o.duration_s) && o.duration_s * o.haptic_rate_hz >= 10, "duration_s",
          "must cover at least 10 haptic samples");
  Require(o.duration_s * o.haptic_rate_hz <= kMaxParadigmSamples, "duration_s",
          fmt::format("duration x haptic rate must be at most {:.0e} samples (got {:.6g} s x {:.6g} Hz)",
                      kMaxParadigmSamples, o.duration_s, o.haptic_rate_hz));
  Require(finite(o.max_lag_s) && o.max_lag_s > 0, "max_lag_s", "must be > 0");
  // The front ends set no lag window: a run shorter than it is a too short
  // duration (the message named max_lag_s, an option no user has).
  Require(o.max_lag_s < o.duration_s, "duration_s",
          fmt::format("must be longer than the lag search window, {:g} s (got {:g} s)", o.max_lag_s, o.duration_s));
}

Butterworth2::Butterworth2(double cutoff_hz, double fs_hz) {
  const double k = std::tan(std::numbers::pi * cutoff_hz / fs_hz);
  const double q = std::numbers::sqrt2;
  const double norm = 1.0 / (1.0 + q * k + k * k);
  b0_ = k * k * norm;
  b1_ = 2.0 * b0_;
  b2_ = b0_;
  a1_ = 2.0 * (k * k - 1.0) * norm;
  a2_ = (1.0 - q * k + k * k) * norm;
}

double Butterworth2::Step(double u) {
  if (!started_) {  // unit DC gain: the steady state of a constant input
    x1_ = x2_ = y1_ = y2_ = u;
    started_ = true;
  }
  const double y = b0_ * u + b1_ * x1_ + b2_ * x2_ - a1_ * y1_ - a2_ * y2_;
  x2_ = x1_;
  x1_ = u;
  y2_ = y1_;
  y1_ = y;
  return y;
}

double SnrDb(const std::vector<double>& reference, const std::vector<double>& y) {
  if (reference.size() != y.size() || reference.empty()) {
    throw std::invalid_argument("SnrDb: signals of different or zero length");
  }
  double s = 0, n = 0;
  for (size_t i = 0; i < y.size(); ++i) {
    s += reference[i] * reference[i];
    n += (y[i] - reference[i]) * (y[i] - reference[i]);
  }
  if (n == 0) return INFINITY;
  return 10.0 * std::log10(s / n);
}

double LagSamples(const std::vector<double>& reference, const std::vector<double>& y,
                  int max_lag) {
  const int n = static_cast<int>(y.size());
  max_lag = std::max(1, std::min(max_lag, n / 2));
  // Pearson correlation of the same window of y, y[L..n), with the reference
  // shifted by each lag l: r[L-l..n-l).
  auto corr = [&](int lag) {
    const int len = n - max_lag;
    double sy = 0, sr = 0, syy = 0, srr = 0, syr = 0;
    for (int i = max_lag; i < n; ++i) {
      const double a = y[i], b = reference[i - lag];
      sy += a, sr += b, syy += a * a, srr += b * b, syr += a * b;
    }
    const double cov = syr - sy * sr / len;
    const double var = std::sqrt(std::max(0.0, syy - sy * sy / len) * std::max(0.0, srr - sr * sr / len));
    return var > 0 ? cov / var : 0.0;
  };
  std::vector<double> c(max_lag + 1);
  int best = 0;
  for (int l = 0; l <= max_lag; ++l) {
    c[l] = corr(l);
    if (c[l] > c[best]) best = l;
  }
  if (best == 0 || best == max_lag) return best;
  const double denom = c[best - 1] - 2 * c[best] + c[best + 1];
  if (denom >= 0) return best;
  return best + 0.5 * (c[best - 1] - c[best + 1]) / denom;
}

ParadigmRun RunParadigms(const ParadigmOptions& o) {
  ValidateParadigmOptions(o);
  const double dt = 1.0 / o.haptic_rate_hz;
  const int n = static_cast<int>(std::llround(o.duration_s * o.haptic_rate_hz));
  // Haptic samples per model update, rounded: the model updates on haptic ticks.
  const int per_update = std::max(1, static_cast<int>(std::llround(o.haptic_rate_hz / o.model_rate_hz)));
  const double cutoff = o.lpf_cutoff_hz > 0 ? o.lpf_cutoff_hz : o.model_rate_hz;

  ParadigmRun run;
  run.paradigms = {{"ideal", {}, 0, 0, 0}, {"zoh", {}, 0, 0, 0}, {"lpf", {}, 0, 0, 0},
                   {"local_tangent", {}, 0, 0, 0}};
  for (auto& p : run.paradigms) p.force_n.reserve(n);
  Butterworth2 lpf(cutoff, o.haptic_rate_hz);
  double x_model = 0, f_model = 0, k_model = 0;
  for (int i = 0; i < n; ++i) {
    const double t = i * dt;
    const double x = o.offset_m + o.amplitude_m * std::sin(2 * std::numbers::pi * o.frequency_hz * t);
    run.time_s.push_back(t);
    run.position_m.push_back(x);
    run.reference_force_n.push_back(SkinForce(x));
    const double xq = Quantise(x, o.position_quantum_m);  // measured position
    if (i % per_update == 0) {  // slow model update from the measurement
      x_model = xq;
      f_model = SkinForce(xq);
      k_model = SkinStiffness(xq);
    }
    const double f_ideal = SkinForce(xq);
    const double f_tangent = f_model + k_model * (xq - x_model);
    const double f_lpf = lpf.Step(f_model);
    const double q = o.force_quantum_n;
    run.paradigms[0].force_n.push_back(Quantise(f_ideal, q));
    run.paradigms[1].force_n.push_back(Quantise(f_model, q));
    run.paradigms[2].force_n.push_back(Quantise(f_lpf, q));
    run.paradigms[3].force_n.push_back(Quantise(f_tangent, q));
  }
  const int max_lag = static_cast<int>(std::llround(o.max_lag_s * o.haptic_rate_hz));
  for (auto& p : run.paradigms) {
    p.snr_db = SnrDb(run.reference_force_n, p.force_n);
    const double lag = LagSamples(run.reference_force_n, p.force_n, max_lag);
    p.lag_ms = 1e3 * lag * dt;
    const int shift = static_cast<int>(std::lround(lag));
    std::vector<double> r(run.reference_force_n.begin(), run.reference_force_n.end() - shift);
    std::vector<double> y(p.force_n.begin() + shift, p.force_n.end());
    p.snr_aligned_db = SnrDb(r, y);
  }
  return run;
}

}  // namespace rtw::haptics
