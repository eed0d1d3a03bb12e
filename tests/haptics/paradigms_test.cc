#include "rtwin/haptics/paradigms.h"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "tests/test_support.h"

namespace rtw::haptics {
namespace {

const ParadigmResult& Get(const ParadigmRun& r, const std::string& name) {
  for (const auto& p : r.paradigms)
    if (p.name == name) return p;
  throw std::out_of_range(name);
}

TEST(SkinSpring, LawAndTangent) {
  EXPECT_NEAR(SkinForce(1e-3), 1.0 / (5.4398 - 0.1418), 1e-12);
  EXPECT_DOUBLE_EQ(SkinForce(0), 0.0);
  for (double x : {1e-3, 10e-3, 25e-3}) {
    const double h = 1e-7;
    EXPECT_NEAR(SkinStiffness(x), (SkinForce(x + h) - SkinForce(x - h)) / (2 * h), 1e-4 * SkinStiffness(x));
  }
  EXPECT_NEAR(SkinSingularity(), 38.3626e-3, 1e-6);
}

TEST(Butterworth2, UnitDcGainAndHalfPowerAtCutoff) {
  const double fs = 1000, fc = 10;
  Butterworth2 f(fc, fs);
  double y = 0;
  f.Step(0.0);
  for (int i = 0; i < 5000; ++i) y = f.Step(1.0);
  EXPECT_NEAR(y, 1.0, 1e-9);
  Butterworth2 g(fc, fs);
  double peak = 0;
  for (int i = 0; i < 20000; ++i) {
    const double out = g.Step(std::sin(2 * std::numbers::pi * fc * i / fs));
    if (i > 10000) peak = std::max(peak, std::abs(out));
  }
  EXPECT_NEAR(peak, std::sqrt(0.5), 0.01);
}

TEST(LagSamples, RecoversAShift) {
  std::vector<double> r, y;
  for (int i = 0; i < 4000; ++i) {
    r.push_back(std::sin(2 * std::numbers::pi * i / 1000.0));
    y.push_back(std::sin(2 * std::numbers::pi * (i - 37.3) / 1000.0));
  }
  EXPECT_NEAR(LagSamples(r, y, 200), 37.3, 0.05);
  EXPECT_NEAR(LagSamples(r, r, 200), 0.0, 1e-9);
  EXPECT_TRUE(std::isinf(SnrDb(r, r)));
}

TEST(Paradigms, NoiseFreeIdealIsExact) {
  ParadigmOptions o;
  o.position_quantum_m = 0;
  o.force_quantum_n = 0;
  const ParadigmRun r = RunParadigms(o);
  EXPECT_TRUE(std::isinf(Get(r, "ideal").snr_db));
  EXPECT_NEAR(Get(r, "ideal").lag_ms, 0.0, 1e-9);
  // Zero-order hold of a 10 Hz model lags by about half its period (50 ms).
  EXPECT_NEAR(Get(r, "zoh").lag_ms, 50.0, 3.0);
}

TEST(Paradigms, OrderingOfTheThesisComparison) {
  const ParadigmRun r = RunParadigms(ParadigmOptions{});
  const auto &ideal = Get(r, "ideal"), &zoh = Get(r, "zoh"), &lpf = Get(r, "lpf"),
             &tangent = Get(r, "local_tangent");
  EXPECT_GT(ideal.snr_db, tangent.snr_db);
  EXPECT_GT(tangent.snr_db, zoh.snr_db + 6.0);
  EXPECT_GT(tangent.snr_db, lpf.snr_db + 6.0);
  EXPECT_LT(std::abs(ideal.lag_ms), 2.0);
  EXPECT_LT(std::abs(tangent.lag_ms), 5.0);
  EXPECT_GT(lpf.lag_ms, zoh.lag_ms);
  // The low-pass removes the hold's steps: after aligning, it is closer.
  EXPECT_GT(lpf.snr_aligned_db, zoh.snr_aligned_db);
  ASSERT_EQ(r.time_s.size(), 5000u);
  for (const auto& p : r.paradigms) ASSERT_EQ(p.force_n.size(), r.time_s.size());
}

TEST(Paradigms, FasterModelIsBetter) {
  ParadigmOptions slow, fast;
  fast.model_rate_hz = 100;
  EXPECT_GT(Get(RunParadigms(fast), "zoh").snr_db, Get(RunParadigms(slow), "zoh").snr_db + 10);
}

TEST(Paradigms, RejectsBadOptions) {
  ParadigmOptions o;
  o.model_rate_hz = 2000;
  RTW_EXPECT_THROWS_MESSAGE(RunParadigms(o), std::invalid_argument, "model_rate_hz");
  o = {};
  o.amplitude_m = 20e-3;  // loses contact
  RTW_EXPECT_THROWS_MESSAGE(RunParadigms(o), std::invalid_argument,
      "amplitude_m: the stimulus must keep contact \\(offset - amplitude > 0\\)");
  o = {};
  o.haptic_rate_hz = 1e9;  // would hold gigabytes of traces
  RTW_EXPECT_THROWS_MESSAGE(RunParadigms(o), std::invalid_argument,
      testing::Exactly("haptic_rate_hz: must be in (0, 10000] Hz (got 1e+09)"));
  o = {};
  o.duration_s = 1e4;
  RTW_EXPECT_THROWS_MESSAGE(RunParadigms(o), std::invalid_argument,
      "^duration_s: duration x haptic rate must be at most 1e\\+06 samples");
  o = {};
  o.offset_m = NAN;
  RTW_EXPECT_THROWS_MESSAGE(RunParadigms(o), std::invalid_argument,
      "amplitude_m: the stimulus must keep contact \\(offset - amplitude > 0\\)");
}

}  // namespace
}  // namespace rtw::haptics
