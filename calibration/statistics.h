// Small statistics helpers for calibration reports and outlier tests.
#ifndef RTW_CALIBRATION_STATISTICS_H_
#define RTW_CALIBRATION_STATISTICS_H_

namespace rtw::calibration {

// Quantile of the standard normal distribution (Acklam's rational
// approximation, relative error below 1.2e-9), 0 < p < 1.
double NormalQuantile(double p);

// Quantile of the chi-square distribution with k degrees of freedom
// (Wilson-Hilferty; within 1% for k >= 3 in the tails used here).
double ChiSquareQuantile(double p, int k);

}  // namespace rtw::calibration

#endif  // RTW_CALIBRATION_STATISTICS_H_
