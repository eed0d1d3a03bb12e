#include "rtwin/control/norms.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "rtwin/control/lyapunov.h"

namespace rtw::control {

HinfResult HinfNorm(const StateSpace& g, const HinfOptions& opt) {
  if (g.discrete()) throw std::invalid_argument("HinfNorm: continuous-time systems only");
  HinfResult r;
  const double inf = std::numeric_limits<double>::infinity();
  const int n = g.states();
  const double sigma_d = g.D.size() == 0 ? 0.0 : Eigen::JacobiSVD<Eigen::MatrixXd>(g.D).singularValues()(0);
  if (n == 0) {
    r.norm = sigma_d;
    r.peak_frequency = 0.0;
    return r;
  }
  const Eigen::VectorXcd poles = BlockEigenvalues(g.A);  // O(n) in modal coordinates
  for (const auto& p : poles) {
    if (!(p.real() < 0.0)) {
      r.norm = inf;
      r.peak_frequency = std::abs(p.imag());
      return r;
    }
  }
  const FrequencyResponse fr(g);
  // Initial lower bound: w = 0, w -> inf, and the frequencies of the poles
  // (Bruinsma-Steinbuch: the pole with the largest |Im/Re| / |p| first).
  double lb = sigma_d, w_peak = inf;
  auto probe = [&](double w) {
    const double s = fr.MaxSingularValue(w);
    if (s > lb) {
      lb = s;
      w_peak = w;
    }
    return s;
  };
  // A local maximum of sigma(w) in [a, b] by golden-section search. An
  // evaluation costs O(n^2) (Hessenberg form), a Hamiltonian eigenvalue
  // problem O((2n)^3): a lower bound at a peak to full precision saves the
  // level-set iterations that would otherwise creep up to it (lightly damped
  // tissue modes have sharp peaks).
  auto refine = [&](double a, double b) {
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    double x1 = b - g * (b - a), x2 = a + g * (b - a);
    double f1 = probe(x1), f2 = probe(x2);
    for (int k = 0; k < 80 && b - a > 1e-10 * std::max(b, 1e-300); ++k) {
      if (f1 < f2) {
        a = x1;
        x1 = x2;
        f1 = f2;
        x2 = a + g * (b - a);
        f2 = probe(x2);
      } else {
        b = x2;
        x2 = x1;
        f2 = f1;
        x1 = b - g * (b - a);
        f1 = probe(x1);
      }
    }
  };
  probe(0.0);
  struct Candidate {
    double score, w, half_width, sigma = 0.0;
  };
  std::vector<Candidate> cand;
  for (const auto& p : poles) {
    if (p.imag() < 0.0) continue;
    cand.push_back({std::abs(p.imag() / p.real()) / std::max(std::abs(p), 1e-300), std::abs(p),
                    std::abs(p.real())});
  }
  std::sort(cand.begin(), cand.end(), [](auto& a, auto& b) { return a.score > b.score; });
  // Every resonance up to a few hundred: a probe is far cheaper than one more
  // Hamiltonian iteration.
  const size_t probes = std::min<size_t>(cand.size(), 400);
  for (size_t i = 0; i < probes; ++i) cand[i].sigma = probe(cand[i].w);
  // The best few resonances, each searched over its half-power band and more.
  std::sort(cand.begin(), cand.begin() + probes,
            [](auto& a, auto& b) { return a.sigma > b.sigma; });
  for (size_t i = 0; i < std::min<size_t>(probes, 5); ++i) {
    if (cand[i].sigma <= 0.0) continue;
    refine(std::max(0.0, cand[i].w - 3.0 * cand[i].half_width), cand[i].w + 3.0 * cand[i].half_width);
  }
  if (lb == 0.0) {
    probe(1.0);
    for (const auto& p : poles) probe(std::abs(p) + 1.0);
  }
  if (lb == 0.0) {
    // A rational G that vanishes at all these points is zero.
    r.norm = 0.0;
    r.peak_frequency = 0.0;
    return r;
  }
  const Eigen::MatrixXd& A = g.A;
  const Eigen::MatrixXd& B = g.B;
  const Eigen::MatrixXd& C = g.C;
  const Eigen::MatrixXd& D = g.D;
  const int m = g.inputs();
  for (r.iterations = 1; r.iterations <= opt.max_iterations; ++r.iterations) {
    const double gamma = (1.0 + 2.0 * opt.tolerance) * lb;
    // Hamiltonian (Zhou-Doyle-Glover, Lemma 4.7), R = gamma^2 I - D'D.
    const Eigen::MatrixXd R = gamma * gamma * Eigen::MatrixXd::Identity(m, m) - D.transpose() * D;
    const Eigen::LLT<Eigen::MatrixXd> rl(R);
    const Eigen::MatrixXd rinv_dtc = rl.solve(D.transpose() * C);
    const Eigen::MatrixXd rinv_bt = rl.solve(B.transpose());
    const Eigen::MatrixXd a11 = A + B * rinv_dtc;
    Eigen::MatrixXd h(2 * n, 2 * n);
    h.topLeftCorner(n, n) = a11;
    h.topRightCorner(n, n) = B * rinv_bt;
    h.bottomLeftCorner(n, n) =
        -(C.transpose() * C + C.transpose() * D * rl.solve(D.transpose() * C));
    h.bottomRightCorner(n, n) = -a11.transpose();
    const Eigen::VectorXcd ev = Eigenvalues(h);
    std::vector<double> ws;
    for (const auto& e : ev) {
      if (e.imag() >= 0.0 && std::abs(e.real()) <= opt.imaginary_tolerance * std::max(1.0, std::abs(e))) {
        ws.push_back(e.imag());
      }
    }
    if (ws.empty()) break;
    std::sort(ws.begin(), ws.end());
    // Candidates and midpoints between consecutive ones; then the intervals
    // above gamma with the highest midpoints searched for their peaks.
    std::vector<std::pair<double, size_t>> above;  // (sigma at the midpoint, i)
    for (size_t i = 0; i < ws.size(); ++i) {
      probe(ws[i]);
      if (i + 1 < ws.size()) {
        const double mid = (ws[i] > 0.0) ? std::sqrt(ws[i] * ws[i + 1]) : 0.5 * (ws[i] + ws[i + 1]);
        const double s = std::max(probe(mid), probe(0.5 * (ws[i] + ws[i + 1])));
        if (s > gamma) above.push_back({s, i});
      }
    }
    std::sort(above.begin(), above.end(), [](auto& a, auto& b) { return a.first > b.first; });
    for (size_t k = 0; k < std::min<size_t>(above.size(), 3); ++k) {
      refine(ws[above[k].second], ws[above[k].second + 1]);
    }
    if (lb <= gamma * (1.0 + opt.tolerance)) break;  // no midpoint above gamma: the bound stalls
  }
  r.norm = lb;
  r.peak_frequency = w_peak;
  return r;
}

double H2Norm(const StateSpace& g) {
  const double inf = std::numeric_limits<double>::infinity();
  if (g.states() == 0) {
    return g.discrete() ? g.D.norm() : (g.D.isZero(0.0) ? 0.0 : inf);
  }
  if (!IsStable(g)) return inf;
  if (g.discrete()) {
    const Eigen::MatrixXd p = DiscreteLyapunov(g.A, g.B * g.B.transpose());
    return std::sqrt(std::max(0.0, (g.C * p * g.C.transpose() + g.D * g.D.transpose()).trace()));
  }
  if (!g.D.isZero(0.0)) return inf;
  const Eigen::MatrixXd p = ContinuousLyapunov(g.A, g.B * g.B.transpose());
  return std::sqrt(std::max(0.0, (g.C * p * g.C.transpose()).trace()));
}

}  // namespace rtw::control
