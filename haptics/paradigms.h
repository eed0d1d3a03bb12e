// The four haptic simulation paradigms of thesis 6.1 (Fig. 6.1, eqs. 6.1-6.4):
// a 1 kHz haptic loop over a nonlinear skin spring (6.5) whose model is updated
// at 1 kHz (ideal), or at a slow model rate with zero-order hold, with a
// low-pass filter after the hold, or with the local tangent between updates.
// Quantisation noise on the position measurement and on the force output.
// Signal-to-noise ratio and lag of each against the noise-free 1 kHz force.
#ifndef RTW_HAPTICS_PARADIGMS_H_
#define RTW_HAPTICS_PARADIGMS_H_

#include <string>
#include <vector>

namespace rtw::haptics {

// The thigh-skin force-deformation law (thesis 6.5, from its ref. [30]):
// f(x) = x / (5.4398 - 0.1418 x), x the indentation in mm, f in N. SI here:
// x in m, f in N. Valid for 0 <= x < 5.4398/0.1418 mm = 38.36 mm.
double SkinForce(double x_m);
// df/dx in N/m.
double SkinStiffness(double x_m);
// The indentation (m) at which the law diverges.
double SkinSingularity();

struct ParadigmOptions {
  double haptic_rate_hz = 1000.0;    // (0, 10 kHz]; duration x rate <= 1e6 samples
  double model_rate_hz = 10.0;       // slow model rate of zoh, lpf, local tangent
  double lpf_cutoff_hz = 0.0;        // 0: equal to model_rate_hz (thesis: 10 Hz)
  double position_quantum_m = 0.3e-3;  // Phantom 1.5 encoder step (thesis)
  double force_quantum_n = 0.07;       // Phantom 1.5 force DAC step (thesis)
  // Stimulus x(t) = offset + amplitude sin(2 pi f t): keeps contact when
  // amplitude < offset.
  double offset_m = 12e-3;
  double amplitude_m = 8e-3;
  double frequency_hz = 1.0;
  double duration_s = 5.0;
  double max_lag_s = 0.5;  // lag search window
};

// Throws std::invalid_argument naming the field when an option is out of range.
void ValidateParadigmOptions(const ParadigmOptions& o);

struct ParadigmResult {
  std::string name;      // ideal, zoh, lpf, local_tangent
  std::vector<double> force_n;  // at the haptic rate
  double snr_db = 0.0;   // against the noise-free ideal, no lag removed
  double snr_aligned_db = 0.0;  // after shifting by the lag
  double lag_ms = 0.0;   // delay that maximises the cross-correlation
};

struct ParadigmRun {
  std::vector<double> time_s, position_m, reference_force_n;
  std::vector<ParadigmResult> paradigms;  // ideal, zoh, lpf, local_tangent
};

ParadigmRun RunParadigms(const ParadigmOptions& o);

// Signal-to-noise ratio 10 log10(sum ref^2 / sum (y - ref)^2), dB.
double SnrDb(const std::vector<double>& reference, const std::vector<double>& y);
// Lag of y behind reference in samples (fractional: parabolic refinement of
// the cross-correlation peak over 0..max_lag samples, both mean-removed).
double LagSamples(const std::vector<double>& reference, const std::vector<double>& y,
                  int max_lag);

// Second-order Butterworth low-pass at the sample rate fs, bilinear transform
// with pre-warping; state starts at the steady state of the first input.
class Butterworth2 {
 public:
  Butterworth2(double cutoff_hz, double fs_hz);
  double Step(double u);
 private:
  double b0_, b1_, b2_, a1_, a2_;
  double x1_ = 0, x2_ = 0, y1_ = 0, y2_ = 0;
  bool started_ = false;
};

}  // namespace rtw::haptics

#endif  // RTW_HAPTICS_PARADIGMS_H_
