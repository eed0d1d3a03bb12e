#include "rtwin/experiments/palpation_observers.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace rtw::experiments {
namespace {

double Phi(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

// P(max of independent N(k_i, (sigma k_i)^2) <= x).
double MaxCdf(const std::vector<double>& k, double sigma, double x) {
  double p = 1.0;
  for (double v : k) {
    const double sd = sigma * std::abs(v);
    p *= sd > 0.0 ? Phi((x - v) / sd) : (x >= v ? 1.0 : 0.0);
  }
  return p;
}

}  // namespace

const char* ObserverName(ObserverKind k) {
  switch (k) {
    case ObserverKind::kHalfMean: return "half_mean";
    case ObserverKind::kLocalPeak: return "local_peak";
    case ObserverKind::kCompliance: return "compliance";
    case ObserverKind::kIdeal: return "ideal";
  }
  return "?";
}

double WeberSigma(double weber) {
  constexpr double kZ75 = 0.6744897501960817;  // the 75th percentile of N(0, 1)
  return weber / (std::sqrt(2.0) * kZ75);
}

double ExpectedCorrectPair(double minus, double plus, double sigma, bool larger, int rod_side) {
  // P(plus (1 + s n2) > minus (1 + s n1)) = Phi((plus - minus) / (s sqrt(plus^2 + minus^2))).
  const double sd = sigma * std::hypot(minus, plus);
  const double p_plus_larger = sd > 0.0 ? Phi((plus - minus) / sd) : (plus > minus ? 1.0 : 0.0);
  const double p_answer_plus = larger ? p_plus_larger : 1.0 - p_plus_larger;
  return rod_side > 0 ? p_answer_plus : 1.0 - p_answer_plus;
}

int AnswerPair(double minus, double plus, double sigma, bool larger, std::uint64_t seed) {
  // The draw order of teleop::ObserverAnswer (the half-mean answers stay as they were).
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  const double pm = minus * (1.0 + sigma * n(rng));
  const double pp = plus * (1.0 + sigma * n(rng));
  return (larger ? pp > pm : pp < pm) ? +1 : -1;
}

double ExpectedCorrectPeak(const std::vector<double>& minus, const std::vector<double>& plus, double sigma,
                           int rod_side) {
  if (minus.empty() && plus.empty()) return 0.5;
  if (minus.empty()) return rod_side > 0 ? 1.0 : 0.0;
  if (plus.empty()) return rod_side < 0 ? 1.0 : 0.0;
  const std::vector<double>& rod = rod_side > 0 ? plus : minus;
  const std::vector<double>& away = rod_side > 0 ? minus : plus;
  // P(max rod > max away) = integral of F_away dF_rod, on a grid that spans
  // every bin's distribution to 9 sd (midpoint rule on the Stieltjes sum).
  double lo = INFINITY, hi = -INFINITY;
  for (const auto* v : {&rod, &away}) {
    for (double k : *v) {
      const double sd = sigma * std::abs(k);
      lo = std::min(lo, k - 9.0 * sd);
      hi = std::max(hi, k + 9.0 * sd);
    }
  }
  if (!(hi > lo)) return 0.5;
  constexpr int kN = 20000;
  const double h = (hi - lo) / kN;
  double p = 0.0, f_prev = MaxCdf(rod, sigma, lo);
  for (int i = 1; i <= kN; ++i) {
    const double x = lo + i * h;
    const double f = MaxCdf(rod, sigma, x);
    p += (f - f_prev) * MaxCdf(away, sigma, x - 0.5 * h);
    f_prev = f;
  }
  return std::clamp(p, 0.0, 1.0);
}

int AnswerPeak(const std::vector<double>& minus, const std::vector<double>& plus, double sigma, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  double best = -INFINITY;
  int side = 0;
  for (int s : {-1, +1}) {
    for (double k : s < 0 ? minus : plus) {
      const double v = k * (1.0 + sigma * n(rng));
      if (v > best) {
        best = v;
        side = s;
      }
    }
  }
  return side;
}

IdealModel FitIdeal(const IdealTrace& t, int rod_side) {
  // Per half the two-regressor least-squares fit (no intercept: the secant
  // relation's zero is the master's neutral, the gel's surface).
  double theta[2][2] = {{0, 0}, {0, 0}};
  for (int h = 0; h < 2; ++h) {
    const int side = h == 0 ? -1 : +1;
    double a11 = 0, a12 = 0, a22 = 0, b1 = 0, b2 = 0;
    for (std::size_t i = 0; i < t.y.size(); ++i) {
      if (t.half[i] != side) continue;
      a11 += t.xbar[i] * t.xbar[i];
      a12 += t.xbar[i] * t.xtilde[i];
      a22 += t.xtilde[i] * t.xtilde[i];
      b1 += t.xbar[i] * t.y[i];
      b2 += t.xtilde[i] * t.y[i];
    }
    const double det = a11 * a22 - a12 * a12;
    if (std::abs(det) > 1e-30 * std::max(1e-300, a11 * a22)) {
      theta[h][0] = (b1 * a22 - b2 * a12) / det;
      theta[h][1] = (a11 * b2 - a12 * b1) / det;
    } else if (a11 > 0.0) {
      theta[h][0] = b1 / a11;
    }
  }
  (void)rod_side;  // the fitted models are the truth's; swapping them is the other hypothesis
  IdealModel m;
  m.mu_true.resize(t.y.size());
  m.mu_swap.resize(t.y.size());
  double d2 = 0.0;
  for (std::size_t i = 0; i < t.y.size(); ++i) {
    const int h = t.half[i] > 0 ? 1 : 0;
    m.mu_true[i] = theta[h][0] * t.xbar[i] + theta[h][1] * t.xtilde[i];
    m.mu_swap[i] = theta[1 - h][0] * t.xbar[i] + theta[1 - h][1] * t.xtilde[i];
    d2 += (m.mu_true[i] - m.mu_swap[i]) * (m.mu_true[i] - m.mu_swap[i]);
  }
  m.mu_diff_norm = std::sqrt(d2);
  return m;
}

double ExpectedCorrectIdeal(const IdealModel& m, double sigma_f) {
  // Lambda = sum (mu_T - mu_S)(2 f - mu_T - mu_S) / (2 s^2) with f = y + n:
  // the fit's residual is orthogonal to mu_T - mu_S, so the mean is
  // D^2 / (2 s^2) and the variance D^2 / s^2.
  if (m.mu_diff_norm <= 0.0) return 0.5;
  return Phi(m.mu_diff_norm / (2.0 * sigma_f));
}

int AnswerIdeal(const IdealTrace& t, const IdealModel& m, double sigma_f, int rod_side, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  double lambda = 0.0;
  for (std::size_t i = 0; i < t.y.size(); ++i) {
    const double f = t.y[i] + sigma_f * n(rng);
    lambda += (m.mu_true[i] - m.mu_swap[i]) * (2.0 * f - m.mu_true[i] - m.mu_swap[i]);
  }
  if (lambda == 0.0) return 0;
  return lambda > 0.0 ? rod_side : -rod_side;
}

}  // namespace rtw::experiments
